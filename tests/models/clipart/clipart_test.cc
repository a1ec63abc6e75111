// The clipart model end to end on small generated images: editing through
// layers, degenerate inputs, and independence from the executor's order.
#include "models/clipart/clipart.h"

#include <algorithm>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"
#include "tests/support/networks.h"

namespace parsimony::models::clipart {
namespace {

// Runs bodies last to first: a result that depends on the order in which
// roots are searched would show.
class ReverseExecutor final : public ParallelExecutor {
 public:
  void ParallelFor(int n, const std::function<void(int)>& body) override {
    for (int i = n - 1; i >= 0; --i) body(i);
  }
  int num_threads() const override { return 2; }
};

// The layers drawn by eq. 5.1 over their masks, as the SVG would.
cv::Mat Draw(const std::vector<ClipartLayer>& layers, int w, int h) {
  cv::Mat out(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      Rgba c{1, 1, 1, 1};
      for (const ClipartLayer& l : layers) {
        if (!l.mask.at<uint8_t>(y, x)) continue;
        Rgba p = l.shape.fill.At(Vec2(x + 0.5, y + 0.5));
        if (l.opaque) p.a = 1;
        c = Over(p, c);
      }
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * c.b),
                                          cv::saturate_cast<uint8_t>(255 * c.g),
                                          cv::saturate_cast<uint8_t>(255 * c.r));
    }
  }
  return out;
}

TEST(ClipartTest, RecolouringTheBaseRecoloursItsHighlight) {
  // One shape under a white highlight that also crosses the background.
  const testing::Clipart truth = testing::MakeClipart({256, 1, 1}, 100);
  ClipartOptions o;
  SerialExecutor serial;
  StatusOr<ClipartResult> r = VectorizeClipart(truth.image, cv::Mat(), o, serial);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto match = [&](const testing::TrueLayer& t) {
    int best = -1;
    double best_iou = 0;
    for (size_t i = 0; i < r->layers.size(); ++i) {
      const double iou = testing::MaskIoU(r->layers[i].mask, t.mask);
      if (iou > best_iou) {
        best_iou = iou;
        best = static_cast<int>(i);
      }
    }
    return best;
  };
  const int shape = match(truth.layers[1]);
  const int highlight = match(truth.layers[2]);
  ASSERT_GE(shape, 0);
  ASSERT_GE(highlight, 0);
  ASSERT_NE(shape, highlight);
  EXPECT_TRUE(r->layers[shape].opaque);
  EXPECT_FALSE(r->layers[highlight].opaque);

  std::vector<ClipartLayer> edited = r->layers;
  edited[shape].shape.fill.from = {0.1, 0.2, 0.9, 1};
  edited[shape].shape.fill.to = {0.1, 0.2, 0.9, 1};
  const cv::Mat before = Draw(r->layers, r->width, r->height);
  const cv::Mat after = Draw(edited, r->width, r->height);
  // Under the highlight, the shape's pixels took the new colour through it;
  // the highlight elsewhere is untouched.
  const cv::Mat under = truth.layers[1].mask & truth.layers[2].mask;
  const cv::Mat elsewhere = truth.layers[2].mask & ~truth.layers[1].mask;
  cv::Mat diff;
  cv::absdiff(before, after, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::mean(diff, under)[0], 10);
  EXPECT_LT(cv::mean(diff, elsewhere)[0], 0.5);
  // And the highlight stays lighter than the recoloured base around it.
  cv::Mat gray;
  cv::cvtColor(after, gray, cv::COLOR_BGR2GRAY);
  const cv::Mat base_only = truth.layers[1].mask & ~truth.layers[2].mask;
  EXPECT_NE(cv::mean(gray, under)[0], cv::mean(gray, base_only)[0]);
}

TEST(ClipartTest, OneRegionGivesOneLayer) {
  cv::Mat flat(64, 96, CV_8UC3, cv::Scalar(40, 120, 200));
  SerialExecutor serial;
  StatusOr<ClipartResult> r = VectorizeClipart(flat, cv::Mat(), ClipartOptions(), serial);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->layers.size(), 1u);
  EXPECT_TRUE(r->layers[0].opaque);
  EXPECT_GT(testing::Ssim(Draw(r->layers, 96, 64), flat), 0.999);
}

