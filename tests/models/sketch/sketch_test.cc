#include "models/sketch/sketch.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "tests/support/drawings.h"

namespace parsimony::models::sketch {
namespace {

using parsimony::testing::DrawingOptions;
using parsimony::testing::GenerateDrawing;

cv::Mat Drawing(uint64_t seed, double thickness = 3) {
  DrawingOptions o;
  o.width = o.height = 320;
  o.num_curves = 6;
  o.thickness = thickness;
  o.seed = seed;
  return GenerateDrawing(o).image;
}

StatusOr<SketchResult> Vectorize(const cv::Mat& image, const SketchConstraints& c = {},
                                 SketchOptions o = SketchOptions()) {
  SerialExecutor executor;
  return VectorizeSketch(image, o, c, executor);
}

TEST(SketchTest, DefaultsAreValidAndBadOptionsNamed) {
  EXPECT_TRUE(SketchOptions().Check().ok());
  SketchOptions o;
  o.energy.lambda = 1.5;
  EXPECT_NE(o.Check().message().find("lambda"), std::string::npos);
  o = SketchOptions();
  o.num_chains = 0;
  EXPECT_NE(o.Check().message().find("num_chains"), std::string::npos);
  o = SketchOptions();
  o.max_seconds = -2;
  EXPECT_NE(o.Check().message().find("max_seconds"), std::string::npos);
}

TEST(SketchTest, BlankPageGivesNoCurvesAndAWarning) {
  const cv::Mat blank(100, 120, CV_8UC1, cv::Scalar(255));
  auto r = Vectorize(blank);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->curves.empty());
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_NE(r->warnings[0].find("blank"), std::string::npos);
}

TEST(SketchTest, AllBlackPageDoesNotFail) {
  const cv::Mat black(80, 90, CV_8UC1, cv::Scalar(0));
  auto r = Vectorize(black);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
}

TEST(SketchTest, SplitConstraintSeparatesSegmentsMergedWithoutIt) {
  const cv::Mat image = Drawing(7);
  auto free_run = Vectorize(image);
  ASSERT_TRUE(free_run.ok());
  std::pair<int, int> merged{-1, -1};
  for (const auto& c : free_run->curves) {
    if (c.segments.size() >= 2) {
      merged = {c.segments[0], c.segments[1]};
      break;
    }
  }
  ASSERT_GE(merged.first, 0) << "no curve merged two segments";
  SketchConstraints constraints;
  constraints.split = {merged};
  auto split_run = Vectorize(image, constraints);
  ASSERT_TRUE(split_run.ok()) << split_run.status().ToString();
  for (const auto& c : split_run->curves) {
    const bool has_a = std::count(c.segments.begin(), c.segments.end(), merged.first) > 0;
    const bool has_b = std::count(c.segments.begin(), c.segments.end(), merged.second) > 0;
    EXPECT_FALSE(has_a && has_b);
  }
}

TEST(SketchTest, MergeConstraintJoinsSegmentsAndFrozenCurvesAreUnchanged) {
  const cv::Mat image = Drawing(8);
  auto free_run = Vectorize(image);
  ASSERT_TRUE(free_run.ok());
  ASSERT_GE(free_run->num_edges, 3);
  SketchConstraints constraints;
  const int frozen = 0;
  constraints.freeze = {frozen};
  auto run = Vectorize(image, constraints);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  int found = 0;
  for (const auto& c : run->curves) {
    if (std::count(c.segments.begin(), c.segments.end(), frozen) == 0) continue;
    ++found;
    ASSERT_EQ(c.segments.size(), 1u);
    EXPECT_TRUE(c.frozen);
    std::vector<Vec2> a = c.curve.control_points();
    std::vector<Vec2> b = run->initial_segments[frozen].control_points();
    if ((a.front() - b.front()).norm() > 1e-9) std::reverse(a.begin(), a.end());
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_LT((a[i] - b[i]).norm(), 1e-9);
  }
  EXPECT_EQ(found, 1);

  // Merge two segments that touch the same node, and that the free run kept
  // in different curves.
  auto curve_of = [&](int seg) {
    for (size_t i = 0; i < free_run->curves.size(); ++i) {
      const auto& s = free_run->curves[i].segments;
      if (std::count(s.begin(), s.end(), seg)) return static_cast<int>(i);
    }
    return -1;
  };
  std::pair<int, int> pair{-1, -1};
  const auto& segs = free_run->initial_segments;
  for (size_t a = 0; a < segs.size() && pair.first < 0; ++a) {
    for (size_t b = a + 1; b < segs.size() && pair.first < 0; ++b) {
      const auto [a0, a1] = free_run->segment_nodes[a];
      const auto [b0, b1] = free_run->segment_nodes[b];
      const bool adjacent = a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1;
      if (adjacent && curve_of(a) != curve_of(b)) pair = {int(a), int(b)};
    }
  }
  ASSERT_GE(pair.first, 0) << "no adjacent segments in different curves";
  SketchConstraints merge;
  merge.merge = {pair};
  auto merged = Vectorize(image, merge);
  ASSERT_TRUE(merged.ok()) << merged.status().ToString();
  bool together = false;
  for (const auto& c : merged->curves) {
    together = together || (std::count(c.segments.begin(), c.segments.end(), pair.first) &&
                            std::count(c.segments.begin(), c.segments.end(), pair.second));
  }
  EXPECT_TRUE(together);
}

TEST(SketchTest, ConstraintOnUnknownSegmentIsAnError) {
  SketchConstraints c;
  c.freeze = {100000};
  auto r = Vectorize(Drawing(9), c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--dump-initial"), std::string::npos);
}

TEST(SketchTest, SameSeedSameCurves) {
  const cv::Mat image = Drawing(10);
  auto a = Vectorize(image), b = Vectorize(image);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->curves.size(), b->curves.size());
  for (size_t i = 0; i < a->curves.size(); ++i) {
    EXPECT_EQ(a->curves[i].curve.control_points(), b->curves[i].curve.control_points());
  }
}

}  // namespace
}  // namespace parsimony::models::sketch

