// Stage 3 of the sketch model (thesis 4.1.1, eq. 4.1): least-squares Bézier
// curves of degree 1-3 on pixel chains, with chord-length parameters and
// thickness weights (1 - w_p / 2), and the recursive splitting of edges.
//
// The exploration refits hyperedges millions of times, so fitting never
// touches pixels there: each edge keeps moments of its pixels in its own
// normalized arc length s in [0, 1] (sum w s^j, sum w s^j p, sum w |p|^2),
// and a hyperedge's normal equations follow from its edges' moments by
// binomial expansion of t = a + b s (or a + b - b s for a reversed edge).
// That costs O(edges * degree^2), independent of the pixel count
// (shared/design/performance.md).
#ifndef PARSIMONY_MODELS_SKETCH_FIT_H_
#define PARSIMONY_MODELS_SKETCH_FIT_H_

#include <array>
#include <vector>

#include "engine/geometry.h"
#include "models/sketch/graph.h"

namespace parsimony::models::sketch {

// Weight of a pixel of thickness `thickness_px` (eq. 4.1): the skeleton is
// less precise along thick lines.
double PixelWeight(double thickness_px, double max_thickness_px);

// Moments of one edge's pixels in its normalized arc length.
struct EdgeMoments {
  double length_px = 0;            // arc length of the chain
  std::array<double, 7> m{};       // sum w s^j, j = 0..6
  std::array<Vec2, 4> mp{};        // sum w s^j p, j = 0..3
  double q = 0;                    // sum w |p|^2
  int count = 0;                   // pixels
};

// `multipliers` (empty, or one per pixel) scale the pixels' weights.
EdgeMoments ComputeMoments(const PixelChain& chain, double max_thickness_px,
                           const std::vector<double>& multipliers = {});

// Weight multipliers of edge `e`'s pixels: 0 within the blob of a junction
// end node (three or more edges), where the skeleton bends toward the other
// branches, 1 elsewhere. The blob radius is the line thickness measured at
// the node (at least 2 px); at most 40 % of a chain is trimmed at each end,
// so every edge keeps pixels to fit. Fitting then extrapolates the curves
// into the junction, which is where the drawn lines actually meet.
std::vector<double> JunctionTrimWeights(const TopoGraph& graph, int e);

// One edge of a hyperedge, traversed forward or reversed.
struct OrientedEdge {
  int edge = 0;
  bool reversed = false;
  bool operator==(const OrientedEdge& o) const {
    return edge == o.edge && reversed == o.reversed;
  }
};

struct ChainFit {
  Bezier curve;
  double sse = 0;     // weighted sum of squared distances, eq. 4.1
  double weight = 0;  // sum of weights
  int count = 0;      // pixels
  // Weighted mean squared distance (px^2): the fidelity of one hyperedge.
  double Mse() const { return weight > 0 ? sse / weight : 0.0; }
};

// Fits a Bézier of `degree` (1..3) to the concatenated edges, from their
// moments only. Degenerate systems (too few pixels for the degree) fall back
// to the highest degree they determine, elevated to `degree`.
ChainFit FitFromMoments(const std::vector<OrientedEdge>& edges,
                        const std::vector<EdgeMoments>& moments, int degree);

// The same fit for all three degrees at once (shares the power sums):
// errors[d] is the weighted MSE of the degree-d fit, d = 1..3 (errors[0]
// unused).
void FitErrorsAllDegrees(const std::vector<OrientedEdge>& edges,
                         const std::vector<EdgeMoments>& moments,
                         std::array<double, 4>* errors);

// Direct fit on points with weights and parameters t in [0, 1]; `fix_start`
// / `fix_end` pin the end control points to the given positions (used by
// the finalization). Returns the weighted SSE in *sse if not null.
Bezier FitPoints(const std::vector<Vec2>& points, const std::vector<double>& weights,
                 const std::vector<double>& t, int degree, const Vec2* fix_start,
                 const Vec2* fix_end, double* sse);

// Chord-length parameters of `points`, in [0, 1].
std::vector<double> ChordLengthParameters(const std::vector<Vec2>& points);

// Replaces each parameter by that of the nearest curve point (one Newton
// step on |B(t) - p|^2, clamped to [0, 1]): Schneider's reparametrization.
void Reparametrize(const Bezier& curve, const std::vector<Vec2>& points,
                   std::vector<double>* t);

struct SplitOptions {
  // Split an edge while the RMS distance of its cubic fit exceeds this
  // (thesis: 2 px). > 0.
  double max_rms_px = 2.0;
  // Never split an edge into pieces shorter than this many pixels. >= 3.
  int min_pixels = 6;
  // Split edges first where they turn sharper than this (degrees, between
  // the chords 1.5 stroke widths to either side; 0: never), so that the
  // exploration can keep a drawn corner: a cubic across it can fit under
  // max_rms_px and round it off.
  double corner_angle_deg = 40;
};

// Splits each edge at its corners (SplitOptions::corner_angle_deg).
// Returns the number of splits made.
int SplitAtCorners(const SplitOptions& options, TopoGraph* graph);

// Splits edges recursively, each at the point that minimizes the summed
// error of the two cubic fits (coarse-to-fine search), until each edge's
// RMS error is below options.max_rms_px. New nodes are added at the split
// points. Returns the number of splits made.
int SplitEdges(const SplitOptions& options, double max_thickness_px,
               TopoGraph* graph);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_FIT_H_