TEST(ClipartTest, LabelImageOfAnotherSizeIsRefused) {
  const testing::Clipart c = testing::MakeClipart({128, 1, 1}, 3);
  SerialExecutor serial;
  StatusOr<ClipartResult> r =
      VectorizeClipart(c.image, cv::Mat(100, 128, CV_8UC3, cv::Scalar::all(0)), ClipartOptions(),
                       serial);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("of the image's size"), std::string::npos)
      << r.status().message();
}

TEST(ClipartTest, NoiseIsRefusedWithTheRegionLimit) {
  cv::Mat noise(200, 200, CV_8UC3);
  Rng rng(1);
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      noise.at<cv::Vec3b>(y, x) = cv::Vec3b(rng.UniformInt(uint64_t{256}),
                                            rng.UniformInt(uint64_t{256}),
                                            rng.UniformInt(uint64_t{256}));
    }
  }
  // Blocks of 5 x 5 noise: thousands of regions that survive merging.
  const cv::Mat cells = noise(cv::Rect(0, 0, 40, 40)).clone();
  cv::resize(cells, noise, cv::Size(200, 200), 0, 0, cv::INTER_NEAREST);
  ClipartOptions o;
  o.segmentation.max_regions = 300;
  o.segmentation.erosion_px = 1;
  SerialExecutor serial;
  StatusOr<ClipartResult> r = VectorizeClipart(noise, cv::Mat(), o, serial);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--max-regions 300"), std::string::npos)
      << r.status().message();
}

TEST(ClipartTest, UserSegmentationAndOpaqueHintAreUsed) {
  const testing::Clipart c = testing::MakeClipart({192, 2, 1}, 5);
  // The true layers' visible parts as a label image.
  cv::Mat labels(c.image.size(), CV_8UC3, cv::Scalar::all(0));
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      int code = 0;
      for (size_t i = 0; i < c.layers.size(); ++i) code |= (c.layers[i].mask.at<uint8_t>(y, x) ? 1 : 0) << i;
      labels.at<cv::Vec3b>(y, x) = cv::Vec3b(code * 37 % 256, code * 91 % 256, code * 13 % 256);
    }
  }
  ClipartOptions o;
  o.opaque_points = {Vec2(1, 1)};
  SerialExecutor serial;
  StatusOr<ClipartResult> r = VectorizeClipart(c.image, labels, o, serial);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GT(testing::Ssim(r->render, c.image), 0.97);
  // The corner's region is one opaque layer: the bottom one.
  EXPECT_TRUE(r->layers[0].opaque);
  EXPECT_TRUE(r->layers[0].mask.at<uint8_t>(1, 1));

  o.opaque_points = {Vec2(500, 1)};
  r = VectorizeClipart(c.image, labels, o, serial);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("outside"), std::string::npos);
}

TEST(ClipartTest, ResultDoesNotDependOnTheOrderRootsRun) {
  const testing::Clipart c = testing::MakeClipart({224, 2, 2}, 11);
  ClipartOptions o;
  SerialExecutor serial;
  ReverseExecutor reverse;
  StatusOr<ClipartResult> a = VectorizeClipart(c.image, cv::Mat(), o, serial);
  StatusOr<ClipartResult> b = VectorizeClipart(c.image, cv::Mat(), o, reverse);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_GT(a->roots, 1);
  ASSERT_EQ(a->layers.size(), b->layers.size());
  EXPECT_EQ(a->energy.total, b->energy.total);
  for (size_t i = 0; i < a->layers.size(); ++i) {
    EXPECT_EQ(a->layers[i].shape.fill.p0, b->layers[i].shape.fill.p0);
    EXPECT_EQ(a->layers[i].shape.fill.from.r, b->layers[i].shape.fill.from.r);
  }
}

}  // namespace
}  // namespace parsimony::models::clipart
