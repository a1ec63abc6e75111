// Line-network extraction by a Delaunay point process (thesis 6.3.1): each
// Delaunay edge carries an activation mark; the active edges are the
// network.
//
//   U = (1 − α) Σ_{active e} [ (1/|S_e|) Σ_{i ∈ S_e} exp(−µ |∇I(i)·n_e|) − γ ]   (eq. 6.9)
//     + α [ Σ_{all e} w_l(e) + β Σ_p w_c(p) ]                                    (eq. 6.10)
//
// w_l(e) = S_{a,b}(|e|) penalizes edges shorter than about b/2; w_c(p) is 0
// at a vertex without active edges, 1 at a free end, and at a vertex with
// several a penalty that rises to 1 as the sharpest angle between two of its
// active edges closes: 1 − S_{a,b}(δ), δ the largest cosine between the
// directions of two active edges leaving p (midpoint δ = b/2, about 61°).
// Printed as S_{a,b}(δ), the term would reward sharp angles and punish
// straight lines; the text asks for the opposite, and the complement does
// that. (A reading that only asks each vertex for one smooth pass, i.e.
// S_{a,b} of the straightest pair, was tried: it lets parallel active edges
// stack into ladders along thick lines, 700 edges where 75 do; see
// docs/dpp.md.)
//
// S_e, "the pixels covered by e": an edge of a line network stands for a
// stroke of some half-width s (up to band_px), and its gradient evidence is
// on the stroke's two sides, at ±s along the normal, pointing away from the
// centre (dark lines) or towards it (light ones). The summand of eq. 6.9 at
// a pixel of e is exp(−µ|∇I·n_e|) of the weaker side, for the best s and
// polarity. A centred edge then scores as an edge on a contour does in the
// literal eq. 6.9, and an edge along one flank of a thick line scores
// nothing, so that active edges follow centerlines (with the literal
// summand, or its average over a band, flank edges win on lines wider than
// ~3 px: docs/dpp.md).
#ifndef PARSIMONY_MODELS_DPP_LINES_H_
#define PARSIMONY_MODELS_DPP_LINES_H_

#include <array>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/dpp/process.h"

namespace parsimony::models::dpp {

// Which lines the data term looks for: darker than their surroundings (ink
// on paper), lighter (veins lit from behind, cracks in a negative), or
// either, the better of the two at each place and width. `kAuto` is
// resolved on the whole image by ResolvePolarity before a run.
enum class LinePolarity { kEither, kDark, kLight, kAuto };

struct LineNetworkOptions {
  // α of eq. 6.8, in (0, 1): higher gives fewer, longer, smoother lines.
  double alpha = 0.25;
  // µ and γ of eq. 6.9: sensitivity to the gradient (> 0) and the offset
  // that makes well-aligned edges negative, in (0, 1).
  double mu = 8;
  double gamma = 0.5;
  // β of eq. 6.10 (>= 0): weight of the connectivity term.
  double beta = 1;
  // Length sigmoid: steepness a (> 0) and b in pixels (> 0): edges shorter
  // than about b/2 pay α each. In pixels, not as a fraction of the image:
  // what it guards against (points denser than the evidence can place) is a
  // matter of pixels, and a chord of length c strays c²/8r from a curve of
  // radius r (1 px for c = 13 px at r = 20 px). 5 % of the diagonal, 54 px
  // at 768², made curves and short branches never worth their edges (recall
  // 0.12-0.59 on thin curved drawings; 265 px on a 12.5 MP scan). Measured
  // in docs/dpp.md.
  double length_a = 5;
  double length_b_px = 12;
  // Angle sigmoid: steepness a (> 0) and b (the cosine of π/12), in (0, 1].
  double angle_a = 5;
  double angle_b = 0.9659258262890683;
  // Gaussian smoothing (px) of the image before its gradient; >= 0.
  double smoothing_px = 1.0;
  // The widest line half-width (px) looked for (see "the pixels covered
  // by e" above); >= 0.5.
  double band_px = 3;
  // Either polarity finds thin lines of both kinds; one polarity keeps the
  // gaps between light lines (or dark ones) from reading as lines of the
  // other kind, which at a wide --band they do: the dark cells between the
  // veins of a leaf are 10-16 px wide, the width of its midrib.
  LinePolarity polarity = LinePolarity::kEither;
  // Gradients are divided by this percentile of their magnitudes, so that
  // µ means the same on faint and on contrasted images; in (0, 100].
  double gradient_percentile = 99.9;
  // Leave out of the output the active edges whose own data term is
  // positive (no gradient along them): the prior keeps them only to close
  // free ends (β w_c costs α per end, a bad edge at most (1 − α)(1 − γ)),
  // and they show as shortcuts across the background.
  bool drop_unsupported_edges = true;
  // Prolong each free end of the output along its last edge while the line
  // goes on (at most b). Eq. 6.9 averages over an edge, so nothing in U
  // pays for covering the last pixels of a line: ends stop short of it.
  bool extend_free_ends = true;
  // Collapse in the output the loops that enclose nothing: those of mean
  // width (2·area / perimeter) at most this (px), and pairs of chains
  // between the same two vertices that close such a loop; 0 keeps them.
  // The sample ends most strokes with a chain that goes out along the
  // stroke and back beside itself (two vertices < 1 px apart near the tip),
  // and doubles some short stretches: each is a spurious junction and, in
  // `dpp sketch`, a curve of its own. A loop keeps its way out, a pair its
  // shorter chain.
  double max_loop_width_px = 1;
  // The process: poisson (λ of eq. 6.5), relocation radius, point cap.
  ProcessOptions process;

