// A layer of the clipart model (thesis 5.1): colour C(p) = c0 + c1 Oᵀp and
// opacity A(p) = a0 + a1 Oᵀp along one orientation O, composited bottom to
// top by eq. 5.1, I_n = A_n C_n + (1 - A_n) I_{n-1}. This file holds the
// parameters, their evaluation, and the fits a tree-search node needs:
// a closed-form opaque fit (linear least squares, then the colour field
// projected on one direction), a Levenberg–Marquardt fit (Ceres) of a
// semi-transparent layer over known colours, the X-junction derivation of
// opacity (eq. 5.6-5.8) and the joint refit of every layer of a solution.
#ifndef PARSIMONY_MODELS_CLIPART_LAYER_H_
#define PARSIMONY_MODELS_CLIPART_LAYER_H_

#include <algorithm>
#include <array>
#include <vector>

#include <Eigen/Core>

namespace parsimony::models::clipart {

using Color = Eigen::Vector3d;  // RGB in [0, 1]

// Positions are normalized so that parameters have one scale whatever the
// image size: q = (p - centre) / half of the longer side, q in [-1, 1]².
struct Frame {
  double cx = 0, cy = 0, scale = 1;
  Frame() = default;
  Frame(int width, int height)
      : cx(width / 2.0), cy(height / 2.0), scale(std::max(width, height) / 2.0) {}
  Eigen::Vector2d Normalize(double x, double y) const {
    return {(x - cx) / scale, (y - cy) / scale};
  }
};

// A semi-transparent layer whose opacity exceeds this everywhere it is
// seen is opaque (thesis 5.1).
constexpr double kOpaqueAlpha = 0.999;

// The nine numbers of a layer, in the order Ceres sees them.
struct LayerParams {
  static constexpr int kSize = 9;
  // theta, c0 (3), c1 (3), a0, a1. Opaque layers keep a0 = 1, a1 = 0.
  std::array<double, kSize> v{0, 0.5, 0.5, 0.5, 0, 0, 0, 1, 0};
  bool opaque = true;

  double theta() const { return v[0]; }
  // Position along O of a normalized point.
  double S(const Eigen::Vector2d& q) const;
  Color ColorAt(double s) const;    // clamped to [0, 1]
  double AlphaAt(double s) const;   // clamped to [0, 1]; 1 for opaque
  // A constant opaque colour.
  static LayerParams Solid(const Color& c);
  // Opaque from now on (opacity 1 everywhere).
  void MakeOpaque() {
    opaque = true;
    v[7] = 1;
    v[8] = 0;
  }
};

// A pixel sample: its normalized position and its colour.
struct Sample {
  Eigen::Vector2d q;
  Color color;
};

// Colour of a stack (bottom opaque layer first) at q.
Color Composite(const std::vector<const LayerParams*>& stack, const Eigen::Vector2d& q);
// The same at every sample.
std::vector<Color> Composite(const std::vector<const LayerParams*>& stack,
                             const std::vector<Sample>& samples);

// An opaque layer under known semi-transparent layers `above` (may be
// empty) that best explains the samples: the affine colour field solved by
// linear least squares, then projected on its dominant direction (a 2-stop
// gradient varies along one direction only).
LayerParams FitOpaque(const std::vector<Sample>& samples,
                      const std::vector<const LayerParams*>& above);

// Whether the layer's opacity exceeds kOpaqueAlpha at every sample.
bool SolidOver(const LayerParams& l, const std::vector<Sample>& samples);

// A semi-transparent layer over known colours (`background[i]` is the
// colour under sample i) fitted to `samples` by Levenberg–Marquardt from an
// opacity guess of 0.5.
LayerParams FitTransparent(const std::vector<Sample>& samples, const std::vector<Color>& background,
                           int max_iterations);

// Eq. 5.8: the opacity of a new layer seen over two known backgrounds. At
// the samples of both regions, `upper1`/`upper2` are the regions' colours
// extended (polynomial fits), `lower1`/`lower2` the known layers below them;
// 1 - A(p) = <I1 - I2, L1 - L2> / |L1 - L2|². A is fitted linearly in p, O
// taken from its gradient, then the colour solved as a quadratic problem on
// the samples, each over its own region's background. Returns false when
// the two backgrounds are too alike to tell the opacity.
bool DeriveXJunctionLayer(const std::vector<Sample>& samples, const std::vector<Color>& upper1,
                          const std::vector<Color>& upper2, const std::vector<Color>& lower1,
                          const std::vector<Color>& lower2, const std::vector<Color>& background,
                          LayerParams* out);

// A least-squares polynomial colour field of total degree `degree` (0-3)
// over a region's samples, evaluated anywhere (the extension of 5.2.3).
class PolynomialField {
 public:
  PolynomialField() = default;
  PolynomialField(const std::vector<Sample>& samples, int degree);
  Color At(const Eigen::Vector2d& q) const;

 private:
  int degree_ = 0;
  Eigen::MatrixXd coefficients_;  // terms x 3
};

// Joint refit (Levenberg–Marquardt) of the layers in `free` over all
// regions; regions[r] lists region r's stack (layer indices, bottom first)
// and samples[r] its samples. Layers not in `free` stay fixed. `areas`
// (pixels per region), when given, weighs each region's samples by the
// pixels they stand for, as U does; without it every region's samples
// count alike.
void RefitLayers(std::vector<LayerParams>& layers, const std::vector<int>& free,
                 const std::vector<std::vector<int>>& stacks,
                 const std::vector<const std::vector<Sample>*>& samples, int max_iterations,
                 const std::vector<double>* areas = nullptr);

// Mean over samples of |I - composite|² (RGB summed), the per-pixel
// fidelity of eq. 5.3.
double StackError(const std::vector<const LayerParams*>& stack, const std::vector<Sample>& samples);

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_LAYER_H_
