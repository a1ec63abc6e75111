// Line drawings with exact ground truth, generated from a seed, for tests,
// benchmarks and the bundled examples.
#ifndef PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_
#define PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_

#include <cstdint>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::testing {

struct DrawingOptions {
  int width = 512;
  int height = 512;
  // Number of curves (chains of pieces).
  int num_curves = 12;
  // Each curve is a chain of 1..max_pieces cubic pieces joined with
  // continuous tangents.
  int max_pieces = 1;
  // Fraction of curves that start on another curve (T-junctions).
  double t_junction_fraction = 0.3;
  // Stroke width in pixels.
  double thickness = 2.0;
  // A varying width, as pens and brushes draw: `thickness` at a curve's
  // start, `thickness_end` at its end, linearly between (a tapered stroke;
  // <= 0: constant), times 1 + pressure · sin(6πt) (a hand's pressure, three
  // swells a curve; 0: none). Drawn with round ends.
  double thickness_end = 0;
  double pressure = 0;
  // Each curve drawn as this many jittered strokes (1: clean); with
  // min_strokes_per_curve > 0, a number drawn per curve in
  // [min_strokes_per_curve, strokes_per_curve].
  int strokes_per_curve = 1;
  int min_strokes_per_curve = 0;
  // Jitter of the strokes' control points, pixels.
  double stroke_jitter = 1.5;
  // Distance of curve ends from the image border, pixels.
  double margin = 24;
  // Longest chord of a curve in px, drawn in [0.45, 1] of it (0: 0.2-0.45
  // of the image diagonal). A page of many small drawings, as a large scan
  // holds, needs a length independent of the page size.
  double max_length_px = 0;
  // Filled dots (an i's dot, a full stop, a pupil) of diameters drawn in
  // [dot_min_px, dot_max_px], placed clear of the curves and of each other
  // (by `separation_px` plus the thickness). 0: none.
  int num_dots = 0;
  double dot_min_px = 3, dot_max_px = 10;
  // Curves closer than this (px, plus the thickness) must cross at a clear
  // angle; free ends stay this far from other curves. 0 disables the
  // rejection sampling (any placement).
  double separation_px = 14;
  uint64_t seed = 1;
};

struct Junction {
  Vec2 position;
  char type = 'X';  // 'X' crossing, 'T' a curve starting on another
};

struct Drawing {
  cv::Mat image;                 // CV_8UC1, white paper, black ink
  std::vector<Bezier> curves;    // the true centerlines: every piece
  int num_chains = 0;            // curves as drawn (chains of pieces)
  std::vector<Junction> junctions;
  struct Dot {
    Vec2 centre;
    double diameter_px = 0;
  };
  std::vector<Dot> dots;
};

Drawing GenerateDrawing(const DrawingOptions& options);

// Draws `curve` on `image` (8-bit, any channels) as an antialiased stroke of
// `thickness` pixels in `color`.
void DrawCurve(const Bezier& curve, double thickness, const cv::Scalar& color,
               cv::Mat* image);

// Draws `curve` with width width_at(t) (t in [0, 1]), anti-aliased (each
// pixel covered by the disc of the nearest sample, with a 1 px ramp), with
// round ends.
void DrawVariableCurve(const Bezier& curve, const std::function<double(double)>& width_at,
                       const cv::Scalar& color, cv::Mat* image);

// Distances between two curve networks, by dense sampling (0.25 px).
struct NetworkDistance {
  double truth_to_result_px = 0;  // mean over truth samples of the distance to the result
  double result_to_truth_px = 0;  // and back
  double mean_px = 0;             // average of the two
  double max_px = 0;              // Hausdorff
};
NetworkDistance CompareNetworks(const std::vector<Bezier>& truth,
                                const std::vector<Bezier>& result);

// Fraction of `junctions` that have at least two distinct result curves
// passing within `tolerance_px`.
double JunctionRecall(const std::vector<Junction>& junctions,
                      const std::vector<Bezier>& result, double tolerance_px);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_DRAWINGS_H_
