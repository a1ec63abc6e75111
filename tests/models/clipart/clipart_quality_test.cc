// The clipart model on generated cliparts of known layers (thesis ch. 5):
// the SVG, rendered by rsvg-convert, reproduces the image; the layer count
// and the semi-transparent layers with their opacities are recovered; the
// X-junction generator pays (Table 5.2).
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <map>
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

// The true layers as a decomposition of `seg`: each region's stack is what
// covers most of its samples (the topmost opaque layer, then the
// semi-transparent ones above it).
Decomposition TrueDecomposition(const Clipart& truth, const Segmentation& seg) {
  Decomposition d;
  const Frame& f = seg.frame;
  for (const testing::TrueLayer& t : truth.layers) {
    const Vec2 axis = t.fill.p1 - t.fill.p0;
    const double length = axis.norm();
    const Vec2 o = axis / length;
    const double k0 = (Vec2(f.cx, f.cy) - t.fill.p0).dot(o) / length;
    const double k1 = f.scale / length;
    LayerParams l;
    l.opaque = t.opaque;
    l.v[0] = std::atan2(o.y(), o.x());
    const double from[4] = {t.fill.from.r, t.fill.from.g, t.fill.from.b, t.fill.from.a};
    const double to[4] = {t.fill.to.r, t.fill.to.g, t.fill.to.b, t.fill.to.a};
    for (int c = 0; c < 3; ++c) {
      l.v[1 + c] = from[c] + (to[c] - from[c]) * k0;
      l.v[4 + c] = (to[c] - from[c]) * k1;
    }
    l.v[7] = t.opaque ? 1 : from[3] + (to[3] - from[3]) * k0;
    l.v[8] = t.opaque ? 0 : (to[3] - from[3]) * k1;
    d.order.push_back(static_cast<int>(d.layers.size()));
    d.layers.push_back(l);
  }
  d.stacks.resize(seg.regions.size());
  d.error.assign(seg.regions.size(), 0);
  for (size_t r = 0; r < seg.regions.size(); ++r) {
    std::map<std::vector<int>, int> votes;
    for (const Sample& s : seg.regions[r].refit_samples) {
      const int x = static_cast<int>(s.q.x() * f.scale + f.cx);
      const int y = static_cast<int>(s.q.y() * f.scale + f.cy);
      std::vector<int> stack;
      for (size_t t = 0; t < truth.layers.size(); ++t) {
        if (!truth.layers[t].mask.at<uint8_t>(y, x)) continue;
        if (truth.layers[t].opaque) stack.clear();
        stack.push_back(static_cast<int>(t));
      }
      ++votes[stack];
    }
    auto best = std::max_element(votes.begin(), votes.end(),
                                 [](const auto& a, const auto& b) { return a.second < b.second; });
    d.stacks[r] = best->first;
    d.error[r] = StackError(d.Layers(d.stacks[r]), seg.regions[r].refit_samples);
    ++d.visited;
  }
  return d;
}

// Ten cliparts of 3-8 layers, 1-3 of them semi-transparent, of several
// sizes and shapes.
const ClipartSpec kSpecs[10] = {{256, 1, 1}, {288, 2, 1}, {320, 2, 2}, {256, 3, 1}, {352, 1, 2},
                                {320, 3, 2}, {288, 2, 3}, {384, 4, 1}, {320, 3, 3}, {352, 4, 3}};

