// Line-drawing vectorization by Delaunay point process (thesis 6.3.2): the
// line network of 6.3.1, whose active edges are grouped into curves, each
// fitted with a cubic Bézier.
//
//   U = U_line_network + ε U_curve_network                     (eq. 6.11)
//   U_curve_network = (1 − λ) U_fidelity + λ U_simplicity       (eq. 6.12)
//
// U_fidelity: Σ over curves of the squared distances (px²) between the curve
// and its edges, sampled every pixel; U_simplicity: the number of curves,
// each counted as `curve_cost_px2` px² of error.
//
// With ε ≪ 1 (the thesis' setting) the curve term cannot move a point
// against the line term in any measurable way, so the run samples the
// ε → 0 limit in two stages: the line network first, then the curve marks
// on its fixed active edges. Each active edge carries the index of one
// curve (the thesis allows a set; one curve per edge is what a clean
// drawing needs, and sets are not implemented). The curve stage is a
// Metropolis–Hastings chain with the curve merge and split kernel: merge
// fuses two curves ending at a common vertex whose union is a simple path;
// split cuts a curve at one of its interior vertices (its reverse), with
// exact proposal ratios.
#ifndef PARSIMONY_MODELS_DPP_CURVES_H_
#define PARSIMONY_MODELS_DPP_CURVES_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"
#include "engine/rng.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/dpp/lines.h"

namespace parsimony::models::dpp {

struct CurveNetworkOptions {
  // λ of eq. 6.12, in [0, 1): higher gives fewer curves.
  double lambda = 0.5;
  // What one curve costs, in px² of squared distance; > 0.
  double curve_cost_px2 = 120;
  // ε of eq. 6.11 (> 0); only scales the reported total energy (see above).
  double epsilon = 1e-3;
  // Proposals of the merge/split chain per active edge; >= 1.
  int proposals_per_edge = 200;
  // Temperatures of its geometric annealing (px² units); 0 < final < initial.
  double initial_temperature = 20;
  double final_temperature = 0.05;

  Status Check() const;
};

// A cubic Bézier through the ends of `points` (an ordered polyline, >= 2
// points) fitted in least squares with chord-length parameters refined by
// a few Newton steps; `residual_px2` gets Σ squared distances of the
// polyline sampled every pixel.
Bezier FitCubic(const std::vector<Vec2>& points, double* residual_px2);

struct CurveNetwork {
  std::vector<Bezier> curves;  // cubic
  double fidelity_px2 = 0;     // U_fidelity of the result
  double energy = 0;           // U_curve_network
  double energy_drift = 0;     // |incremental − recomputed| at the chain's end
};

// Groups the segments of `lines` (polylines sharing vertices where they
// meet, as ChainActiveEdges gives) into curves.
CurveNetwork GroupIntoCurves(const std::vector<Polyline>& lines,
                             const CurveNetworkOptions& options, Rng& rng);

struct DppSketchOptions {
  DppSketchOptions();
  LineRunOptions lines;
  CurveNetworkOptions curves;

  Status Check() const;
};

struct DppSketch {
  CurveNetwork network;
  LineNetwork lines;
  // U of eq. 6.11, with the line term of the sampled network (before the
  // output's unsupported edges are left out and its free ends prolonged).
  double energy = 0;
};

// Vectorizes a line drawing (CV_8UC1 or CV_8UC3, dark strokes on light).
StatusOr<DppSketch> VectorizeByDpp(const cv::Mat& image, const DppSketchOptions& options,
                                   ParallelExecutor& executor,
                                   const TemperingCallback& callback = {},
                                   RunSummary* summary = nullptr);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_CURVES_H_
