#include "tests/support/networks.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::testing {
namespace {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

bool SamePolylines(const std::vector<Polyline>& a, const std::vector<Polyline>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].points != b[i].points || a[i].closed != b[i].closed) return false;
  }
  return true;
}

// Brute-force distance from p to the nearest segment of `lines`.
double DistanceToLines(const Vec2& p, const std::vector<Polyline>& lines) {
  double best = std::numeric_limits<double>::infinity();
  for (const Polyline& line : lines) {
    for (size_t i = 0; i + 1 < line.points.size(); ++i) {
      const Vec2 a = line.points[i], d = line.points[i + 1] - a;
      const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
      best = std::min(best, (a + t * d - p).norm());
    }
  }
  return best;
}

// Every polyline moved sideways by `offset_px` along its local normal.
std::vector<Polyline> Offset(const std::vector<Polyline>& lines, double offset_px) {
  std::vector<Polyline> out;
  for (const Polyline& line : lines) {
    Polyline moved;
    const size_t n = line.points.size();
    for (size_t i = 0; i < n; ++i) {
      const Vec2 t =
          (line.points[std::min(i + 1, n - 1)] - line.points[i > 0 ? i - 1 : 0]).normalized();
      moved.points.push_back(line.points[i] + offset_px * Vec2(-t.y(), t.x()));
    }
    out.push_back(moved);
  }
  return out;
}

