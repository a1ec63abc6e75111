// Line drawings with exact ground truth, generated from a seed, for tests,
// benchmarks and the bundled examples.
#ifndef PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_
#define PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::testing {

struct DrawingOptions {
  int width = 512;
  int height = 512;
  int num_curves = 12;
  // Fraction of curves that start on another curve (T-junctions).
  double t_junction_fraction = 0.3;
  // Stroke width in pixels.
  double thickness = 2.0;
  // Each curve drawn as this many jittered strokes (1: clean).
  int strokes_per_curve = 1;
  // Jitter of the strokes' control points, pixels.
  double stroke_jitter = 1.5;
  // Distance of curve ends from the image border, pixels.
  double margin = 24;
  uint64_t seed = 1;
};

struct Drawing {
  cv::Mat image;                 // CV_8UC1, white paper, black ink
  std::vector<Bezier> curves;    // the true centerlines
};

Drawing GenerateDrawing(const DrawingOptions& options);

// Draws `curve` on `image` (8-bit, any channels) as an antialiased stroke of
// `thickness` pixels in `color`.
void DrawCurve(const Bezier& curve, double thickness, const cv::Scalar& color,
               cv::Mat* image);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_
