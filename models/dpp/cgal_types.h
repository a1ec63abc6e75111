// The one place where CGAL's names appear: the kernel (exact predicates,
// inexact constructions) and the Delaunay triangulation with the marks the
// DPP models attach to vertices and faces.
#ifndef PARSIMONY_MODELS_DPP_CGAL_TYPES_H_
#define PARSIMONY_MODELS_DPP_CGAL_TYPES_H_

#include <array>
#include <cstdint>
#include <limits>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

namespace parsimony::models::dpp {

// What the compression model needs of a triangle's pixels to price any
// colours at its vertices: Σ λ_k λ_l, Σ λ_k I_c and Σ I_c² over the pixel
// centres inside it (λ its barycentric coordinates). Geometry and image
// only: a recolouring leaves them as they are.
struct FaceMoments {
  bool empty = true;  // degenerate, or no pixel centre inside
  double cross[3][3] = {};
  double data[3][3] = {};  // [vertex][channel]
  double sum_sq[3] = {};
};

struct VertexMark {
  // Index in the model's list of movable points; -1 for the image corners.
  int index = -1;
  // Stable identity (DelaunayProcess keys its edge and face marks by it).
  uint32_t id = 0;
  std::array<double, 3> color{};  // channel values, [0, 1]
  // Changes whenever the vertex is created, moved or recoloured (the
  // compression model's face error cache checks it) ...
  uint64_t stamp = 0;
  // ... and whenever it is created or moved (its face moments cache).
  uint64_t placed = 0;
};

struct FaceMark {
  // Cached local energy of the face; NaN when it must be recomputed (CGAL
  // default-constructs the faces it creates).
  double energy = std::numeric_limits<double>::quiet_NaN();
  // The compression model's check of `energy`: a hash of the face's three
  // vertices and their stamps when it was computed (CGAL recycles face
  // records, so a record's info may belong to a face long gone).
  uint64_t signature = 0;
  // The compression model's moments of the face, checked the same way by
  // `geometry`, a hash of the vertices and their `placed` stamps.
  FaceMoments moments;
  uint64_t geometry = 0;
};

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_2;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<VertexMark, Kernel>;
using FaceBase = CGAL::Triangulation_face_base_with_info_2<FaceMark, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase, FaceBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using VertexHandle = Delaunay::Vertex_handle;
using FaceHandle = Delaunay::Face_handle;

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_CGAL_TYPES_H_
