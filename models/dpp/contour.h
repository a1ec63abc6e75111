// Object contouring by a Delaunay point process (thesis 6.3.3): each
// Delaunay triangle carries a mark, 1 for the object, 0 for the rest; the
// edges between object and non-object triangles are the object's outline,
// closed by construction.
//
//   U = (1 − α) U_fid + α U_prior                                        (eq. 6.8)
//   U_fid   = (1/|I|) Σ_f [ Σ_{i ∈ f} (1 − H(i | m_f)) + β1 |I|f| σ²_f ] (eq. 6.13)
//   U_prior = Σ_e [ w_l(e) + β2 w_s(e) ]                                  (eq. 6.14)
//
// σ²_f is the colour variance over the pixels of f normalized to [0, 1]
// (4 × the mean over channels of the variance of values in [0, 1]: 0.25 is
// the largest variance such values can have); w_l(e) = S_{a,b}(|e|) is the
// short-edge penalty of the line model (eq. 6.10); w_s(e) = |e| when the
// triangles on the two sides of e have different marks, else 0. The image
// border is no boundary (w_s = 0 there), so an object may touch it at no
// cost. β2 = 1/|I|, as in the thesis: one pixel of outline weighs what one
// pixel of misclassified area does, times α / (1 − α).
//
// H(i | 1), the probability that pixel i belongs to the object, comes from
// the user's scribbles: with Î the image under an 11 × 11 mean filter,
// d_fg(i) = min over object-scribbled pixels j of ||Î(i) − Î(j)|| and d_bg
// likewise over background-scribbled ones,
//   H(i | 1) = d_bg² / (d_fg² + d_bg²),   H(i | 0) = 1 − H(i | 1),
// both 0.5 where both distances are 0. (Eq. 6.15 as printed puts the
// distance to the class itself in the numerator, which makes a pixel the
// colour of the object scribble certain to be background; the ratio above
// is the one the text describes.)
//
// Scribbles are an image of the same size as the input: pure blue strokes
// (RGB 0,0,255) on the object, pure red (RGB 255,0,0) on the background,
// each channel within ScribbleOptions::tolerance of those values (so that
// antialiased and JPEG-compressed strokes count); every other pixel is
// ignored.
#ifndef PARSIMONY_MODELS_DPP_CONTOUR_H_
#define PARSIMONY_MODELS_DPP_CONTOUR_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/dpp/contour_refine.h"
#include "models/dpp/image_stats.h"
#include "models/dpp/process.h"

namespace parsimony::models::dpp {

struct ScribbleOptions {
  // Largest difference per channel (0..255) from pure blue or pure red for
  // a scribble pixel to count; in [0, 127] so that no pixel is both.
  int tolerance = 60;
  // How H(i | 1) comes from the scribbled colours.
  //   kMixture: a Gaussian mixture per class (cv::ml::EM, full covariances,
  //     `mixture_components` each) fitted to the scribbled pixels' colours,
  //     H = p_obj / (p_obj + p_bg). Textured and multi-coloured objects are
  //     several components, not one nearest colour. (BSDS scribbles, see
  //     docs/BENCHMARKS.md.)
  //   kNearest: the thesis' eq. 6.15, distances to the nearest scribbled
  //     colour of each class after the `blur_px` mean filter.
  enum class ColorModel { kMixture, kNearest };
  ColorModel color_model = ColorModel::kMixture;
  // Components per class for kMixture, in [1, 16].
  int mixture_components = 5;
  // Side (px) of the mean filter applied to the image before colours are
  // compared (Î of eq. 6.15); odd, >= 1 (1: no filter), or -1: 11 for
  // kNearest (the thesis', which averages texture out) and 3 for kMixture
  // (a mixture models texture itself, and a wide filter would erase
  // objects a few pixels thin).
  int blur_px = -1;
  // Where the object may be. false: only what the blue strokes reach: an
  // area the colours call object (H > 0.5) that holds no blue pixel is
  // background (H scaled by `unreached_factor`), so a second object of the
  // same colour elsewhere is not taken in. true: anywhere (the thesis).
  bool anywhere = false;
  double unreached_factor = 0.2;

  Status Check() const;
};

struct ContourOptions {
  // α of eq. 6.8, in (0, 1): higher gives simpler polygons with fewer
  // vertices, lower follows the object more tightly.
  double alpha = 0.05;
  // β1 of eq. 6.13 (>= 0): weight of the colour-variance term, which pulls
  // triangle edges onto image edges.
  double beta_variance = 1;
  // β2 of eq. 6.14 in units of 1/|I| (>= 0): 1 is the thesis' β2 = 1/|I|.
  double beta_boundary = 1;
  // Short-edge sigmoid w_l: steepness a (> 0) and b as a fraction of the
  // image diagonal, in (0, 1); edges shorter than about b/2 pay. The line
  // model's 0.05 (edges under 14 px pay on a 481 x 321 photo) kept legs,
  // heads and sticks out of every outline: on six BSDS photos mean IoU
  // 0.77 at 0.02 and 0.79 at 0.01, with more vertices (docs/BENCHMARKS.md).
  double length_a = 5;
  double length_b_fraction = 0.01;
  ScribbleOptions scribbles;
  // The process: poisson (λ of eq. 6.5), relocation radius, point cap.
  // Face marks are always on and edge marks always off, whatever is set.
  // λ = 300, fixed across α as in the thesis' Fig. 6.15: the energy keeps
  // the count well below it (30-90 points on a 320 x 240 scene), so it
  // seldom binds.
  ProcessOptions process = DefaultProcess();
  // The outline refined to the pixels near it (contour_refine.h). On the
  // BSDS photos mean IoU 0.752 for the process' polygons, 0.853 refined in
  // a band of 25 px; 0.782 at 4 px, 0.795 at 8, 0.816 at 15
  // (docs/BENCHMARKS.md).
  RefineOptions refine;

