// Layer fits of the clipart model against known layers.
#include "models/clipart/layer.h"

#include <cmath>

#include <gtest/gtest.h>

#include "engine/rng.h"

namespace parsimony::models::clipart {
namespace {

std::vector<Sample> Grid(const LayerParams& truth, const std::vector<const LayerParams*>& below,
                         double x0, double x1) {
  std::vector<Sample> out;
  for (double y = -0.8; y <= 0.8; y += 0.1) {
    for (double x = x0; x <= x1; x += 0.1) {
      std::vector<const LayerParams*> stack = below;
      stack.push_back(&truth);
      out.push_back({{x, y}, Composite(stack, {x, y})});
    }
  }
  return out;
}

LayerParams Gradient(double theta, Color c0, Color c1) {
  LayerParams l;
  l.v = {theta, c0[0], c0[1], c0[2], c1[0], c1[1], c1[2], 1, 0};
  return l;
}

TEST(ClipartLayerTest, OpaqueFitRecoversALinearGradient) {
  const LayerParams truth = Gradient(0.7, {0.5, 0.3, 0.6}, {0.2, -0.1, 0.15});
  const auto samples = Grid(truth, {}, -0.8, 0.8);
  LayerParams fit = FitOpaque(samples, {});
  EXPECT_LT(StackError({&fit}, samples), 1e-10);
}

TEST(ClipartLayerTest, OpaqueFitUnderASemiTransparentLayer) {
  const LayerParams base = Gradient(-1.2, {0.3, 0.6, 0.4}, {0.1, 0.1, -0.2});
  LayerParams over = LayerParams::Solid({1, 1, 1});
  over.opaque = false;
  over.v[7] = 0.4;
  over.v[8] = 0.1;
  std::vector<Sample> samples;
  for (double y = -0.8; y <= 0.8; y += 0.1) {
    for (double x = -0.8; x <= 0.8; x += 0.1) {
      samples.push_back({{x, y}, Composite({&base, &over}, {x, y})});
    }
  }
  LayerParams fit = FitOpaque(samples, {&over});
  EXPECT_LT(StackError({&fit, &over}, samples), 1e-10);
}

TEST(ClipartLayerTest, SemiTransparentFitOverTwoBackgroundsFindsTheOpacity) {
  // Seen over two different colours, colour and opacity are determined.
  const LayerParams red = LayerParams::Solid({0.8, 0.1, 0.1});
  const LayerParams blue = LayerParams::Solid({0.1, 0.2, 0.9});
  LayerParams over = LayerParams::Solid({0.95, 0.95, 0.9});
  over.opaque = false;
  over.v[7] = 0.45;
  std::vector<Sample> samples = Grid(over, {&red}, -0.8, -0.05);
  std::vector<Color> background(samples.size(), Color(0.8, 0.1, 0.1));
  for (const Sample& s : Grid(over, {&blue}, 0.05, 0.8)) {
    samples.push_back(s);
    background.push_back(Color(0.1, 0.2, 0.9));
  }
  const LayerParams fit = FitTransparent(samples, background, 50);
  EXPECT_FALSE(fit.opaque);
  EXPECT_NEAR(fit.AlphaAt(0), 0.45, 0.01);
  EXPECT_NEAR(fit.ColorAt(0)[2], 0.9, 0.02);
}

TEST(ClipartLayerTest, XJunctionDerivationGivesTheOpacity) {
  // Eq. 5.8 on a junction: a white layer of opacity 0.3 + 0.2 x over a
  // green region (left) and a purple one (right).
  const LayerParams green = Gradient(0.3, {0.2, 0.7, 0.3}, {0.05, 0.1, 0});
  const LayerParams purple = LayerParams::Solid({0.5, 0.1, 0.6});
  LayerParams over = LayerParams::Solid({1, 1, 1});
  over.opaque = false;
  over.v[0] = 0;  // along x
  over.v[7] = 0.3;
  over.v[8] = 0.2;
  const auto left = Grid(over, {&green}, -0.8, -0.05);
  const auto right = Grid(over, {&purple}, 0.05, 0.8);
  PolynomialField p1(left, 2), p2(right, 2);
  std::vector<Color> u1, u2, l1, l2, background;
  std::vector<Sample> samples;
  for (const auto* side : {&left, &right}) {
    for (const Sample& s : *side) {
      u1.push_back(p1.At(s.q));
      u2.push_back(p2.At(s.q));
      l1.push_back(Composite({&green}, s.q));
      l2.push_back(Composite({&purple}, s.q));
      samples.push_back(s);
      background.push_back(side == &left ? l1.back() : l2.back());
    }
  }
  LayerParams fit;
  ASSERT_TRUE(DeriveXJunctionLayer(samples, u1, u2, l1, l2, background, &fit));
  EXPECT_FALSE(fit.opaque);
  for (double x : {-0.6, 0.0, 0.6}) {
    EXPECT_NEAR(fit.AlphaAt(fit.S({x, 0.2})), 0.3 + 0.2 * x, 0.02) << x;
  }
  EXPECT_NEAR(fit.ColorAt(fit.S({0, 0}))[0], 1.0, 0.03);
}

TEST(ClipartLayerTest, JointRefitImprovesEveryRegion) {
  const LayerParams a = Gradient(0.2, {0.6, 0.2, 0.2}, {0.1, 0.05, 0});
  LayerParams t = LayerParams::Solid({0.1, 0.1, 0.4});
  t.opaque = false;
  t.v[7] = 0.5;
  const auto only_a = Grid(a, {}, -0.8, -0.1);
  const auto both = Grid(t, {&a}, 0.1, 0.8);
  std::vector<LayerParams> layers = {LayerParams::Solid({0.5, 0.5, 0.5}),
                                     LayerParams::Solid({0.5, 0.5, 0.5})};
  layers[1].opaque = false;
  layers[1].v[7] = 0.7;
  RefitLayers(layers, {0, 1}, {{0}, {0, 1}}, {&only_a, &both}, 100);
  EXPECT_LT(StackError({&layers[0]}, only_a), 1e-6);
  EXPECT_LT(StackError({&layers[0], &layers[1]}, both), 1e-6);
}

}  // namespace
}  // namespace parsimony::models::clipart