cv::Mat Grey(const cv::Mat& bgr) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// Checks that the pixels under the centerlines are dark and that pixels at
// least 6 px from every centerline are bright. The 6 px border is left out
// of the second check: a grid line clipped where it leaves the image still
// darkens a few pixels beyond its clipped end.
void ExpectDarkLinesOnBrightGround(const LineNetwork& net, int dark_below, int bright_above) {
  const cv::Mat grey = Grey(net.image);
  int checked = 0;
  for (const Polyline& line : net.centerlines) {
    for (size_t i = 0; i + 1 < line.points.size(); ++i) {
      const Vec2 a = line.points[i], b = line.points[i + 1];
      const int n = std::max(1, static_cast<int>((b - a).norm() / 2));
      for (int k = 0; k < n; ++k) {
        const Vec2 p = a + (b - a) * (static_cast<double>(k) / n);
        const int x = static_cast<int>(p.x()), y = static_cast<int>(p.y());
        if (x < 0 || y < 0 || x >= grey.cols || y >= grey.rows) continue;
        ASSERT_LT(grey.at<uchar>(y, x), dark_below) << "centerline pixel " << x << "," << y;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 500);
  Rng rng(7);
  int far = 0;
  for (int k = 0; k < 3000; ++k) {
    const int x = static_cast<int>(rng.UniformInt(6, grey.cols - 7));
    const int y = static_cast<int>(rng.UniformInt(6, grey.rows - 7));
    if (DistanceToLines(Vec2(x + 0.5, y + 0.5), net.centerlines) < 6) continue;
    ASSERT_GT(grey.at<uchar>(y, x), bright_above) << "background pixel " << x << "," << y;
    ++far;
  }
  EXPECT_GT(far, 1000);
}

TEST(NetworksTest, GeneratorsAreDeterministic) {
  const LineNetwork v1 = GenerateVesselTree({}), v2 = GenerateVesselTree({});
  EXPECT_TRUE(SameBytes(v1.image, v2.image));
  EXPECT_TRUE(SamePolylines(v1.centerlines, v2.centerlines));
  const LineNetwork t1 = GenerateTileGrid({}), t2 = GenerateTileGrid({});
  EXPECT_TRUE(SameBytes(t1.image, t2.image));
  EXPECT_TRUE(SamePolylines(t1.centerlines, t2.centerlines));
  const ContourScene c1 = GenerateContourScene({}), c2 = GenerateContourScene({});
  EXPECT_TRUE(SameBytes(c1.image, c2.image));
  EXPECT_TRUE(SameBytes(c1.mask, c2.mask));
  EXPECT_TRUE(SameBytes(c1.scribbles, c2.scribbles));

  VesselTreeOptions other;
  other.seed = 2;
  EXPECT_FALSE(SameBytes(v1.image, GenerateVesselTree(other).image));
}

TEST(NetworksTest, VesselTreeBranchesInsideTheMargin) {
  const VesselTreeOptions options;
  const LineNetwork net = GenerateVesselTree(options);
  ASSERT_EQ(net.image.type(), CV_8UC3);
  EXPECT_EQ(net.image.cols, options.width);
  EXPECT_EQ(net.image.rows, options.height);
  EXPECT_GE(net.centerlines.size(), 15u);
  for (const Polyline& line : net.centerlines) {
    ASSERT_GE(line.points.size(), 2u);
    for (const Vec2& p : line.points) {
      EXPECT_GE(p.x(), 10);
      EXPECT_GE(p.y(), 10);
      EXPECT_LE(p.x(), options.width - 10);
      EXPECT_LE(p.y(), options.height - 10);
    }
  }
  for (uint64_t seed = 2; seed <= 5; ++seed) {
    VesselTreeOptions o;
    o.seed = seed;
    EXPECT_GE(GenerateVesselTree(o).centerlines.size(), 15u) << "seed " << seed;
  }
}

TEST(NetworksTest, VesselsAreDarkOnBrightBackground) {
  ExpectDarkLinesOnBrightGround(GenerateVesselTree({}), 115, 130);
}

TEST(NetworksTest, TileGridLinesAreDarkOnBrightTiles) {
  const LineNetwork net = GenerateTileGrid({});
  EXPECT_GE(net.centerlines.size(), 10u);
  for (const Polyline& line : net.centerlines) EXPECT_EQ(line.points.size(), 2u);
  ExpectDarkLinesOnBrightGround(net, 110, 170);
}

TEST(NetworksTest, TruthScoresOneAgainstItself) {
  for (const LineNetwork& net : {GenerateVesselTree({}), GenerateTileGrid({})}) {
    const LineScore s =
        ScoreLines(net.centerlines, net.centerlines, 0.5, net.image.cols, net.image.rows);
    EXPECT_DOUBLE_EQ(s.precision, 1);
    EXPECT_DOUBLE_EQ(s.recall, 1);
    EXPECT_DOUBLE_EQ(s.f_measure, 1);
  }
}

TEST(NetworksTest, ShiftedResultFailsTightAndPassesLooseTolerance) {
  const LineNetwork grid = GenerateTileGrid({});
  const std::vector<Polyline> shifted = Offset(grid.centerlines, 3);
  const LineScore tight = ScoreLines(grid.centerlines, shifted, 2, 512, 512);
  EXPECT_LT(tight.precision, 0.2);
  EXPECT_LT(tight.recall, 0.2);
  EXPECT_LT(tight.f_measure, 0.2);
  const LineScore loose = ScoreLines(grid.centerlines, shifted, 4, 512, 512);
  EXPECT_GT(loose.precision, 0.97);
  EXPECT_GT(loose.recall, 0.97);

  const VesselTreeOptions o;
  const LineNetwork tree = GenerateVesselTree(o);
  const std::vector<Polyline> moved = Offset(tree.centerlines, 3);
  EXPECT_LT(ScoreLines(tree.centerlines, moved, 2, o.width, o.height).f_measure, 0.2);
  const LineScore tree_loose = ScoreLines(tree.centerlines, moved, 4, o.width, o.height);
  EXPECT_GT(tree_loose.precision, 0.97);
  EXPECT_GT(tree_loose.recall, 0.97);
}

TEST(NetworksTest, ScoreIsExactOnASimpleCase) {
  // A 100 px truth line and a result covering its first 40 px 1 px away,
  // plus 60 px far off: precision 40/100, recall ~41/100 (the 1 px
  // tolerance reaches sqrt(2^2 - 1) px beyond the result's end).
  Polyline truth, near, far;
  truth.points = {Vec2(10, 50), Vec2(110, 50)};
  near.points = {Vec2(10, 51), Vec2(50, 51)};
  far.points = {Vec2(10, 150), Vec2(70, 150)};
  const LineScore s = ScoreLines({truth}, {near, far}, 2, 200, 200);
  EXPECT_NEAR(s.precision, 0.4, 1e-9);
  EXPECT_NEAR(s.recall, (40 + std::sqrt(3.0)) / 100, 0.006);
  // Parts outside the frame do not count.
  const LineScore clipped = ScoreLines({truth}, {near}, 2, 30, 200);
  EXPECT_DOUBLE_EQ(clipped.precision, 1);
  EXPECT_DOUBLE_EQ(clipped.recall, 1);
}

TEST(NetworksTest, EmptySidesScoreZero) {
  const LineNetwork net = GenerateTileGrid({});
  const LineScore empty_result = ScoreLines(net.centerlines, {}, 4, 512, 512);
  EXPECT_EQ(empty_result.precision, 0);
  EXPECT_EQ(empty_result.recall, 0);
  EXPECT_EQ(empty_result.f_measure, 0);
  const LineScore empty_truth = ScoreLines({}, net.centerlines, 4, 512, 512);
  EXPECT_EQ(empty_truth.precision, 0);
  EXPECT_EQ(empty_truth.recall, 0);
  EXPECT_EQ(empty_truth.f_measure, 0);
}

TEST(NetworksTest, ScribblesLieOnTheirSideWithClearance) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    ContourSceneOptions o;
    o.seed = seed;
    const ContourScene scene = GenerateContourScene(o);
    ASSERT_EQ(scene.image.type(), CV_8UC3);
    ASSERT_EQ(scene.mask.type(), CV_8UC1);
    ASSERT_EQ(scene.scribbles.type(), CV_8UC3);
    const double area = cv::countNonZero(scene.mask) / static_cast<double>(o.width * o.height);
    EXPECT_GT(area, 0.1);
    EXPECT_LT(area, 0.6);

    cv::Mat inside, outside;
    cv::distanceTransform(scene.mask, inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    cv::distanceTransform(255 - scene.mask, outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    int blue = 0, red = 0;
    cv::Vec3d object_sum(0, 0, 0), background_sum(0, 0, 0);
    for (int y = 0; y < o.height; ++y) {
      for (int x = 0; x < o.width; ++x) {
        const cv::Vec3b s = scene.scribbles.at<cv::Vec3b>(y, x);
        const bool in = scene.mask.at<uchar>(y, x) == 255;
        ASSERT_TRUE(in || scene.mask.at<uchar>(y, x) == 0);
        if (s == cv::Vec3b(255, 0, 0)) {
          ++blue;
          ASSERT_TRUE(in) << x << "," << y;
          ASSERT_GE(inside.at<float>(y, x), 8) << x << "," << y;
        } else if (s == cv::Vec3b(0, 0, 255)) {
          ++red;
          ASSERT_FALSE(in) << x << "," << y;
          ASSERT_GE(outside.at<float>(y, x), 8) << x << "," << y;
        } else {
          ASSERT_EQ(s, cv::Vec3b(255, 255, 255)) << x << "," << y;
        }
        (in ? object_sum : background_sum) += cv::Vec3d(scene.image.at<cv::Vec3b>(y, x));
      }
    }
    // A 5 px stroke of 60-150 px covers roughly 300-770 pixels.
    EXPECT_GT(blue, 250);
    EXPECT_LT(blue, 850);
    EXPECT_GT(red, 250);
    EXPECT_LT(red, 850);
    const int n_in = cv::countNonZero(scene.mask);
    EXPECT_GT(cv::norm(object_sum / n_in - background_sum / (o.width * o.height - n_in)), 80);
  }
}

TEST(NetworksTest, MaskIoU) {
  cv::Mat a(40, 40, CV_8UC1, cv::Scalar(0)), b = a.clone();
  a(cv::Rect(0, 0, 20, 40)).setTo(255);
  b(cv::Rect(20, 0, 20, 40)).setTo(1);
  EXPECT_DOUBLE_EQ(MaskIoU(a, a), 1);
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 0);
  cv::Mat c(40, 40, CV_8UC1, cv::Scalar(0));
  c(cv::Rect(10, 0, 20, 40)).setTo(7);  // half of it overlaps a: 400 / 1200
  EXPECT_DOUBLE_EQ(MaskIoU(a, c), 1.0 / 3);
  const ContourScene scene = GenerateContourScene({});
  EXPECT_DOUBLE_EQ(MaskIoU(scene.mask, scene.mask), 1);
  EXPECT_DOUBLE_EQ(MaskIoU(scene.mask, 255 - scene.mask), 0);
}

}  // namespace
}  // namespace parsimony::testing