  Status Check() const;
  static ProcessOptions DefaultProcess();
};

// The annealing schedule the contour energy is scaled for (temperatures in
// pixels, see ContourEnergy): AnnealOptions' own defaults are made for the
// line model's terms of order 1 per edge.
AnnealOptions DefaultContourAnneal();

struct ContourRunOptions {
  ContourOptions model;
  AnnealOptions anneal = DefaultContourAnneal();

  Status Check() const;
};

// H(i | 1) per pixel (CV_32FC1, in [0, 1]) from `image` (CV_8UC1 or
// CV_8UC3) and `scribbles` (CV_8UC3, BGR, same size). Errors, one line each
// saying what to do: scribbles of another size, or without a blue or a red
// stroke.
StatusOr<cv::Mat> ForegroundProbability(const cv::Mat& image, const cv::Mat& scribbles,
                                        const ScribbleOptions& options);

// The local terms of eqs. 6.13-6.14 over one image, in pixel units: |I| U,
// so that one misclassified pixel costs about 1 − α whatever the image size
// and temperatures mean the same on every image (the minimizer is the
// thesis' own). Thread-safe (const).
class ContourEnergy : public LocalEnergy {
 public:
  // `image`: CV_8UC1 or CV_8UC3; `foreground`: H(i | 1), CV_32FC1, same size.
  ContourEnergy(const cv::Mat& image, const cv::Mat& foreground, const ContourOptions& options);

  double Edge(const EdgeView& e) const override;
  double Vertex(const VertexView&) const override { return 0; }
  double Face(const FaceView& f) const override;
  // The mean of H(i | 1) over the face, clamped to [0.05, 0.95] (0.5 for a
  // face without pixels): most births then propose the mark the data
  // favour.
  double FaceMarkProbability(const FaceView& f) const override;

  // The two parts of |I| U_fid for one face, before the factor 1 − α.
  double ClassTerm(const FaceView& f) const;     // Σ_{i ∈ f} (1 − H(i | m_f))
  double VarianceTerm(const FaceView& f) const;  // β1 |I|f| σ²_f

 private:
  ContourOptions options_;
  double pixels_ = 0;       // |I|
  double length_b_px_ = 0;  // b of w_l
  ImageStats color_;        // the image in [0, 1]
  ImageStats foreground_;   // H(i | 1)
};

struct ContourResult {
  // The outline as closed rings (closed = true, first point not repeated):
  // each boundary edge between an object and a non-object triangle, or
  // between an object triangle and the image border, once. Rings are
  // oriented with the object on their left in x-right/y-up terms: outer
  // rings have positive signed area Σ (x_i y_{i+1} − x_{i+1} y_i) / 2
  // (clockwise as displayed, y down), holes negative; fill with the
  // even-odd rule. Two parts touching at one vertex are separate rings.
  std::vector<Polyline> rings;
  // 255 for the pixels whose centre lies in an object triangle (the
  // coverage rule of image_stats.h), 0 elsewhere; CV_8UC1, image size.
  cv::Mat mask;
  int num_vertices = 0;      // distinct vertices of the rings
  int num_points = 0;        // points of the process (corners excluded)
  int num_object_faces = 0;  // triangles with mark 1
  double energy = 0;         // U of the result
};

// The outline of the object in `image` (CV_8UC1 or CV_8UC3) given
// `scribbles` (CV_8UC3, BGR, same size; see the top of this file).
StatusOr<ContourResult> ExtractContour(const cv::Mat& image, const cv::Mat& scribbles,
                                       const ContourRunOptions& options, ParallelExecutor& executor,
                                       const TemperingCallback& callback = {},
                                       RunSummary* summary = nullptr);

// The boundary edges of the object triangles of `process` chained into
// closed rings, oriented as ContourResult::rings says. At a vertex where
// the object pinches, each ring turns into the object triangle next to the
// one it came through, so rings never cross. Deterministic (vertex ids).
std::vector<Polyline> ChainObjectBoundary(const DelaunayProcess& process);

// The object triangles of `process` rasterized onto width x height.
cv::Mat RasterizeObject(const DelaunayProcess& process, int width, int height);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_CONTOUR_H_
