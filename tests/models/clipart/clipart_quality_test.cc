// The clipart model on generated cliparts of known layers (thesis ch. 5):
// the SVG, rendered by rsvg-convert, reproduces the image; the layer count
// and the semi-transparent layers with their opacities are recovered; the
// X-junction generator pays (Table 5.2).
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "io/svg.h"
#include "models/clipart/clipart.h"
#include "tests/io/temp_dir.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"
#include "tests/support/networks.h"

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

// Ten cliparts of 3-8 layers, 1-3 of them semi-transparent, of several
// sizes and shapes.
const ClipartSpec kSpecs[10] = {{256, 1, 1}, {288, 2, 1}, {320, 2, 2}, {256, 3, 1}, {352, 1, 2},
                                {320, 3, 2}, {288, 2, 3}, {384, 4, 1}, {320, 3, 3}, {352, 4, 3}};

// What this round reaches, below issue 8's goal (SSIM >= 0.98 on all ten,
// the exact layer count on 8 of 10, every semi-transparent layer within
// 0.05): docs/clipart.md says where it falls short. The bounds below are
// what the method holds today, so that a regression shows.
TEST(ClipartQualityTest, RecoversLayersOfGeneratedCliparts) {
  io::TempDir dir;
  int count_close = 0, ssim_high = 0, transparent_total = 0, transparent_found = 0,
      opacity_close = 0;
  double ssim_sum = 0;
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
    EXPECT_GE(ssim, 0.93) << "clipart " << i;
    ssim_sum += ssim;
    ssim_high += ssim >= 0.98;
    count_close += std::abs(static_cast<int>(r->layers.size()) -
                            static_cast<int>(truth.layers.size())) <= 2;
    for (const testing::TrueLayer& t : truth.layers) {
      if (t.opaque) continue;
      const ClipartLayer* match = nullptr;
      double best = 0;
      for (const ClipartLayer& l : r->layers) {
        const double iou = testing::MaskIoU(l.mask, t.mask);
        if (iou > best) {
          best = iou;
          match = &l;
        }
      }
      ASSERT_NE(match, nullptr);
      std::printf("  true semi-transparent layer, opacity %.3f: found IoU %.2f, %s, opacity %.3f\n",
                  t.mean_opacity, best, match->opaque ? "opaque" : "semi-transparent",
                  MeanOpacity(*match));
      ++transparent_total;
      transparent_found += !match->opaque;
      opacity_close += !match->opaque && std::abs(MeanOpacity(*match) - t.mean_opacity) <= 0.05;
    }
  }
  std::printf("SSIM mean %.4f, >= 0.98 on %d of 10; layer count within 2 on %d of 10; "
              "semi-transparent layers found %d of %d, opacity within 0.05 on %d\n",
              ssim_sum / 10, ssim_high, count_close, transparent_found, transparent_total,
              opacity_close);
  EXPECT_GE(ssim_sum / 10, 0.975);
  EXPECT_GE(ssim_high, 4);
  EXPECT_GE(count_close, 8);
  EXPECT_EQ(transparent_total, 19);
  EXPECT_GE(transparent_found, 14);
  EXPECT_GE(opacity_close, 12);
}

// Table 5.2's ablation: the X-junction generator expands four regions at
// once, so the search creates far fewer nodes for a similar energy.
TEST(ClipartQualityTest, XJunctionsCutTheSearch) {
  int64_t with = 0, without = 0;
  double energy_with = 0, energy_without = 0;
  for (int i : {2, 4}) {
    const Clipart truth = MakeClipart(kSpecs[i], 100 + i);
    SerialExecutor serial;
    ClipartOptions o;
    StatusOr<ClipartResult> a = VectorizeClipart(truth.image, cv::Mat(), o, serial);
    o.search.use_xjunctions = false;
    StatusOr<ClipartResult> b = VectorizeClipart(truth.image, cv::Mat(), o, serial);
    ASSERT_TRUE(a.ok() && b.ok());
    std::printf("clipart %d: with X-junctions %lld nodes, U %.4f; without %lld nodes, U %.4f\n", i,
                static_cast<long long>(a->nodes), a->energy.total,
                static_cast<long long>(b->nodes), b->energy.total);
    with += a->nodes;
    without += b->nodes;
    energy_with += a->energy.total;
    energy_without += b->energy.total;
  }
  EXPECT_GE(without, 5 * with);
  EXPECT_LE(energy_with, 1.2 * energy_without);
}

}  // namespace
}  // namespace parsimony::models::clipart
