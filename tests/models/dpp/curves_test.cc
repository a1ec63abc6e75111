// Curve networks on Delaunay point process edges (thesis 6.3.2): the cubic
// fit, the merge/split grouping, and a clean drawing end to end.
#include "models/dpp/curves.h"

#include <cstdio>
#include <cstdlib>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/drawings.h"

namespace parsimony::models::dpp {
namespace {

TEST(FitCubicTest, RecoversACubicFromItsSamples) {
  const Bezier truth({{10, 10}, {40, 80}, {90, -20}, {120, 40}});
  std::vector<Vec2> points = truth.Sample(40);
  double residual = 0;
  const Bezier fit = FitCubic(points, &residual);
  const auto d = parsimony::testing::CompareNetworks({truth}, {fit});
  EXPECT_LT(d.max_px, 0.5);
  double length = 0;
  for (size_t i = 0; i + 1 < points.size(); ++i) length += (points[i + 1] - points[i]).norm();
  EXPECT_LT(residual / length, 0.05);  // px² per px of curve
  // Two points: the segment itself.
  const Bezier line = FitCubic({{0, 0}, {10, 0}}, &residual);
  EXPECT_NEAR(residual, 0, 1e-12);
  EXPECT_NEAR(line.Eval(0.5).x(), 5, 1e-9);
}

// Polylines as the line network gives them: chains between junctions,
// sharing their junction points exactly.
TEST(GroupIntoCurvesTest, MergesChainsIntoTheTrueCurves) {
  // A long smooth curve crossed by a straight line, and a branch leaving
  // the line at a right angle (a T).
  const Bezier a({{20, 100}, {80, 40}, {160, 40}, {220, 100}});
  const Bezier b({{120, 10}, {120, 60}, {120, 120}, {120, 180}});
  std::vector<Polyline> lines;
  auto chain = [&](const Bezier& c, double t0, double t1) {
    Polyline l;
    for (int i = 0; i <= 6; ++i) l.points.push_back(c.Eval(t0 + (t1 - t0) * i / 6));
    lines.push_back(l);
  };
  // Cut both where they meet (a's midpoint is at x = 120), like junctions.
  const Vec2 x = a.Eval(0.5);
  chain(a, 0, 0.25);
  chain(a, 0.25, 0.5);
  chain(a, 0.5, 0.75);
  chain(a, 0.75, 1.0);
  Polyline b1, b2;
  b1.points = {b.front(), x};
  b2.points = {x, Vec2(120, 140), b.back()};
  lines.push_back(b1);
  lines.push_back(b2);
  Rng rng(3);
  const CurveNetwork net = GroupIntoCurves(lines, CurveNetworkOptions(), rng);
  EXPECT_EQ(net.curves.size(), 2u);
  const auto d = parsimony::testing::CompareNetworks({a, b}, net.curves);
  EXPECT_LT(d.mean_px, 0.5);
  // More weight on simplicity never gives more curves.
  CurveNetworkOptions fidelity;
  fidelity.lambda = 0.01;
  Rng rng2(3);
  EXPECT_GE(GroupIntoCurves(lines, fidelity, rng2).curves.size(), net.curves.size());
}

TEST(DppSketchQualityTest, CleanDrawingWithinOneAndAHalfPixels) {
  parsimony::testing::DrawingOptions d;
  d.width = d.height = 384;
  d.num_curves = 8;
  d.thickness = 2.5;
  d.seed = 5;
  const auto drawing = parsimony::testing::GenerateDrawing(d);
  SerialExecutor executor;
  DppSketchOptions so;
  auto result = VectorizeByDpp(drawing.image, so, executor);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const auto dist = parsimony::testing::CompareNetworks(drawing.curves, result->network.curves);
  std::printf("%zu curves (%d true), %zu polylines; mean distance %.2f px (truth->result %.2f, "
              "result->truth %.2f)\n",
              result->network.curves.size(), drawing.num_chains, result->lines.lines.size(),
              dist.mean_px, dist.truth_to_result_px, dist.result_to_truth_px);
  if (const char* dir = std::getenv("PARSIMONY_TEST_DUMP")) {
    cv::Mat overlay;
    cv::cvtColor(drawing.image, overlay, cv::COLOR_GRAY2BGR);
    for (const Bezier& c : result->network.curves) {
      const std::vector<Vec2> pts = c.Sample(40);
      for (size_t i = 0; i + 1 < pts.size(); ++i) {
        cv::line(overlay, cv::Point2d(pts[i].x(), pts[i].y()),
                 cv::Point2d(pts[i + 1].x(), pts[i + 1].y()), cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
      }
      cv::circle(overlay, cv::Point2d(c.front().x(), c.front().y()), 2, cv::Scalar(255, 0, 0));
      cv::circle(overlay, cv::Point2d(c.back().x(), c.back().y()), 2, cv::Scalar(255, 0, 0));
    }
    cv::imwrite(std::string(dir) + "/dpp_sketch.png", overlay);
  }
  EXPECT_LE(dist.mean_px, 1.5);
  EXPECT_LE(result->network.curves.size(), 4u * drawing.curves.size());
}

}  // namespace
}  // namespace parsimony::models::dpp
