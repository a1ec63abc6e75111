// Generated cliparts with exact truth: a background and a few opaque shapes
// filled with 2-stop linear gradients, with semi-transparent shapes laid
// across their borders (so that X-junctions form), rendered anti-aliased
// (4 x 4 samples per pixel) by eq. 5.1. Shapes, sizes, colours, gradient
// directions and opacities vary with the seed.
#ifndef PARSIMONY_TESTS_SUPPORT_CLIPARTS_H_
#define PARSIMONY_TESTS_SUPPORT_CLIPARTS_H_

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::testing {

struct TrueLayer {
  LinearGradient fill;  // opacity in from.a / to.a (1 for opaque layers)
  bool opaque = true;
  cv::Mat mask;         // 8-bit, 255 where the pixel centre is inside
  double mean_opacity = 1;  // over the mask
};

struct Clipart {
  cv::Mat image;                 // 8-bit BGR
  std::vector<TrueLayer> layers; // bottom first
};

struct ClipartSpec {
  int size_px = 320;
  int opaque_shapes = 2;       // besides the background
  int transparent_shapes = 1;
};

// A clipart of `spec` drawn from `seed`; every layer stays visible over at
// least 1.5 % of the image.
Clipart MakeClipart(const ClipartSpec& spec, uint64_t seed);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_CLIPARTS_H_