// Issue 8 asks: SSIM >= 0.98 on all ten, the exact layer count on 8 of 10,
// every semi-transparent layer found with its opacity within 0.05. All are
// met (the count on all ten; asserted on 9 so that one unlucky change of
// the generator does not hide behind the 8). Held-out seeds
// (PARSIMONY_CLIPART_SEED=300, 500, 700, 900) fall short of every opacity:
// 69 of 76 (docs/clipart.md). The search must also reach an energy no
// higher than the true layers' (on the same segmentation) on 8 of 10: below
// that, what is lost is the search's, not the energy's.
TEST(ClipartQualityTest, RecoversLayersOfGeneratedCliparts) {
  io::TempDir dir;
  // PARSIMONY_CLIPART_SEED=N draws the ten from seeds N..N+9 instead (the
  // held-out sets of docs/clipart.md); the bounds below are for 100.
  const char* seed_env = std::getenv("PARSIMONY_CLIPART_SEED");
  const uint64_t first_seed = seed_env ? std::strtoull(seed_env, nullptr, 10) : 100;
  int count_equal = 0, ssim_high = 0, transparent_total = 0, transparent_found = 0,
      opacity_close = 0, energy_reached = 0;
  double ssim_sum = 0;
  for (int i = 0; i < 10; ++i) {
    const Clipart truth = MakeClipart(kSpecs[i], first_seed + i);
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
                "X-junctions, %lld nodes; SSIM %.4f; %.2f s (tree %.2f, polish %.2f)\n",
                i, r->layers.size(), transparent, truth.layers.size(), r->regions, r->xjunctions,
                static_cast<long long>(r->nodes), ssim,
                r->segment_seconds + r->search_seconds + r->finalize_seconds, r->tree_seconds,
                r->merge_seconds);
    {
      StatusOr<Segmentation> seg = Segment(truth.image, o.segmentation, o.seed);
      ASSERT_TRUE(seg.ok());
      const EnergyTerms t = Energy(TrueDecomposition(truth, *seg), *seg, o.search);
      std::printf("  energy found %.4f (fidelity %.4f), true layers %.4f (fidelity %.4f)\n",
                  r->energy.total, r->energy.fidelity, t.total, t.fidelity);
      energy_reached += r->energy.total <= t.total * 1.001;
    }
    // PARSIMONY_TEST_OUTPUT=dir keeps input | render | model raster per clipart,
    // and lists each found layer beside the true layer it overlaps most.
    if (const char* keep = std::getenv("PARSIMONY_TEST_OUTPUT")) {
      for (size_t k = 0; k < r->layers.size(); ++k) {
        const ClipartLayer& l = r->layers[k];
        int match = -1;
        double best = 0;
        for (size_t t = 0; t < truth.layers.size(); ++t) {
          const double iou = testing::MaskIoU(l.mask, truth.layers[t].mask);
          if (iou > best) best = iou, match = static_cast<int>(t);
        }
        std::printf("    layer %zu: %s, %d regions, %lld px, opacity %.3f; true layer %d (%s) "
                    "IoU %.2f\n",
                    k, l.opaque ? "opaque" : "semi", l.regions, static_cast<long long>(l.area_px),
                    MeanOpacity(l), match,
                    match >= 0 && truth.layers[match].opaque ? "opaque" : "semi", best);
      }
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{truth.image, render, r->render}, row);
      cv::imwrite(std::string(keep) + "/clipart" + std::to_string(i) + ".png", row);
    }
    EXPECT_GE(ssim, 0.93) << "clipart " << i;
    ssim_sum += ssim;
    ssim_high += ssim >= 0.98;
    count_equal += r->layers.size() == truth.layers.size();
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
  std::printf("SSIM mean %.4f, >= 0.98 on %d of 10; layer count equal on %d of 10; "
              "semi-transparent layers found %d of %d, opacity within 0.05 on %d; energy of "
              "the true layers reached on %d of 10\n",
              ssim_sum / 10, ssim_high, count_equal, transparent_found, transparent_total,
              opacity_close, energy_reached);
  EXPECT_GE(ssim_sum / 10, 0.99);
  EXPECT_EQ(ssim_high, 10);
  EXPECT_GE(count_equal, 9);
  EXPECT_EQ(transparent_total, 19);
  EXPECT_EQ(transparent_found, 19);
  EXPECT_EQ(opacity_close, 19);
  EXPECT_GE(energy_reached, 8);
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
