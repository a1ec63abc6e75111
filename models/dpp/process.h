// The Delaunay point process with marks on edges and faces (thesis 6.2),
// shared by the line-network, contouring and curve-network models. The
// compression model (compression.h) stands on the same PointSet (point_set.h:
// births, deaths and relocations on the triangulation) but not on this
// class: its marks are real-valued vertex colours with closed-form
// proposals and a per-face pixel cache, which the per-simplex LocalEnergy
// calls below would evaluate from scratch at every move.
//
// State: a PointSet (the triangulation of points inside the image plus its
// four corners; every vertex carries a stable id), and binary marks live in hash
// maps keyed by vertex ids (an edge by its two ids, a face by its three), so
// CGAL's reuse of face objects during flips never corrupts a mark, and a
// mark survives exactly as long as its simplex does.
//
// Kernels (6.2.3), each with probability 1/3:
//   birth or death (1/2 each): births drawn from a model-given density over
//     the pixels (image gradients), deaths uniform; marks of the simplices a
//     move creates are drawn from the model's mark proposal (uniform by
//     default, eq. 6.5's Green ratio with the Poisson parameter λ, the mark
//     densities of created and destroyed simplices included);
//   relocation of a point within a disc, kept only inside its safety domain
//     (same neighbours: the combinatorics unchanged, a symmetric move);
//   mark alteration: a vertex drawn uniformly, then one of its edges (or
//     faces), whose mark flips: symmetric, because flipping a mark changes
//     no degree.
//
// Energy: U = Σ_edges Edge + Σ_vertices Vertex + Σ_faces Face, the model
// weighting each term by α and 1 − α itself. A move changes only the
// simplices incident to a small set of vertices (the conflict zone of a
// birth, the star of a death or relocation, the ends of an altered edge);
// the process sums the terms incident to that set before and after, and the
// difference is ΔU, exactly: unchanged terms appear on both sides.
#ifndef PARSIMONY_MODELS_DPP_PROCESS_H_
#define PARSIMONY_MODELS_DPP_PROCESS_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/chain.h"
#include "engine/geometry.h"
#include "engine/rng.h"
#include "engine/status.h"
#include "engine/tempering.h"
#include "models/dpp/cgal_types.h"
#include "models/dpp/point_set.h"

namespace parsimony::models::dpp {

// What a model sees of one edge: its ends, its mark, and the marks of the
// faces on either side (-1 for the outside of the image).
struct EdgeView {
  Vec2 a, b;
  int mark = 0;
  int left_face_mark = -1, right_face_mark = -1;
};

// What a model sees of one vertex: its position and its incident edges
// (other end and mark), in the order of the other ends' ids.
struct VertexView {
  Vec2 position;
  bool corner = false;
  std::vector<Vec2> neighbours;
  std::vector<int> edge_marks;
};

struct FaceView {
  Vec2 a, b, c;
  int mark = 0;
};

// The local energy of a model, and its proposals for new marks.
class LocalEnergy {
 public:
  virtual ~LocalEnergy() = default;
  virtual double Edge(const EdgeView& e) const = 0;
  virtual double Vertex(const VertexView& v) const = 0;
  virtual double Face(const FaceView& f) const = 0;
  // Probability that a created edge (face) is proposed with mark 1; must
  // lie in (0, 1) and depend on geometry only. Uniform marks (the thesis'
  // choice) are almost always refused at low temperature; a model may
  // propose marks the data favours instead, at no cost to correctness.
  virtual double EdgeMarkProbability(const Vec2& /*a*/, const Vec2& /*b*/) const { return 0.5; }
  virtual double FaceMarkProbability(const FaceView& /*f*/) const { return 0.5; }
};

struct ProcessOptions {
  // Which simplices carry marks (altered by the mark kernel, drawn at
  // births and deaths). At least one, for the mark kernel to do anything.
  bool edge_marks = false;
  bool face_marks = false;
  // λ of eq. 6.5: the expected number of points of the reference Poisson
  // process; > 0.
  double poisson = 1000;
  // Radius (px) of the relocation proposal disc; > 0.
  double relocation_radius_px = 2;
  // At most this many points besides the corners; -1: no cap.
  int max_points = -1;

