#include "tests/support/drawings.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::testing {

void DrawCurve(const Bezier& curve, double thickness, const cv::Scalar& color,
               cv::Mat* image) {
  // Sub-pixel coordinates through OpenCV's fixed-point shift, so that the
  // stroke sits where the curve is, not rounded to pixel centres.
  constexpr int kShift = 4;
  const double scale = 1 << kShift;
  const int samples = std::max(16, static_cast<int>(curve.Length() / 2));
  std::vector<cv::Point> pts;
  for (const Vec2& p : curve.Sample(samples)) {
    // Pixel centres are at +0.5 (engine/README.md); OpenCV's are at 0.
    pts.emplace_back(cvRound((p.x() - 0.5) * scale), cvRound((p.y() - 0.5) * scale));
  }
  cv::polylines(*image, pts, false, color,
                std::max(1, static_cast<int>(std::lround(thickness))), cv::LINE_AA,
                kShift);
}

Drawing GenerateDrawing(const DrawingOptions& o) {
  Rng rng(StreamKey{o.seed, 0, 0, 0, 0x4452415747});  // "DRAWG"
  Drawing d;
  d.image = cv::Mat(o.height, o.width, CV_8UC1, cv::Scalar(255));
  auto random_point = [&] {
    return Vec2(rng.Uniform(o.margin, o.width - o.margin),
                rng.Uniform(o.margin, o.height - o.margin));
  };
  auto clamp = [&](Vec2 p) {
    p.x() = std::clamp(p.x(), o.margin, o.width - o.margin);
    p.y() = std::clamp(p.y(), o.margin, o.height - o.margin);
    return p;
  };
  const double diag = std::hypot(o.width, o.height);
  for (int c = 0; c < o.num_curves; ++c) {
    Vec2 a = random_point();
    if (!d.curves.empty() && rng.Uniform() < o.t_junction_fraction) {
      const Bezier& host = d.curves[rng.UniformInt(uint64_t(d.curves.size()))];
      a = host.Eval(rng.Uniform(0.3, 0.7));
    }
    // A long, gently bent curve: end 0.25-0.5 diagonals away, inner control
    // points off the chord by at most a third of its length.
    const double angle = rng.Uniform(0, 2 * M_PI);
    const double len = rng.Uniform(0.25, 0.5) * diag;
    const Vec2 b = clamp(a + len * Vec2(std::cos(angle), std::sin(angle)));
    const Vec2 chord = b - a;
    const Vec2 normal(-chord.y(), chord.x());
    const Vec2 c1 = clamp(a + chord / 3 + rng.Uniform(-0.33, 0.33) * normal);
    const Vec2 c2 = clamp(a + 2 * chord / 3 + rng.Uniform(-0.33, 0.33) * normal);
    if (chord.norm() < 20) {
      --c;
      continue;
    }
    d.curves.push_back(Bezier({a, c1, c2, b}));
  }
  for (const Bezier& curve : d.curves) {
    for (int s = 0; s < o.strokes_per_curve; ++s) {
      Bezier stroke = curve;
      if (o.strokes_per_curve > 1) {
        for (Vec2& p : stroke.mutable_control_points()) {
          p += o.stroke_jitter * Vec2(rng.Normal(), rng.Normal());
        }
      }
      DrawCurve(stroke, o.thickness, cv::Scalar(0), &d.image);
    }
  }
  return d;
}

}  // namespace parsimony::testing
