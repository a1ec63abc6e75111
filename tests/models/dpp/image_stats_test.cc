#include "models/dpp/image_stats.h"

#include <cmath>

#include <gtest/gtest.h>

#include "engine/rng.h"

namespace parsimony::models::dpp {
namespace {

cv::Mat RandomImage(int w, int h, int type, uint64_t seed) {
  cv::Mat m(h, w, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 255);
  return m;
}

void ExpectNear(const PixelSums& a, const PixelSums& b, int channels) {
  EXPECT_EQ(a.count, b.count);
  EXPECT_NEAR(a.sum_px, b.sum_px, 1e-6 * std::max(1.0, std::fabs(b.sum_px)));
  EXPECT_NEAR(a.sum_py, b.sum_py, 1e-6 * std::max(1.0, std::fabs(b.sum_py)));
  EXPECT_NEAR(a.sum_pxx, b.sum_pxx, 1e-6 * std::max(1.0, std::fabs(b.sum_pxx)));
  EXPECT_NEAR(a.sum_pxy, b.sum_pxy, 1e-6 * std::max(1.0, std::fabs(b.sum_pxy)));
  EXPECT_NEAR(a.sum_pyy, b.sum_pyy, 1e-6 * std::max(1.0, std::fabs(b.sum_pyy)));
  for (int c = 0; c < channels; ++c) {
    EXPECT_NEAR(a.sum[c], b.sum[c], 1e-6 * std::max(1.0, std::fabs(b.sum[c])));
    EXPECT_NEAR(a.sum_sq[c], b.sum_sq[c], 1e-6 * std::max(1.0, std::fabs(b.sum_sq[c])));
    EXPECT_NEAR(a.sum_x[c], b.sum_x[c], 1e-6 * std::max(1.0, std::fabs(b.sum_x[c])));
    EXPECT_NEAR(a.sum_y[c], b.sum_y[c], 1e-6 * std::max(1.0, std::fabs(b.sum_y[c])));
  }
}

TEST(ImageStatsTest, RowSumsEqualPixelByPixelSums) {
  const cv::Mat image = RandomImage(64, 48, CV_8UC3, 1);
  const ImageStats stats(image);
  Rng rng(2);
  for (int i = 0; i < 500; ++i) {
    // Corners slightly outside the image too: clipping must agree.
    auto p = [&] { return Vec2(rng.Uniform(-5, 69), rng.Uniform(-5, 53)); };
    const Vec2 a = p(), b = p(), c = p();
    ExpectNear(stats.Triangle(a, b, c), stats.TriangleBruteForce(a, b, c), 3);
  }
  // Integer and half-integer corners: every tie of the coverage rule.
  for (int i = 0; i < 300; ++i) {
    auto q = [&] {
      return Vec2(0.5 * rng.UniformInt(int64_t{0}, int64_t{128}),
                  0.5 * rng.UniformInt(int64_t{0}, int64_t{96}));
    };
    const Vec2 a = q(), b = q(), c = q();
    ExpectNear(stats.Triangle(a, b, c), stats.TriangleBruteForce(a, b, c), 3);
  }
}

TEST(ImageStatsTest, CountLiesBetweenStrictAndClosedInsideCounts) {
  const ImageStats stats(RandomImage(40, 40, CV_32FC1, 3));
  Rng rng(4);
  for (int i = 0; i < 200; ++i) {
    const Vec2 a(rng.Uniform(0, 40), rng.Uniform(0, 40)), b(rng.Uniform(0, 40), rng.Uniform(0, 40)),
        c(rng.Uniform(0, 40), rng.Uniform(0, 40));
    const double area2 = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::fabs(area2) < 1e-9) continue;
    int strict = 0, closed = 0;
    for (int y = 0; y < 40; ++y) {
      for (int x = 0; x < 40; ++x) {
        const Vec2 p(x + 0.5, y + 0.5);
        auto side = [&](const Vec2& u, const Vec2& v) {
          return ((v - u).x() * (p - u).y() - (v - u).y() * (p - u).x()) * (area2 > 0 ? 1 : -1);
        };
        const double s1 = side(a, b), s2 = side(b, c), s3 = side(c, a);
        strict += s1 > 0 && s2 > 0 && s3 > 0;
        closed += s1 >= 0 && s2 >= 0 && s3 >= 0;
      }
    }
    const double n = stats.Triangle(a, b, c).count;
    EXPECT_GE(n, strict);
    EXPECT_LE(n, closed);
  }
}

TEST(ImageStatsTest, ATriangulationOfTheImageCoversEveryPixelOnce) {
  const int w = 57, h = 43;
  const cv::Mat image = RandomImage(w, h, CV_8UC1, 5);
  const ImageStats stats(image);
  // A jittered grid of vertices (borders kept on the border), two triangles
  // per cell, including vertices on pixel centres and pixel corners.
  Rng rng(6);
  const int n = 7;
  std::vector<Vec2> v((n + 1) * (n + 1));
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      double x = w * static_cast<double>(i) / n, y = h * static_cast<double>(j) / n;
      if (i > 0 && i < n) x += rng.Uniform(-2, 2);
      if (j > 0 && j < n) y += rng.Uniform(-2, 2);
      if ((i + j) % 3 == 0 && i > 0 && i < n && j > 0 && j < n) {
        x = std::round(x) + 0.5;  // exactly on a pixel centre
        y = std::round(y) + 0.5;
      }
      v[j * (n + 1) + i] = Vec2(x, y);
    }
  }
  PixelSums total;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const Vec2 &a = v[j * (n + 1) + i], &b = v[j * (n + 1) + i + 1],
                 &c = v[(j + 1) * (n + 1) + i], &d = v[(j + 1) * (n + 1) + i + 1];
      total += stats.Triangle(a, b, d);
      total += stats.Triangle(a, d, c);
    }
  }
  EXPECT_EQ(total.count, w * h);
  EXPECT_NEAR(total.sum[0], cv::sum(image)[0], 1e-6);
}

}  // namespace
}  // namespace parsimony::models::dpp