  Status Check() const;
};

// Read-only data of a run, shared by every replica.
struct ProcessProblem {
  ProcessProblem(int width, int height, const std::vector<double>& birth_weights,
                 std::shared_ptr<const LocalEnergy> energy, const ProcessOptions& options);
  int width = 0, height = 0;
  ProcessOptions options;
  AliasTable births;                     // over pixels y * width + x
  std::vector<double> birth_density;     // per px², same order
  std::shared_ptr<const LocalEnergy> energy;
};

class DelaunayProcess {
 public:
  struct Snapshot {
    std::vector<Vec2> points;     // movable points, list order
    std::vector<uint32_t> ids;    // their ids (corners are 0..3)
    std::vector<uint64_t> edges;  // keys of edges with mark 1, sorted
    std::vector<std::array<uint32_t, 3>> faces;  // sorted ids of faces with mark 1, sorted
    uint32_t next_id = 4;
  };

  explicit DelaunayProcess(std::shared_ptr<const ProcessProblem> problem);
  DelaunayProcess(const DelaunayProcess& other);
  DelaunayProcess& operator=(const DelaunayProcess& other);

  // The chain contract of engine/chain.h.
  double Energy() const { return energy_; }
  Proposal Propose(Rng& rng);
  void Accept() {}
  void Reject();
  Snapshot Save() const;
  void Restore(const Snapshot& snapshot) { Rebuild(snapshot); }

  int num_points() const { return set_.num_points(); }
  double RecomputeEnergy() const;

  // Kernels by name, for tests (Propose draws one of them).
  Proposal ProposeBirth(Rng& rng);
  Proposal ProposeDeath(Rng& rng);
  Proposal ProposeRelocation(Rng& rng);
  Proposal ProposeMarkAlteration(Rng& rng);

  // Read access for the models' outputs.
  const Delaunay& triangulation() const { return set_.triangulation(); }
  int EdgeMark(VertexHandle u, VertexHandle v) const;
  int FaceMark(FaceHandle f) const;  // 0 for infinite faces
  void SetEdgeMark(VertexHandle u, VertexHandle v, int mark);  // outside a move
  void SetEdgeMarks(const std::vector<std::pair<VertexHandle, VertexHandle>>& edges, int mark);
  void SetFaceMark(FaceHandle f, int mark);

  static uint64_t EdgeKey(uint32_t a, uint32_t b) {
    return a < b ? (uint64_t(a) << 32) | b : (uint64_t(b) << 32) | a;
  }

 private:
  enum Move { kNone = -1, kBirth = 0, kDeath = 1, kRelocate = 2, kAlterEdge = 3, kAlterFace = 4 };
  // The terms a move can change: some faces, their edges (or one edge), and
  // some vertices; with their keys, to tell created from destroyed simplices.
  struct Patch {
    std::vector<std::pair<uint64_t, std::pair<FaceHandle, int>>> edges;  // key, (face, index)
    std::vector<std::pair<FaceKey, FaceHandle>> faces;
    double energy = 0;
  };
  struct Undo {
    Move move = kNone;
    VertexHandle vertex;
    Point from;                 // a relocation's start
    PointSet::Removed removed;  // a death's point
    uint64_t edge = 0;
    FaceKey face{};
    // Marks the move erased (to put back) and created (to erase).
    std::vector<uint64_t> erased_edges, created_edges;
    std::vector<FaceKey> erased_faces, created_faces;
    double energy = 0;
  };

