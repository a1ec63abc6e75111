// The triangulated point set every DPP model's state is built on (thesis
// 6.2): the four image corners and the movable points, each vertex with a
// stable id and its place in the list the kernels draw from. One
// implementation of what a birth, a death and a relocation do to the
// triangulation, with their exact undo; the models add what they attach to
// it: DelaunayProcess binary marks on edges and faces (keyed by vertex ids),
// CompressionModel a colour per vertex and a per-face error cache.
#ifndef PARSIMONY_MODELS_DPP_POINT_SET_H_
#define PARSIMONY_MODELS_DPP_POINT_SET_H_

#include <array>
#include <cstdint>
#include <vector>

#include "engine/geometry.h"
#include "engine/rng.h"
#include "models/dpp/cgal_types.h"

namespace parsimony::models::dpp {

// A face by the sorted ids of its vertices: CGAL recycles face records, so
// a handle does not name a triangle across moves; its vertices' ids do.
struct FaceKey {
  std::array<uint32_t, 3> ids;
  bool operator==(const FaceKey& o) const { return ids == o.ids; }
  bool operator<(const FaceKey& o) const { return ids < o.ids; }
};

struct FaceKeyHash {
  size_t operator()(const FaceKey& k) const {
    uint64_t h = k.ids[0] * 0x9E3779B97F4A7C15ULL;
    h ^= (h >> 29) + k.ids[1] * 0xBF58476D1CE4E5B9ULL;
    h ^= (h >> 31) + k.ids[2] * 0x94D049BB133111EBULL;
    return static_cast<size_t>(h ^ (h >> 32));
  }
};

class PointSet {
 public:
  // What a relocation must keep for the move to be symmetric.
  enum class SafetyDomain {
    // The same triangles around the vertex (vertex-id triples): what a
    // model with edge marks needs, since a flipped edge would need a mark.
    kSameFaces,
    // The same neighbours: an edge between two of them may flip. Enough
    // when every term lives on vertices and faces summed over the star.
    kSameNeighbours,
  };

  // The corners of a width × height image (ids 0..3, in the order (0, 0),
  // (w, 0), (0, h), (w, h)) and no movable point.
  void Reset(int width, int height);
  // The index in that order of the corner at (x, y).
  static int CornerIndex(double x, double y) { return (x > 0 ? 1 : 0) + (y > 0 ? 2 : 0); }

  // Inserts a movable point with the next id (or `id`, when rebuilding from
  // a snapshot), appended to the list. The caller checks that no vertex is
  // at `p` (ConflictZone).
  VertexHandle Insert(const Point& p);
  VertexHandle Insert(const Point& p, uint32_t id);
  // Removes a movable point; the last point of the list takes its place.
  // Returns what PutBack needs to undo it.
  struct Removed {
    Point position;
    uint32_t id = 0;
    int list_index = -1;
  };
  Removed Remove(VertexHandle v);
  // Undoes Remove: the same id at the same place in the list (a refused
  // death leaves the kernels' draws exactly as they were).
  VertexHandle PutBack(const Removed& r);
  // Undoes the latest Insert (a refused birth), its id given back.
  void UndoInsert(VertexHandle v);
  // Moves v to `to` and returns true, or returns false with the
  // triangulation as it was (the unique Delaunay triangulation of the same
  // points) when a vertex is at `to` or the move leaves `domain`.
  bool Relocate(VertexHandle v, const Point& to, SafetyDomain domain);
  // Undoes a Relocate that returned true (a refused relocation).
  void MoveBack(VertexHandle v, const Point& from);

  // The faces a point inserted at `at` would replace; false when a vertex
  // is already there.
  bool ConflictZone(const Point& at, std::vector<FaceHandle>* faces) const;
  std::vector<VertexHandle> Ring(VertexHandle v) const;  // finite neighbours
  std::vector<VertexHandle> Star(VertexHandle v) const;  // Ring(v), then v
  std::vector<FaceHandle> IncidentFaces(VertexHandle v) const;  // finite ones
  FaceKey KeyOf(FaceHandle f) const;

  // A vertex by a uniform draw in [0, num_points() + 4): the movable points
  // in list order, then the corners.
  VertexHandle VertexAt(int pick) const {
    return pick < num_points() ? points_[pick] : corners_[pick - num_points()];
  }
  // A position uniform in pixel `pixel` (y · width + x), and the pixel a
  // position lies in (clamped to the image).
  Point InPixel(int pixel, Rng& rng) const;
  int PixelOf(const Point& p) const;
  // A birth's draw: a pixel from `births` (over y · width + x), then a
  // position uniform in it. False, with nothing drawn, when the set holds
  // `max_points` points already (-1: no cap).
  bool DrawBirth(Rng& rng, const AliasTable& births, int max_points, int* pixel,
                 Point* at) const;
  // A movable point drawn uniformly (a death's or a relocation's pick);
  // requires num_points() > 0.
  VertexHandle DrawPoint(Rng& rng) const { return points_[rng.UniformInt(uint64_t(num_points()))]; }
  // A relocation's draw: a point uniformly, then a target uniform in the
  // disc of `radius` px around it (a symmetric proposal). False when there
  // is no point or the target is not strictly inside the image (the hull
  // stays the corners' rectangle).
  bool DrawRelocation(Rng& rng, double radius, VertexHandle* v, Point* to) const;

  int num_points() const { return static_cast<int>(points_.size()); }
  const std::vector<VertexHandle>& points() const { return points_; }
  const std::array<VertexHandle, 4>& corners() const { return corners_; }
  // Corners, then the points in list order.
  std::vector<VertexHandle> AllVertices() const;
  const Delaunay& triangulation() const { return dt_; }
  Delaunay& triangulation() { return dt_; }
  uint32_t next_id() const { return next_id_; }
  void set_next_id(uint32_t id) { next_id_ = id; }

 private:
  std::vector<FaceKey> FaceKeysAround(VertexHandle v) const;  // sorted

  int width_ = 0, height_ = 0;
  Delaunay dt_;
  std::vector<VertexHandle> points_;
  std::array<VertexHandle, 4> corners_;
  uint32_t next_id_ = 4;
};

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_POINT_SET_H_
