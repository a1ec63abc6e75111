// A long CompressionModel chain at a fixed temperature must not grow in
// memory once its point count is stationary: births and deaths reuse the
// triangulation's storage, and undo records, caches and scratch buffers stay
// bounded. A leak of a few bytes per proposal shows up as megabytes here.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/chain.h"
#include "engine/rng.h"
#include "models/dpp/compression.h"
#include "tests/support/process_memory.h"

namespace parsimony::models::dpp {
namespace {

// A ramp background, a disc with a radial gradient and a flat triangle:
// smooth regions and sharp edges, so births have places worth taking.
cv::Mat Generated(int size) {
  cv::Mat img(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double u = static_cast<double>(x) / size, v = static_cast<double>(y) / size;
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * (0.5 * u + 0.1)),
                                          cv::saturate_cast<uint8_t>(255 * (0.4 * v + 0.2)),
                                          150);
    }
  }
  const cv::Point c(size * 0.35, size * 0.4);
  const int r = size / 5;
  for (int y = c.y - r; y <= c.y + r; ++y) {
    for (int x = c.x - r; x <= c.x + r; ++x) {
      const double d = std::hypot(x - c.x, y - c.y) / r;
      if (d <= 1) img.at<cv::Vec3b>(y, x) = cv::Vec3b(40, 40 + 150 * (1 - d), 220);
    }
  }
  const std::vector<cv::Point> poly = {{int(size * 0.6), int(size * 0.55)},
                                       {int(size * 0.9), int(size * 0.6)},
                                       {int(size * 0.75), int(size * 0.9)}};
  cv::fillConvexPoly(img, poly, cv::Scalar(30, 200, 90), cv::LINE_AA);
  return img;
}

// Counts and temperature measured on one core (10 to 15 s in all, Release):
// at T = 1e-7 the chain holds about 440 points after 30,000 proposals and
// fluctuates by a few percent from then on.
constexpr double kTemperature = 1e-7;
constexpr int64_t kWarmupProposals = 50000;
constexpr int64_t kRunProposals = 300000;
// A leak of 14 bytes per proposal would cross this.
constexpr double kMaxGrowthBytes = 4 << 20;

TEST(CompressionMemoryTest, ResidentMemoryStaysFlatOverALongChain) {
  if (testing::ResidentBytes() < 0) GTEST_SKIP() << "no /proc/self/status: memory unknown";
  auto problem = std::make_shared<CompressionProblem>(Generated(256), CompressionOptions());
  CompressionModel model(problem);
  Rng rng(7);
  const testing::StationaryRun r =
      testing::RunStationary(model, kTemperature, kWarmupProposals, kRunProposals, rng);
  r.Print();
  testing::ExpectFlatAndStationary(r, 100, kMaxGrowthBytes);
  // The incremental energy is still the energy after 350,000 moves: to
  // 1e-8 (rounding of 35x more updates than the 1e-9 check over 10,000 in
  // compression_test; a wrong ΔU shows as 1e-4 and more).
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-8 * model.Energy());
}

}  // namespace
}  // namespace parsimony::models::dpp