  FaceKey KeyOf(FaceHandle f) const { return set_.KeyOf(f); }
  const Delaunay& dt() const { return set_.triangulation(); }
  EdgeView ViewOf(FaceHandle f, int i) const;  // the edge of f opposite vertex i
  VertexView ViewOf(VertexHandle v) const;
  FaceView ViewOf(FaceHandle f) const;
  // Terms of `faces` (finite ones), of their edges, and of `vertices`.
  Patch PatchOf(const std::vector<FaceHandle>& faces,
                const std::vector<VertexHandle>& vertices) const;
  // Terms of one edge and of its two ends.
  Patch EdgePatch(FaceHandle f, int i) const;
  // Destroys the marks of simplices a move removes (recorded in undo_) and
  // returns log q of their marks under the mark proposal (what the reverse
  // move would draw); `edges` as (face, index) pairs. Call before the change.
  double EraseMarks(const std::vector<std::pair<FaceHandle, int>>& edges,
                    const std::vector<FaceHandle>& faces);
  // Draws marks for created simplices (recorded in undo_); returns log q of
  // the drawn marks. Call after the change.
  double DrawMarks(const std::vector<std::pair<FaceHandle, int>>& edges,
                   const std::vector<FaceHandle>& faces, Rng& rng);
  // Sorted keys of the faces around `vertices`.
  std::vector<FaceKey> FaceKeysAround(const std::vector<VertexHandle>& vertices) const;
  // After removing a vertex whose ring was `ring`, given the keys of the
  // faces around the ring before: the faces that fill its hole, in key order.
  std::vector<FaceHandle> HoleFaces(const std::vector<VertexHandle>& ring,
                                    const std::vector<FaceKey>& before) const;
  // Edges of `faces` shared by two of them, each once.
  std::vector<std::pair<FaceHandle, int>> InteriorEdges(const std::vector<FaceHandle>& faces) const;
  void Rebuild(const Snapshot& s);
  double BirthLogDensity(const Vec2& p) const;  // log of density per px²
  // The Poisson and position part of a birth's Green ratio (eq. 6.5 with the
  // birth density b): log λ − log(points after the birth) − log |K| − log b(at).
  // A death is its reverse: minus the same, with the count before it.
  double BirthLogRatio(int points_after, const Vec2& at) const;

  std::shared_ptr<const ProcessProblem> problem_;
  PointSet set_;
  // The simplices with mark 1 (the others have mark 0).
  std::unordered_set<uint64_t> edge_marks_;
  std::unordered_set<FaceKey, FaceKeyHash> face_marks_;
  double energy_ = 0;
  Undo undo_;
};

// The annealing every DPP model runs: geometric cooling from the initial to
// the final temperature over the proposal budget, under parallel tempering
// when num_chains > 1.
struct AnnealOptions {
  // Proposals in all (over replicas); >= 1000.
  int64_t proposals = 300000;
  // 0 < final < initial.
  double initial_temperature = 0.3;
  double final_temperature = 1e-4;
  int num_chains = 1;
  uint64_t seed = 1;
  uint64_t image_id = 0;

  Status Check() const;
};

// The tempering of every DPP annealing: geometric cooling from the initial
// to the final temperature over the budget; with several chains a ladder
// up to hottest_ratio × the coldest, adapted toward 0.5 swap acceptance.
TemperingOptions AnnealTempering(const AnnealOptions& options, double hottest_ratio);

// Runs the process from the empty configuration; returns the best state.
DelaunayProcess::Snapshot Anneal(std::shared_ptr<const ProcessProblem> problem,
                                 const AnnealOptions& options, ParallelExecutor& executor,
                                 const TemperingCallback& callback, RunSummary* summary);

// OK when `image` is what every DPP model reads: 8-bit, 1 or 3 channels,
// at least min_side pixels a side; else a one-line error naming `command`.
Status CheckModelImage(const cv::Mat& image, const std::string& command, int min_side);

// The smooth step of eq. 6.10, S_{a,b}(x) = 1 / (1 + exp(a (2x/b − 1))):
// close to 1 for x well below b/2, close to 0 well above.
double Sigmoid(double x, double a, double b);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_PROCESS_H_
