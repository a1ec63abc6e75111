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

#include <opencv2/core.hpp>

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
  // Junction ends pinned where the strokes' arms meet (their lines just
  // outside the skeleton's junction blob), not where the skeleton's
  // branches do; needs connect_ends.
  bool meet_at_junctions = true;
  // Then junction points moved to where the strokes drawn from them best
  // match the ink around them (the `ink` given to FinalizeCurves): T ends
  // along their host, ends meeting with no curve through anywhere within a
  // stroke width of the skeleton's node.
  bool junctions_to_ink = true;
  // Align the tangents of successive curves closer than this to collinear.
  bool tangent_continuity = false;
  double tangent_angle_deg = 30;
  // Drop curves shorter than this (px); >= 0.
  double min_curve_length_px = 3;
  // Move free ends to where the ink ends (FitFreeEndsToInk).
  bool ends_to_ink = true;

  Status Check() const;
};

struct FinalCurve {
  Bezier curve;
  std::vector<int> segments;  // initial segment ids (graph edges) it covers
  bool frozen = false;
  // The curve's first / last point ends a line: no other curve meets it.
  bool free_start = false, free_end = false;
  // Its own stroke width (px) where it differs from the drawing's: a dot's,
  // whose ink is wider or narrower than the lines. 0: the drawing's.
  double width_px = 0;
};

// `initial_curves[e]` is the fit of segment e before exploration (kept as is
// for frozen segments).
std::vector<FinalCurve> FinalizeCurves(const TopoGraph& graph,
                                       const std::vector<HyperEdge>& hyperedges,
                                       const std::vector<bool>& frozen_edge,
                                       const std::vector<Bezier>& initial_curves,
                                       double max_thickness_px,
                                       const FinalizeOptions& options,
                                       const cv::Mat& ink = cv::Mat());

// Moves each free end along the curve's tangent to where the line's ink
// ends, less the line's half-width there. A skeleton stops about half a
// width short of a line's end (thinning eats into the cap), and the output
// is drawn with round caps of the line's width, so the centerline of a
// round-capped stroke ends half a width inside its ink. `gray` is the
// drawing (CV_8UC1, paper light), `ink` (CV_8UC1, non-zero on ink) its ink.
void FitFreeEndsToInk(const cv::Mat& gray, const cv::Mat& ink, std::vector<FinalCurve>* curves);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_FINALIZE_H_