namespace parsimony::models::sketch {
namespace {

// Angle in degrees between the tangents of curves that share an end point,
// for every such pair; the curves' ends must coincide (shared control point).
std::vector<double> JointAngles(const std::vector<FinalCurve>& curves) {
  std::vector<double> angles;
  auto tangent_at = [](const Bezier& b, bool at_start) {
    const auto& p = b.control_points();
    return at_start ? Vec2(p[1] - p[0]) : Vec2(p[p.size() - 1] - p[p.size() - 2]);
  };
  for (size_t i = 0; i < curves.size(); ++i) {
    for (size_t j = i + 1; j < curves.size(); ++j) {
      for (int ei = 0; ei < 2; ++ei) {
        for (int ej = 0; ej < 2; ++ej) {
          const Bezier& a = curves[i].curve;
          const Bezier& b = curves[j].curve;
          const Vec2 pa = ei == 0 ? a.front() : a.back();
          const Vec2 pb = ej == 0 ? b.front() : b.back();
          if ((pa - pb).norm() > 1e-6) continue;
          // Leaving the joint along each curve: opposite directions if smooth.
          const Vec2 ta = ei == 0 ? tangent_at(a, true) : Vec2(-tangent_at(a, false));
          const Vec2 tb = ej == 0 ? tangent_at(b, true) : Vec2(-tangent_at(b, false));
          const double c = std::clamp(-ta.normalized().dot(tb.normalized()), -1.0, 1.0);
          angles.push_back(std::acos(c) * 180 / M_PI);
        }
      }
    }
  }
  return angles;
}

TEST(SketchTest, TangentContinuityAlignsAlmostCollinearCurves) {
  // An S of two cubics with a common tangent at the joint: no single cubic
  // follows it, so two curves meet there, and should meet smoothly.
  cv::Mat image(300, 400, CV_8UC1, cv::Scalar(255));
  const Bezier first({Vec2(30, 150), Vec2(80, 20), Vec2(160, 20), Vec2(200, 150)});
  const Bezier second({Vec2(200, 150), Vec2(240, 280), Vec2(320, 280), Vec2(370, 150)});
  parsimony::testing::DrawCurve(first, 3, cv::Scalar(0), &image);
  parsimony::testing::DrawCurve(second, 3, cv::Scalar(0), &image);
  SketchOptions o;
  o.energy.lambda = 0.3;
  o.finalize.tangent_continuity = true;
  auto smooth = Vectorize(image, {}, o);
  ASSERT_TRUE(smooth.ok()) << smooth.status().ToString();
  const std::vector<double> angles = JointAngles(smooth->curves);
  ASSERT_FALSE(angles.empty()) << smooth->curves.size() << " curves, none sharing an end";
  for (double a : angles) EXPECT_LT(a, 1.0);
  std::vector<Bezier> out;
  for (const auto& c : smooth->curves) out.push_back(c.curve);
  EXPECT_LT(parsimony::testing::CompareNetworks({first, second}, out).mean_px, 0.8);
}

}  // namespace
}  // namespace parsimony::models::sketch
