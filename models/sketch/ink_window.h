// What the sketch model's finalization (models/sketch/finalize.cc) measures
// curves against around a junction: the ink in a disc, and the strokes the
// curves draw there. Internal to the sketch model.
#ifndef PARSIMONY_MODELS_SKETCH_INK_WINDOW_H_
#define PARSIMONY_MODELS_SKETCH_INK_WINDOW_H_

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::models::sketch::internal {

// How far the strokes drawn by curves miss the ink in a disc around a
// junction: the sum over its pixels of |drawn coverage - ink|, coverage
// falling from 1 to 0 over the pixel at the stroke's edge, so that it
// varies smoothly as a curve moves. The curves that do not move are drawn
// once; Mismatch adds the moving ones.
class InkWindow {
 public:
  InkWindow(const cv::Mat& ink, const Vec2& centre, double radius);
  void AddFixed(const Bezier& c, double width);
  // The skeleton's widths are estimates, and a drawn stroke wider or
  // narrower than its ink pulls the search toward more or less overlap
  // with its neighbours: all widths are scaled by the factor that makes
  // the strokes of `moving` and the fixed ones match the ink best as they
  // stand.
  void FitWidths(const std::vector<std::pair<Bezier, double>>& moving);
  double Mismatch(const std::vector<std::pair<Bezier, double>>& moving) const;

 private:
  void SetScale(double scale);
  void Draw(const Bezier& c, double width, std::vector<double>* cover) const;

  Vec2 centre_;
  double radius_;
  double scale_ = 1;
  std::vector<std::pair<Bezier, double>> fixed_curves_;
  std::vector<Vec2> pixels_;
  std::vector<double> ink_, fixed_;
};

// The t in [lo, hi] minimizing f, by golden section over `iterations`
// steps (f unimodal there): the last bracket's middle; *f_min the lower of
// its two inner values.
template <typename F>
double GoldenSection(const F& f, double lo, double hi, int iterations, double* f_min) {
  const double phi = 0.5 * (std::sqrt(5.0) - 1);
  double a = hi - phi * (hi - lo), b = lo + phi * (hi - lo);
  double fa = f(a), fb = f(b);
  for (int iter = 0; iter < iterations; ++iter) {
    if (fa < fb) {
      hi = b; b = a; fb = fa; a = hi - phi * (hi - lo); fa = f(a);
    } else {
      lo = a; a = b; fa = fb; b = lo + phi * (hi - lo); fb = f(b);
    }
  }
  if (f_min) *f_min = std::min(fa, fb);
  return 0.5 * (lo + hi);
}

}  // namespace parsimony::models::sketch::internal

#endif  // PARSIMONY_MODELS_SKETCH_INK_WINDOW_H_