  Status Check() const;
};

// The local terms of eqs. 6.9–6.10 over one image.
class LineEnergy : public LocalEnergy {
 public:
  // `image`: CV_8U, 1 or 3 channels.
  LineEnergy(const cv::Mat& image, const LineNetworkOptions& options);

  double Edge(const EdgeView& e) const override;
  double Vertex(const VertexView& v) const override;
  double Face(const FaceView&) const override { return 0; }
  // Edges the data favour are proposed active: a logistic function of
  // their data term.
  double EdgeMarkProbability(const Vec2& a, const Vec2& b) const override;

  // The bracket of eq. 6.9 for segment ab, in [−γ, 1 − γ].
  double DataTerm(const Vec2& a, const Vec2& b) const;
  double LengthPenalty(const Vec2& a, const Vec2& b) const;
  double ConnectivityPenalty(const VertexView& v) const;
  // The summand of eq. 6.9 minus γ at p for an edge along `direction`
  // (negative: a line runs there in that direction).
  double Support(const Vec2& p, const Vec2& direction) const;
  // See LineNetworkOptions::extend_free_ends.
  void ExtendFreeEnds(std::vector<Polyline>* lines) const;
  // How much a line runs through each pixel, in [0, 1] (1 − the best
  // summand over directions): the birth density's shape.
  const cv::Mat& line_strength() const { return line_strength_; }

 private:
  static constexpr int kOrientations = 12;
  LineNetworkOptions options_;
  // The summand map of the edge direction nearest `direction`.
  static int Orientation(const Vec2& direction);

  cv::Mat line_strength_;  // CV_32F, see line_strength()
  // Per edge direction kπ/12: the summand of eq. 6.9 averaged across the band.
  std::array<cv::Mat, kOrientations> summand_;
};

struct LineRunOptions {
  LineRunOptions() { anneal.initial_temperature = 1.0; }
  LineNetworkOptions model;
  // Hot enough at the start (T0 = 1, about the cost of two free ends) for
  // chains of edges to grow through the uphill first steps; 300,000
  // proposals: a 565x584 image in ~5 s on one core.
  AnnealOptions anneal;

  Status Check() const;
};

struct LineNetwork {
  std::vector<Polyline> lines;  // active edges chained between junctions and ends
  int num_points = 0;
  int num_active_edges = 0;   // in the output
  int num_dropped_edges = 0;  // active in the sample, left out (drop_unsupported_edges)
};

// Extracts the line network of `image` (CV_8UC1 or CV_8UC3).
StatusOr<LineNetwork> ExtractLineNetwork(const cv::Mat& image, const LineRunOptions& options,
                                         ParallelExecutor& executor,
                                         const TemperingCallback& callback = {},
                                         RunSummary* summary = nullptr);

// The edges of `process` with mark 1 chained into polylines: a chain runs
// between vertices whose number of active edges is not 2; closed loops
// come out closed. Deterministic (ordered by vertex ids).
std::vector<Polyline> ChainActiveEdges(const DelaunayProcess& process);

// LineNetworkOptions::max_loop_width_px on `lines` (ChainActiveEdges of
// `process`): unmarks the edges that go in `process` and chains again;
// returns the number of edges unmarked.
int CollapseThinLoops(double max_width_px, DelaunayProcess* process,
                      std::vector<Polyline>* lines);

// kAuto: lines are the opposite of the image's median grey (dark lines on
// a light background, light on dark); any other value is returned as it is.
LinePolarity ResolvePolarity(LinePolarity polarity, const cv::Mat& image);

// Per-pixel birth weights: `magnitude` (CV_32F) blurred a little, plus a
// floor of 10 % of its mean, so that every pixel stays reachable.
std::vector<double> BirthWeights(const cv::Mat& magnitude);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_LINES_H_
