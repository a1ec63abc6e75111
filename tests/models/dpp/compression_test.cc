#include "models/dpp/compression.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/tempering.h"
#include "tests/support/metrics.h"

namespace parsimony::models::dpp {
namespace {

// Flat regions and smooth gradients, generated: a linear background ramp,
// a disc with a radial gradient, a flat polygon.
cv::Mat Synthetic(int size, uint64_t seed) {
  cv::Mat img(size, size, CV_8UC3);
  Rng rng(seed);
  const double a = rng.Uniform(0.2, 0.8), b = rng.Uniform(0.2, 0.8);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double u = static_cast<double>(x) / size, v = static_cast<double>(y) / size;
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * (a * u + 0.1)),
                                          cv::saturate_cast<uint8_t>(255 * (b * v + 0.2)),
                                          cv::saturate_cast<uint8_t>(255 * 0.6));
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
  std::vector<cv::Point> poly = {{int(size * 0.6), int(size * 0.55)},
                                 {int(size * 0.9), int(size * 0.6)},
                                 {int(size * 0.75), int(size * 0.9)}};
  cv::fillConvexPoly(img, poly, cv::Scalar(30, 200, 90), cv::LINE_AA);
  return img;
}

std::vector<std::array<double, 5>> Sorted(const CompressionModel::Snapshot& s) {
  std::vector<std::array<double, 5>> out;
  for (size_t i = 0; i < s.points.size(); ++i) {
    out.push_back({s.points[i][0], s.points[i][1], s.colors[i][0], s.colors[i][1], s.colors[i][2]});
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(CompressionTest, DefaultsAreValid) { EXPECT_TRUE(CompressionOptions().Check().ok()); }

TEST(CompressionTest, EveryKernelFollowedByItsReverseRestoresStateAndEnergy) {
  auto problem = std::make_shared<CompressionProblem>(Synthetic(64, 1), CompressionOptions());
  CompressionModel model(problem);
  Rng rng(2);
  // Grow some points first.
  for (int i = 0; i < 3000; ++i) Step(model, 1e-4, rng, nullptr);
  ASSERT_GT(model.num_points(), 10);
  int feasible[4] = {0, 0, 0, 0};
  for (int i = 0; i < 3000; ++i) {
    const double before = model.Energy();
    const auto state = Sorted(model.Save());
    const Proposal p = model.Propose(rng);
    if (!p.feasible) continue;
    ++feasible[p.move];
    model.Reject();
    ASSERT_EQ(model.Energy(), before) << "move " << p.move;
    ASSERT_EQ(Sorted(model.Save()), state) << "move " << p.move;
  }
  for (int m = 0; m < 4; ++m) EXPECT_GT(feasible[m], 50) << "move " << m;
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * model.Energy());
}

TEST(CompressionTest, IncrementalEnergyMatchesRecomputationAfterManyMoves) {
  auto problem = std::make_shared<CompressionProblem>(Synthetic(64, 3), CompressionOptions());
  CompressionModel model(problem);
  Rng rng(4);
  for (int i = 0; i < 10000; ++i) Step(model, 1e-5, rng, nullptr);
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * model.Energy());
}

}  // namespace
}  // namespace parsimony::models::dpp

namespace parsimony::models::dpp {
namespace {

TEST(CompressionQualityTest, FlatRegionsAndGradientsWithFewPoints) {
  // Thesis Fig. 6.17: 2.8 K points give SSIM > 0.97 on 262 K pixels.
  const cv::Mat image = Synthetic(512, 1);
  CompressRunOptions o;
  SerialExecutor executor;
  auto result = CompressImage(image, o, executor);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const cv::Mat decoded = RenderPoints(*result, 3, 1.0);
  const double ssim = parsimony::testing::Ssim(image, decoded);
  std::printf("%zu points, SSIM %.4f\n", result->points.size(), ssim);
  EXPECT_LE(result->points.size(), 3000u);
  EXPECT_GE(ssim, 0.97);

  // Decoding at twice the size, then downsampling, matches the 1x decode.
  cv::Mat big = RenderPoints(*result, 3, 2.0), small;
  ASSERT_EQ(big.cols, 1024);
  cv::resize(big, small, image.size(), 0, 0, cv::INTER_AREA);
  EXPECT_GE(parsimony::testing::Ssim(decoded, small), 0.95);
}

TEST(CompressionQualityTest, FewerPointsAsAlphaGrows) {
  const cv::Mat image = Synthetic(128, 2);
  std::vector<size_t> points;
  // A decade apart: below about 1e-2 the prior is small against the
  // fidelity at these temperatures and 60,000 proposals from four corners
  // are birth-limited, so neighbouring α give counts within the seeds'
  // spread (1e-3 against 5e-3 came out either way over six seeds).
  for (double alpha : {5e-3, 5e-2, 3e-1}) {
    CompressRunOptions o;
    o.model.alpha = alpha;
    o.proposals = 60000;
    SerialExecutor executor;
    auto result = CompressImage(image, o, executor);
    ASSERT_TRUE(result.ok());
    points.push_back(result->points.size());
    std::printf("alpha %.0e: %zu points\n", alpha, points.back());
  }
  EXPECT_GT(points[0], points[1]);
  EXPECT_GT(points[1], points[2]);
}

}  // namespace
}  // namespace parsimony::models::dpp

