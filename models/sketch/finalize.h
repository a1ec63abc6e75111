// Stage 5 of the sketch model (thesis 4.2.3): the final curve network.
// Each hyperedge is refitted on its pixels (with reparametrization, which the
// exploration skips for speed); hyperedges that meet at their ends share the
// end control point (one joint linear least-squares problem over all
// curves); an end that touches the middle of another curve is moved onto it
// (search of t); optionally, almost collinear successive curves get aligned
// tangents (Ceres).
#ifndef PARSIMONY_MODELS_SKETCH_FINALIZE_H_
#define PARSIMONY_MODELS_SKETCH_FINALIZE_H_

#include <vector>

#include "engine/geometry.h"
#include "engine/status.h"
#include "models/sketch/graph.h"
#include "models/sketch/hypergraph.h"

namespace parsimony::models::sketch {

struct FinalizeOptions {
  // Reparametrization rounds of each refit; >= 0.
  int reparametrize_iterations = 3;
  // Share end control points of hyperedges that meet at their ends.
  bool connect_ends = true;
  // Put ends that meet the middle of another curve on that curve.
  bool attach_t_junctions = true;
  // Align the tangents of successive curves closer than this to collinear.
  bool tangent_continuity = false;
  double tangent_angle_deg = 30;
  // Drop curves shorter than this (px); >= 0.
  double min_curve_length_px = 3;

  Status Check() const;
};

struct FinalCurve {
  Bezier curve;
  std::vector<int> segments;  // initial segment ids (graph edges) it covers
  bool frozen = false;
};

// `initial_curves[e]` is the fit of segment e before exploration (kept as is
// for frozen segments).
std::vector<FinalCurve> FinalizeCurves(const TopoGraph& graph,
                                       const std::vector<HyperEdge>& hyperedges,
                                       const std::vector<bool>& frozen_edge,
                                       const std::vector<Bezier>& initial_curves,
                                       double max_thickness_px,
                                       const FinalizeOptions& options);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_FINALIZE_H_
