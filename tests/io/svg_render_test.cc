// Renders a document with rsvg-convert (librsvg, what most viewers agree
// with) and compares the result with a raster drawn here analytically, pixel
// by pixel, from the same geometry. Passing means the writer's coordinates,
// colours, gradient units and stroke attributes mean what the engine means.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "io/image.h"
#include "io/svg.h"
#include "tests/io/temp_dir.h"
#include "tests/support/metrics.h"

namespace parsimony::io {
namespace {

constexpr int kWidth = 200;
constexpr int kHeight = 150;

// The gradient rectangle [20, 180] x [20, 130] has pixel-aligned edges, so
// the coverage of every pixel is 0 or 1 and the reference needs no
// antialiasing there.
const LinearGradient& Gradient() {
  static const LinearGradient g = [] {
    LinearGradient g;
    g.p0 = Vec2(20, 75);
    g.p1 = Vec2(180, 75);
    g.from = Rgba{1, 0, 0, 1};
    g.to = Rgba{0, 0, 1, 0.5};
    return g;
  }();
  return g;
}

const Bezier& Curve() {
  static const Bezier b(
      {Vec2(30, 110), Vec2(70, 10), Vec2(130, 140), Vec2(170, 40)});
  return b;
}

constexpr double kStrokeWidth = 4;

SvgDocument Document() {
  SvgDocument doc;
  doc.width_px = kWidth;
  doc.height_px = kHeight;
  doc.background = Rgba{1, 1, 1, 1};

  SvgPath rect;
  rect.id = "rect";
  rect.polylines.push_back(Polyline{
      {Vec2(20, 20), Vec2(180, 20), Vec2(180, 130), Vec2(20, 130)}, true});
  rect.fill = Gradient();

  SvgPath curve;
  curve.id = "curve";
  curve.curves.push_back(BezierPath{{Curve()}, false});
  SvgStroke stroke;
  stroke.paint = Rgba{0, 0, 0, 1};
  stroke.width_px = kStrokeWidth;
  stroke.cap = SvgLineCap::kRound;
  curve.stroke = stroke;

  SvgGroup group;
  group.id = "art";
  group.children = {rect, curve};
  doc.elements.push_back(group);
  return doc;
}

double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

// BGR reference: the gradient composited over white (LinearGradient::At,
// non-premultiplied), then the stroke with coverage
// clamp(w / 2 - d + 0.5, 0, 1), d the distance of the pixel centre to the
// curve (a 2000-chord polyline: chords deviate < 0.001 px). Distances are
// only needed within w / 2 + 0.5 of the curve, so each chord updates the
// pixels near it rather than every pixel visiting every chord.
cv::Mat Reference() {
  const std::vector<Vec2> samples = Curve().Sample(2000);
  const double reach = kStrokeWidth / 2 + 1;
  cv::Mat distance(kHeight, kWidth, CV_64F, cv::Scalar(1e9));
  for (size_t i = 1; i < samples.size(); ++i) {
    const Vec2& a = samples[i - 1];
    const Vec2& b = samples[i];
    const int x0 = std::max(
        0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - reach)));
    const int x1 =
        std::min(kWidth - 1,
                 static_cast<int>(std::ceil(std::max(a.x(), b.x()) + reach)));
    const int y0 = std::max(
        0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - reach)));
    const int y1 =
        std::min(kHeight - 1,
                 static_cast<int>(std::ceil(std::max(a.y(), b.y()) + reach)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        double& d = distance.at<double>(y, x);
        d = std::min(d, SegmentDistance(Vec2(x + 0.5, y + 0.5), a, b));
      }
    }
  }

  cv::Mat out(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const Vec2 p(x + 0.5, y + 0.5);
      Rgba c{1, 1, 1, 1};
      if (p.x() > 20 && p.x() < 180 && p.y() > 20 && p.y() < 130) {
        c = Over(Gradient().At(p), c);
      }
      const double d = distance.at<double>(y, x);
      const double coverage = std::clamp(kStrokeWidth / 2 - d + 0.5, 0.0, 1.0);
      c = Over(Rgba{0, 0, 0, coverage}, c);
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(c.b * 255),
                    cv::saturate_cast<uint8_t>(c.g * 255),
                    cv::saturate_cast<uint8_t>(c.r * 255));
    }
  }
  return out;
}

TEST(SvgRenderTest, RsvgRenderMatchesAnalyticRaster) {
  TempDir dir;
  const std::string svg = dir.File("in.svg");
  const std::string png = dir.File("out.png");
  const SvgDocument doc = Document();
  ASSERT_TRUE(doc.Check().ok()) << doc.Check().ToString();
  ASSERT_TRUE(WriteSvg(svg, doc).ok());

  const std::string command = std::string("'") + PARSIMONY_RSVG_CONVERT +
                              "' -w " + std::to_string(kWidth) + " -h " +
                              std::to_string(kHeight) + " -b white -o '" + png +
                              "' '" + svg + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;

  ImageLoadOptions options;
  options.color = ImageLoadOptions::Color::kBgr;
  const StatusOr<LoadedImage> rendered = LoadImage(png, options);
  ASSERT_TRUE(rendered.ok()) << rendered.status().ToString();
  ASSERT_EQ(rendered->width, kWidth);
  ASSERT_EQ(rendered->height, kHeight);

  const cv::Mat reference = Reference();
  const double ssim = testing::Ssim(rendered->pixels, reference);
  RecordProperty("ssim", std::to_string(ssim));
  EXPECT_GE(ssim, 0.99) << "PSNR " << testing::Psnr(rendered->pixels, reference)
                        << " dB";

  // Away from the stroke the gradient must match closely, not just
  // structurally: this pins gradientUnits, the stop colours and opacities.
  for (const int x : {25, 60, 100, 140, 175}) {
    const int y = 25;
    const cv::Vec3b got = rendered->pixels.at<cv::Vec3b>(y, x);
    const cv::Vec3b want = reference.at<cv::Vec3b>(y, x);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(got[c], want[c], 3)
          << "pixel (" << x << ", " << y << ") channel " << c;
    }
  }
}

}  // namespace
}  // namespace parsimony::io