namespace parsimony::models::dpp {
namespace {

TEST(CompressionTest, PointCapBoundsTheConfiguration) {
  CompressRunOptions o;
  o.model.alpha = 1e-5;  // the prior alone would add many more
  o.model.max_points = 20;
  o.proposals = 20000;
  SerialExecutor executor;
  auto result = CompressImage(Synthetic(64, 5), o, executor);
  ASSERT_TRUE(result.ok());
  EXPECT_LE(result->points.size(), 24u);  // 20 + the four corners
  EXPECT_GE(result->points.size(), 20u);
}

}  // namespace
}  // namespace parsimony::models::dpp

namespace parsimony::models::dpp {
namespace {

double MseOf(const cv::Mat& image, const CompressedImage& c) {
  auto problem = std::make_shared<CompressionProblem>(image, CompressionOptions());
  CompressionModel model(problem);
  model.Restore({c.points, c.colors});
  return model.Mse();
}

TEST(CompressionTest, JointColourRefitNeverRaisesTheError) {
  auto problem = std::make_shared<CompressionProblem>(Synthetic(96, 6), CompressionOptions());
  CompressionModel model(problem);
  Rng rng(7);
  for (int i = 0; i < 4000; ++i) Step(model, 1e-5, rng, nullptr);
  const double before = model.Mse();
  model.RefitColors();
  std::printf("MSE %.3g -> %.3g after the joint refit\n", before, model.Mse());
  EXPECT_LT(model.Mse(), before);
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * model.Energy());
  // At the optimum, a second refit changes nothing that matters.
  const double at_optimum = model.Mse();
  model.RefitColors();
  EXPECT_NEAR(model.Mse(), at_optimum, 1e-6 * at_optimum);
}

TEST(CompressionTest, TestedInsertionsNeverRaiseTheError) {
  auto problem = std::make_shared<CompressionProblem>(Synthetic(96, 8), CompressionOptions());
  CompressionModel model(problem);
  Rng rng(9);
  for (int i = 0; i < 4000; ++i) Step(model, 1e-5, rng, nullptr);
  model.RefitColors();
  const int n = model.num_points();
  const double before = model.Mse();
  const int inserted = model.InsertAtLargestErrors(20, 3, /*tested=*/true);
  EXPECT_GT(inserted, 0);
  EXPECT_EQ(model.num_points(), n + inserted);
  EXPECT_LE(model.Mse(), before);
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * model.Energy());
}

TEST(CompressionTest, ResizePointSetReachesTheCountOnTheGrid) {
  const cv::Mat image = Synthetic(128, 10);
  CompressRunOptions o;
  o.model.alpha = 1e-5;
  o.model.max_points = 150;
  o.proposals = 20000;
  SerialExecutor executor;
  auto result = CompressImage(image, o, executor);
  ASSERT_TRUE(result.ok());
  const int n = static_cast<int>(result->points.size()) - 4;
  const double mse = MseOf(image, *result);
  auto shrunk = ResizePointSet(image, *result, n - 30, o.model);
  ASSERT_TRUE(shrunk.ok());
  EXPECT_EQ(static_cast<int>(shrunk->points.size()) - 4, n - 30);
  // The cheapest fifth goes at little cost (it may even pay: the refit after
  // it sees the whole new geometry).
  EXPECT_LE(MseOf(image, *shrunk), mse * 1.5);
  auto grown = ResizePointSet(image, *result, n + 40, o.model);
  ASSERT_TRUE(grown.ok());
  const int added = static_cast<int>(grown->points.size()) - 4 - n;
  EXPECT_GT(added, 0);
  EXPECT_LE(added, 40);
  EXPECT_LE(MseOf(image, *grown), mse * 1.001);
  std::printf("%d points: MSE %.3g; %d: %.3g; %d: %.3g\n", n, mse, n - 30, MseOf(image, *shrunk),
              n + added, MseOf(image, *grown));
  for (const auto* c : {&*result, &*shrunk, &*grown}) {
    for (size_t i = 4; i < c->points.size(); ++i) {
      for (const double v : c->points[i]) EXPECT_EQ(v * 4, std::round(v * 4));
    }
  }
}

}  // namespace
}  // namespace parsimony::models::dpp
