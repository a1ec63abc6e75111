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
  EXPECT_LT(net.energy_drift, 1e-9 * std::max(1.0, net.energy));
}

// Two strokes crossing at a shallow angle come out of the line network as
// two junctions joined by a short edge that belongs to both: the edge
// carries two curve indices (thesis 6.3.2), and the strokes stay whole.
TEST(GroupIntoCurvesTest, AShortEdgeSharedAtACrossingCarriesBothCurves) {
  const Bezier a({{20, 100}, {80, 100}, {160, 100}, {220, 100}});
  const Bezier b({{20, 50}, {80, 80}, {160, 120}, {220, 150}});
  const Vec2 j1(116, 99), j2(124, 101);
  auto part = [](const Bezier& c, double t0, double t1, const Vec2& end, bool end_first) {
    Polyline l;
    for (int i = 0; i <= 6; ++i) l.points.push_back(c.Eval(t0 + (t1 - t0) * i / 6));
    if (end_first) {
      l.points.front() = end;
    } else {
      l.points.back() = end;
    }
    return l;
  };
  std::vector<Polyline> lines = {part(a, 0, 0.48, j1, false), part(b, 0, 0.48, j1, false),
                                 Polyline{{j1, j2}, false}, part(a, 0.52, 1, j2, true),
                                 part(b, 0.52, 1, j2, true)};
  Rng rng(7);
  const CurveNetwork net = GroupIntoCurves(lines, CurveNetworkOptions(), rng);
  EXPECT_EQ(net.curves.size(), 2u);
  EXPECT_LT(parsimony::testing::CompareNetworks({a, b}, net.curves).mean_px, 0.5);
  EXPECT_LT(net.energy_drift, 1e-9 * std::max(1.0, net.energy));
}

// Clean drawings that vary what a single one holds fixed: stroke width,
// number of curves, share of T-junctions, size.
struct CleanCase {
  const char* name;
  int size;
  int num_curves;
  double thickness;
  double t_fraction;
  uint64_t seed;
};

void PrintTo(const CleanCase& c, std::ostream* os) { *os << c.name; }

class DppSketchQualityTest : public ::testing::TestWithParam<CleanCase> {};

// A curve passes through a junction instead of ending there: the count is
// the true one within ±30 %, at a mean distance of at most 1 px.
TEST_P(DppSketchQualityTest, CountWithinThirtyPercentAndMeanDistanceUnderAPixel) {
  const CleanCase& c = GetParam();
  parsimony::testing::DrawingOptions d;
  d.width = d.height = c.size;
  d.num_curves = c.num_curves;
  d.thickness = c.thickness;
  d.t_junction_fraction = c.t_fraction;
  d.seed = c.seed;
  const auto drawing = parsimony::testing::GenerateDrawing(d);
  SerialExecutor executor;
  DppSketchOptions so;
  auto result = VectorizeByDpp(drawing.image, so, executor);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const auto dist = parsimony::testing::CompareNetworks(drawing.curves, result->network.curves);
  std::printf("%s: %zu curves (%d true), %zu polylines; mean distance %.2f px (truth->result "
              "%.2f, result->truth %.2f)\n",
              c.name, result->network.curves.size(), drawing.num_chains,
              result->lines.lines.size(), dist.mean_px, dist.truth_to_result_px,
              dist.result_to_truth_px);
  if (const char* dir = std::getenv("PARSIMONY_TEST_DUMP")) {
    cv::Mat overlay;
    cv::cvtColor(drawing.image, overlay, cv::COLOR_GRAY2BGR);
    for (const Bezier& curve : result->network.curves) {
      const std::vector<Vec2> pts = curve.Sample(40);
      for (size_t i = 0; i + 1 < pts.size(); ++i) {
        cv::line(overlay, cv::Point2d(pts[i].x(), pts[i].y()),
                 cv::Point2d(pts[i + 1].x(), pts[i + 1].y()), cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
      }
      cv::circle(overlay, cv::Point2d(curve.front().x(), curve.front().y()), 3,
                 cv::Scalar(255, 0, 0));
      cv::circle(overlay, cv::Point2d(curve.back().x(), curve.back().y()), 3,
                 cv::Scalar(255, 0, 0));
    }
    cv::imwrite(std::string(dir) + "/dpp_sketch_" + c.name + ".png", overlay);
  }
  EXPECT_LE(dist.mean_px, 1.0);
  EXPECT_NEAR(static_cast<double>(result->network.curves.size()), drawing.num_chains,
              0.3 * drawing.num_chains);
}

INSTANTIATE_TEST_SUITE_P(
    Drawings, DppSketchQualityTest,
    ::testing::Values(CleanCase{"eight_2p5px", 384, 8, 2.5, 0.3, 5},
                      CleanCase{"twelve_1p5px", 384, 12, 1.5, 0.4, 11},
                      CleanCase{"six_4px", 320, 6, 4.0, 0.5, 23},
                      CleanCase{"ten_3px", 448, 10, 3.0, 0.2, 31}),
    [](const ::testing::TestParamInfo<CleanCase>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace parsimony::models::dpp
