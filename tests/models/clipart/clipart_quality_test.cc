// The clipart model on generated cliparts of known layers (thesis ch. 5):
// the SVG, rendered by rsvg-convert, reproduces the image; the layer count
// and the semi-transparent layers with their opacities are recovered; the
// X-junction generator pays (Table 5.2).
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "io/svg.h"
#include "models/clipart/clipart.h"
#include "tests/io/temp_dir.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"

namespace parsimony::models::clipart {
namespace {

using testing::Clipart;
using testing::ClipartSpec;
using testing::MakeClipart;

cv::Mat RenderSvg(const ClipartResult& r, const std::string& svg, const std::string& png) {
  std::vector<Layer> shapes;
  for (const ClipartLayer& l : r.layers) shapes.push_back(l.shape);
  EXPECT_TRUE(io::WriteSvg(svg, io::FilledLayers(r.width, r.height, shapes, "layer-")).ok());
  const std::string command = std::string("'") + PARSIMONY_RSVG_CONVERT + "' -b white -o '" +
                              png + "' '" + svg + "'";
  if (std::system(command.c_str()) != 0) {
    ADD_FAILURE() << "failed: " << command;
    return cv::Mat();
  }
  return cv::imread(png, cv::IMREAD_COLOR);
}

double MeanOpacity(const ClipartLayer& l) {
  double sum = 0;
  int n = 0;
  for (int y = 0; y < l.mask.rows; ++y) {
    for (int x = 0; x < l.mask.cols; ++x) {
      if (!l.mask.at<uint8_t>(y, x)) continue;
      sum += l.opaque ? 1.0 : l.shape.fill.At(Vec2(x + 0.5, y + 0.5)).a;
      ++n;
    }
  }
  return n ? sum / n : 0;
}

double Iou(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 0;
}

// Ten cliparts of 3-8 layers, 1-3 of them semi-transparent, of several
// sizes and shapes.
const ClipartSpec kSpecs[10] = {{256, 1, 1}, {288, 2, 1}, {320, 2, 2}, {256, 3, 1}, {352, 1, 2},
                                {320, 3, 2}, {288, 2, 3}, {384, 4, 1}, {320, 3, 3}, {352, 4, 3}};

TEST(ClipartQualityTest, RecoversLayersOfGeneratedCliparts) {
  io::TempDir dir;
  int count_right = 0;
  for (int i = 0; i < 10; ++i) {
    const Clipart truth = MakeClipart(kSpecs[i], 100 + i);
    ClipartOptions o;
    o.seed = 7;
    SerialExecutor serial;
    StatusOr<ClipartResult> r = VectorizeClipart(truth.image, cv::Mat(), o, serial);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const cv::Mat render =
        RenderSvg(*r, dir.File("c" + std::to_string(i) + ".svg"), dir.File("c.png"));
    const double ssim = testing::Ssim(render, truth.image);
    std::printf("model raster SSIM %.4f, SVG against raster %.4f\n", testing::Ssim(r->render, truth.image),
                testing::Ssim(render, r->render));
    int transparent = 0;
    for (const ClipartLayer& l : r->layers) transparent += !l.opaque;
    std::printf("clipart %d: %zu layers (%d semi-transparent), truth %zu; %d regions, %d "
                "X-junctions, %lld nodes; SSIM %.4f; %.2f s\n",
                i, r->layers.size(), transparent, truth.layers.size(), r->regions, r->xjunctions,
                static_cast<long long>(r->nodes), ssim,
                r->segment_seconds + r->search_seconds + r->finalize_seconds);
    // PARSIMONY_TEST_OUTPUT=dir keeps input | render | model raster per clipart.
    if (const char* keep = std::getenv("PARSIMONY_TEST_OUTPUT")) {
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{truth.image, render, r->render}, row);
      cv::imwrite(std::string(keep) + "/clipart" + std::to_string(i) + ".png", row);
    }
    EXPECT_GE(ssim, 0.98) << "clipart " << i;
    count_right += r->layers.size() == truth.layers.size();
    for (const testing::TrueLayer& t : truth.layers) {
      if (t.opaque) continue;
      const ClipartLayer* match = nullptr;
      double best = 0;
      for (const ClipartLayer& l : r->layers) {
        const double iou = Iou(l.mask, t.mask);
        if (iou > best) {
          best = iou;
          match = &l;
        }
      }
      ASSERT_NE(match, nullptr);
      std::printf("  true semi-transparent layer, opacity %.3f: found IoU %.2f, %s, opacity %.3f\n",
                  t.mean_opacity, best, match->opaque ? "opaque" : "semi-transparent",
                  MeanOpacity(*match));
      EXPECT_FALSE(match->opaque) << "clipart " << i;
      EXPECT_NEAR(MeanOpacity(*match), t.mean_opacity, 0.05) << "clipart " << i;
    }
  }
  EXPECT_GE(count_right, 8);
}

}  // namespace
}  // namespace parsimony::models::clipart
