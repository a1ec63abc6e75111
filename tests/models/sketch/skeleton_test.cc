#include "models/sketch/skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include "tests/support/drawings.h"

namespace parsimony::models::sketch {
namespace {

using parsimony::testing::DrawCurve;
using parsimony::testing::DrawingOptions;
using parsimony::testing::GenerateDrawing;

cv::Mat WhitePage(int width, int height) {
  return cv::Mat(height, width, CV_8UC1, cv::Scalar(255));
}

// Pixel centres of the skeleton (engine convention: +0.5).
std::vector<Vec2> SkeletonPoints(const Skeleton& s) {
  std::vector<cv::Point> pixels;
  if (cv::countNonZero(s.skeleton) > 0) cv::findNonZero(s.skeleton, pixels);
  std::vector<Vec2> points;
  for (const cv::Point& p : pixels) points.emplace_back(p.x + 0.5, p.y + 0.5);
  return points;
}

std::vector<float> SkeletonThickness(const Skeleton& s) {
  std::vector<float> t;
  for (int y = 0; y < s.skeleton.rows; ++y) {
    for (int x = 0; x < s.skeleton.cols; ++x) {
      if (s.skeleton.at<uint8_t>(y, x)) t.push_back(s.thickness.at<float>(y, x));
    }
  }
  return t;
}

double Median(std::vector<float> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Dense samples of the true curves, bucketed by pixel for nearest queries.
class CurveSamples {
 public:
  CurveSamples(const std::vector<Bezier>& curves, cv::Size size)
      : size_(size), buckets_(static_cast<size_t>(size.area())) {
    for (const Bezier& c : curves) {
      const int n = std::max(8, static_cast<int>(c.Length() * 4));  // 0.25 px
      for (const Vec2& p : c.Sample(n)) {
        all_.push_back(p);
        const int x = std::clamp(static_cast<int>(p.x()), 0, size.width - 1);
        const int y = std::clamp(static_cast<int>(p.y()), 0, size.height - 1);
        buckets_[y * size.width + x].push_back(p);
      }
    }
  }
  // Distance from p to the nearest sample, searched within `radius` pixels
  // (infinity beyond).
  double Distance(const Vec2& p, int radius = 3) const {
    double best = std::numeric_limits<double>::infinity();
    const int cx = static_cast<int>(p.x()), cy = static_cast<int>(p.y());
    for (int y = std::max(0, cy - radius); y <= std::min(size_.height - 1, cy + radius); ++y) {
      for (int x = std::max(0, cx - radius); x <= std::min(size_.width - 1, cx + radius); ++x) {
        for (const Vec2& q : buckets_[y * size_.width + x]) best = std::min(best, (p - q).norm());
      }
    }
    return best;
  }
  const std::vector<Vec2>& all() const { return all_; }

 private:
  cv::Size size_;
  std::vector<std::vector<Vec2>> buckets_;
  std::vector<Vec2> all_;
};

// Fraction of the true curve samples that have a skeleton pixel within
// `tolerance`.
double Coverage(const CurveSamples& truth, const std::vector<Vec2>& skeleton,
                double tolerance) {
  if (truth.all().empty()) return 0;
  int covered = 0;
  for (const Vec2& t : truth.all()) {
    for (const Vec2& s : skeleton) {
      if ((s - t).norm() <= tolerance) {
        ++covered;
        break;
      }
    }
  }
  return double(covered) / truth.all().size();
}

// Every skeleton pixel has at most 2 neighbours unless it is a junction, and
// no 2x2 block is left: one pixel wide.
bool HasTwoByTwoBlock(const cv::Mat& skeleton) {
  for (int y = 0; y + 1 < skeleton.rows; ++y) {
    for (int x = 0; x + 1 < skeleton.cols; ++x) {
      if (skeleton.at<uint8_t>(y, x) && skeleton.at<uint8_t>(y, x + 1) &&
          skeleton.at<uint8_t>(y + 1, x) && skeleton.at<uint8_t>(y + 1, x + 1)) {
        return true;
      }
    }
  }
  return false;
}

void ExpectWellFormed(const Skeleton& s, const cv::Mat& gray) {
  ASSERT_EQ(s.ink.size(), gray.size());
  ASSERT_EQ(s.ink.type(), CV_8UC1);
  ASSERT_EQ(s.skeleton.size(), gray.size());
  ASSERT_EQ(s.skeleton.type(), CV_8UC1);
  ASSERT_EQ(s.thickness.type(), CV_32FC1);
  ASSERT_EQ(s.regions.type(), CV_32SC1);
  EXPECT_FALSE(HasTwoByTwoBlock(s.skeleton));
  // Thickness exactly on the skeleton, at least 1 px there.
  for (int y = 0; y < gray.rows; ++y) {
    for (int x = 0; x < gray.cols; ++x) {
      const bool on = s.skeleton.at<uint8_t>(y, x) != 0;
      const float t = s.thickness.at<float>(y, x);
      if (on) {
        ASSERT_GE(t, 1.0f) << "at " << x << "," << y;
      } else {
        ASSERT_EQ(t, 0.0f) << "at " << x << "," << y;
      }
      if (s.num_regions > 0) {
        const int r = s.regions.at<int>(y, x);
        ASSERT_GE(r, 1);
        ASSERT_LE(r, s.num_regions);
      }
    }
  }
}

// Width of the ink as drawn: DrawCurve's antialiased strokes come out 1-2 px
// wider than asked once binarized (OpenCV's thick lines), so the widths to
// compare with are measured: the ink run across a straight stroke, or ink
// area over length for a closed curve.
int InkRunAcross(const cv::Mat& ink, int column) {
  return cv::countNonZero(ink.col(column));
}

double DistanceToSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

TEST(SkeletonOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(SkeletonOptions().Check().ok());
}

TEST(SkeletonOptionsTest, BadValuesAreNamed) {
  SkeletonOptions o;
  o.ball_radius_px = 0;
  Status s = o.Check();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("SkeletonOptions.ball_radius_px = 0"), std::string::npos);
  EXPECT_NE(s.message().find("1..64"), std::string::npos);
  o.ball_radius_px = 65;
  EXPECT_FALSE(o.Check().ok());

  o = SkeletonOptions();
  o.threshold = 0;
  s = o.Check();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("SkeletonOptions.threshold = 0"), std::string::npos);
  o.threshold = 256;
  EXPECT_FALSE(o.Check().ok());
  o.threshold = 128;
  EXPECT_TRUE(o.Check().ok());

  // Every entry point checks first.
  o.threshold = -2;
  EXPECT_EQ(ExtractSkeleton(WhitePage(10, 10), o).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(SkeletonTest, RejectsWrongImageType) {
  EXPECT_EQ(ExtractSkeleton(cv::Mat(), SkeletonOptions()).status().code(),
            StatusCode::kInvalidArgument);
  const cv::Mat color(20, 20, CV_8UC3, cv::Scalar(255, 255, 255));
  EXPECT_EQ(ExtractSkeleton(color, SkeletonOptions()).status().code(),
            StatusCode::kInvalidArgument);
}

class StraightStrokeTest : public ::testing::TestWithParam<int> {};

// An isolated stroke has one region around it and no frontier: the
// open-curve stage must find it, on its centre line, with its width.
TEST_P(StraightStrokeTest, CentreLineAndWidth) {
  const int width = GetParam();
  cv::Mat page = WhitePage(320, 100);
  const Vec2 a(30.5, 50.5), b(290.5, 50.5);
  DrawCurve(Bezier({a, b}), width, cv::Scalar(0), &page);
  StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectWellFormed(*s, page);
  EXPECT_EQ(s->num_regions, 1);
  const std::vector<Vec2> points = SkeletonPoints(*s);
  ASSERT_FALSE(points.empty());
  for (const Vec2& p : points) {
    EXPECT_LE(DistanceToSegment(p, a, b), 1.0) << p.transpose();
  }
  const CurveSamples truth({Bezier({a, b})}, page.size());
  EXPECT_GE(Coverage(truth, points, 1.5), 0.9);
  const double median = Median(SkeletonThickness(*s));
  const int drawn = InkRunAcross(s->ink, 160);
  EXPECT_NEAR(median, drawn, std::max(1.5, 0.35 * drawn)) << "drawn " << drawn;
  EXPECT_NEAR(median, width, std::max(1.5, 0.35 * width)) << "asked " << width;
}

INSTANTIATE_TEST_SUITE_P(Widths, StraightStrokeTest, ::testing::Values(1, 4, 12));

TEST(SkeletonTest, IsolatedSCurveGivesItsCentreLine) {
  cv::Mat page = WhitePage(300, 200);
  const Bezier curve({Vec2(30, 150), Vec2(120, -40), Vec2(180, 240), Vec2(270, 50)});
  for (int width : {2, 6}) {
    page.setTo(255);
    DrawCurve(curve, width, cv::Scalar(0), &page);
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok());
    ExpectWellFormed(*s, page);
    const CurveSamples truth({curve}, page.size());
    const std::vector<Vec2> points = SkeletonPoints(*s);
    int near = 0;
    for (const Vec2& p : points) near += truth.Distance(p) <= 1.0;
    EXPECT_GE(near, 0.98 * points.size()) << "width " << width;
    EXPECT_GE(Coverage(truth, points, 1.5), 0.9) << "width " << width;
    // One connected piece.
    cv::Mat labels;
    EXPECT_EQ(cv::connectedComponents(s->skeleton, labels, 8), 2) << "width " << width;
  }
}

// Four cubic arcs (kappa = 0.5523) make a circle to 0.03 % of its radius.
std::vector<Bezier> Circle(const Vec2& c, double r) {
  const double k = 0.5522847498 * r;
  return {Bezier({c + Vec2(r, 0), c + Vec2(r, k), c + Vec2(k, r), c + Vec2(0, r)}),
          Bezier({c + Vec2(0, r), c + Vec2(-k, r), c + Vec2(-r, k), c + Vec2(-r, 0)}),
          Bezier({c + Vec2(-r, 0), c + Vec2(-r, -k), c + Vec2(-k, -r), c + Vec2(0, -r)}),
          Bezier({c + Vec2(0, -r), c + Vec2(k, -r), c + Vec2(r, -k), c + Vec2(r, 0)})};
}

TEST(SkeletonTest, ClosedCircleGivesItsCentreLine) {
  cv::Mat page = WhitePage(200, 200);
  const Vec2 centre(100.3, 99.8);
  const double radius = 60;
  const std::vector<Bezier> arcs = Circle(centre, radius);
  for (const Bezier& arc : arcs) DrawCurve(arc, 3, cv::Scalar(0), &page);
  StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
  ASSERT_TRUE(s.ok());
  ExpectWellFormed(*s, page);
  EXPECT_EQ(s->num_regions, 2);  // inside, outside
  const std::vector<Vec2> points = SkeletonPoints(*s);
  for (const Vec2& p : points) {
    EXPECT_LE(std::abs((p - centre).norm() - radius), 1.0) << p.transpose();
  }
  EXPECT_GE(Coverage(CurveSamples(arcs, page.size()), points, 1.5), 0.98);
  const double drawn = cv::countNonZero(s->ink) / (2 * M_PI * radius);
  EXPECT_NEAR(Median(SkeletonThickness(*s)), drawn, std::max(1.5, 0.35 * drawn));
}

// A closed square with a line across it; the line has a gap. The ball is
// wider than 2 px, so the halves stay apart; it leaks through 14 px.
cv::Mat SquareWithDividedInside(int gap_px) {
  cv::Mat page = WhitePage(200, 200);
  const Vec2 c[4] = {Vec2(40.5, 40.5), Vec2(160.5, 40.5), Vec2(160.5, 160.5),
                     Vec2(40.5, 160.5)};
  for (int i = 0; i < 4; ++i) DrawCurve(Bezier({c[i], c[(i + 1) % 4]}), 2, cv::Scalar(0), &page);
  DrawCurve(Bezier({Vec2(100.5, 40.5), Vec2(100.5, 160.5)}), 2, cv::Scalar(0), &page);
  page(cv::Rect(95, 100 - gap_px / 2, 12, gap_px)).setTo(255);
  return page;
}

TEST(SkeletonTest, TrappedBallKeepsRegionsApartAcrossSmallGaps) {
  {
    const cv::Mat page = SquareWithDividedInside(2);
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok());
    ExpectWellFormed(*s, page);
    EXPECT_EQ(s->num_regions, 3);  // outside, left half, right half
    // The frontier between the halves closes the gap.
    int in_gap = 0;
    for (int y = 98; y <= 101; ++y) {
      for (int x = 98; x <= 103; ++x) in_gap += s->skeleton.at<uint8_t>(y, x) != 0;
    }
    EXPECT_GE(in_gap, 2);
    // The halves are apart: left of the line one label, right another.
    EXPECT_NE(s->regions.at<int>(100, 70), s->regions.at<int>(100, 130));
    EXPECT_NE(s->regions.at<int>(100, 70), s->regions.at<int>(10, 10));
  }
  {
    const cv::Mat page = SquareWithDividedInside(14);
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->num_regions, 2);  // the halves leak into one
  }
  {
    // A gap in the outline itself: inside and outside stay two regions.
    cv::Mat page = WhitePage(200, 200);
    const Vec2 c[4] = {Vec2(40.5, 40.5), Vec2(160.5, 40.5), Vec2(160.5, 160.5),
                       Vec2(40.5, 160.5)};
    for (int i = 0; i < 4; ++i) {
      DrawCurve(Bezier({c[i], c[(i + 1) % 4]}), 2, cv::Scalar(0), &page);
    }
    page(cv::Rect(99, 34, 2, 14)).setTo(255);
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->num_regions, 2);
    EXPECT_NE(s->regions.at<int>(100, 100), s->regions.at<int>(10, 10));
  }
}

TEST(SkeletonTest, BlankAndBlackPages) {
  for (int value : {255, 200, 0}) {
    const cv::Mat page(64, 80, CV_8UC1, cv::Scalar(value));
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok()) << value << ": " << s.status().ToString();
    ExpectWellFormed(*s, page);
    if (value > 128) {
      EXPECT_EQ(cv::countNonZero(s->skeleton), 0) << value;
      EXPECT_EQ(cv::countNonZero(s->ink), 0) << value;
      EXPECT_EQ(s->num_regions, 1);
    } else {
      // All ink: a degenerate but valid result.
      EXPECT_EQ(cv::countNonZero(s->ink), page.total());
      EXPECT_EQ(s->num_regions, 0);
    }
  }
  // A fixed threshold on a blank page.
  SkeletonOptions o;
  o.threshold = 128;
  StatusOr<Skeleton> s = ExtractSkeleton(WhitePage(50, 40), o);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(cv::countNonZero(s->skeleton), 0);
  // Tiny pages.
  for (cv::Size size : {cv::Size(1, 1), cv::Size(3, 2), cv::Size(1, 17)}) {
    cv::Mat tiny(size, CV_8UC1, cv::Scalar(255));
    tiny.at<uint8_t>(0, 0) = 0;
    EXPECT_TRUE(ExtractSkeleton(tiny, SkeletonOptions()).ok());
  }
}

TEST(SkeletonTest, FixedThresholdSeesOnlyDarkerInk) {
  cv::Mat page = WhitePage(200, 100);
  DrawCurve(Bezier({Vec2(20.5, 30.5), Vec2(180.5, 30.5)}), 3, cv::Scalar(0), &page);
  DrawCurve(Bezier({Vec2(20.5, 70.5), Vec2(180.5, 70.5)}), 3, cv::Scalar(180), &page);
  SkeletonOptions o;
  o.threshold = 100;
  StatusOr<Skeleton> s = ExtractSkeleton(page, o);
  ASSERT_TRUE(s.ok());
  EXPECT_GT(cv::countNonZero(s->skeleton.rowRange(25, 36)), 100);
  EXPECT_EQ(cv::countNonZero(s->skeleton.rowRange(60, 80)), 0);
}

TEST(SkeletonTest, OpenCurvesCanBeTurnedOff) {
  cv::Mat page = WhitePage(200, 100);
  DrawCurve(Bezier({Vec2(20.5, 50.5), Vec2(180.5, 50.5)}), 3, cv::Scalar(0), &page);
  SkeletonOptions o;
  o.open_curves = false;
  StatusOr<Skeleton> s = ExtractSkeleton(page, o);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(cv::countNonZero(s->skeleton), 0);  // no frontier along a lone stroke
}

// A stroke ending on a closed curve (a T): the open part is joined to the
// frontier, so the skeleton is one piece.
TEST(SkeletonTest, OpenStrokeIsJoinedToTheRegionSkeleton) {
  for (int width : {2, 8}) {
    cv::Mat page = WhitePage(240, 240);
    for (const Bezier& arc : Circle(Vec2(120, 120), 50)) {
      DrawCurve(arc, width, cv::Scalar(0), &page);
    }
    DrawCurve(Bezier({Vec2(170, 120), Vec2(230, 120)}), width, cv::Scalar(0), &page);
    StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
    ASSERT_TRUE(s.ok());
    ExpectWellFormed(*s, page);
    cv::Mat labels;
    EXPECT_EQ(cv::connectedComponents(s->skeleton, labels, 8), 2) << "width " << width;
    // The stroke is there up to near its end.
    EXPECT_GT(cv::countNonZero(s->skeleton(cv::Rect(175, 115, 50, 10))), 40) << width;
  }
}

class GeneratedDrawingTest : public ::testing::TestWithParam<double> {};

TEST_P(GeneratedDrawingTest, SkeletonCoversTheInkAndFollowsTheCurves) {
  DrawingOptions o;
  o.seed = 1;
  o.thickness = GetParam();
  const testing::Drawing d = GenerateDrawing(o);
  StatusOr<Skeleton> s = ExtractSkeleton(d.image, SkeletonOptions());
  ASSERT_TRUE(s.ok());
  ExpectWellFormed(*s, d.image);

  // Ink near the skeleton.
  cv::Mat not_skeleton = s->skeleton == 0, dist;
  cv::distanceTransform(not_skeleton, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  int ink = 0, ink_near = 0;
  for (int y = 0; y < d.image.rows; ++y) {
    for (int x = 0; x < d.image.cols; ++x) {
      if (!s->ink.at<uint8_t>(y, x)) continue;
      ++ink;
      ink_near += dist.at<float>(y, x) <= o.thickness / 2 + 1.5;
    }
  }
  EXPECT_GE(ink_near, 0.95 * ink);

  // Skeleton near the true curves.
  const CurveSamples truth(d.curves, d.image.size());
  const std::vector<Vec2> points = SkeletonPoints(*s);
  int near = 0;
  for (const Vec2& p : points) near += truth.Distance(p) <= 1.5;
  EXPECT_GE(near, 0.95 * points.size());
  // And along them.
  int covered = 0;
  for (const Vec2& t : truth.all()) {
    const int x = std::clamp(static_cast<int>(t.x()), 0, d.image.cols - 1);
    const int y = std::clamp(static_cast<int>(t.y()), 0, d.image.rows - 1);
    covered += dist.at<float>(y, x) <= o.thickness / 2 + 1.5;
  }
  EXPECT_GE(covered, 0.95 * truth.all().size());
}

INSTANTIATE_TEST_SUITE_P(Thickness, GeneratedDrawingTest, ::testing::Values(2.0, 8.0));

TEST(SkeletonTest, SameInputSameOutput) {
  DrawingOptions o;
  o.seed = 7;
  o.thickness = 3;
  o.strokes_per_curve = 3;  // sketchy
  const testing::Drawing d = GenerateDrawing(o);
  StatusOr<Skeleton> a = ExtractSkeleton(d.image, SkeletonOptions());
  StatusOr<Skeleton> b = ExtractSkeleton(d.image, SkeletonOptions());
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectWellFormed(*a, d.image);
  EXPECT_EQ(cv::norm(a->skeleton, b->skeleton, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a->thickness, b->thickness, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a->regions, b->regions, cv::NORM_INF), 0);
  // OpenCV's own threads (labelling, morphology) change nothing.
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  StatusOr<Skeleton> one = ExtractSkeleton(d.image, SkeletonOptions());
  cv::setNumThreads(threads);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(cv::norm(a->skeleton, one->skeleton, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a->regions, one->regions, cv::NORM_INF), 0);
  // An ROI of a larger image (not continuous) gives the same result.
  cv::Mat big(d.image.rows + 10, d.image.cols + 20, CV_8UC1, cv::Scalar(255));
  d.image.copyTo(big(cv::Rect(5, 3, d.image.cols, d.image.rows)));
  StatusOr<Skeleton> c = ExtractSkeleton(big(cv::Rect(5, 3, d.image.cols, d.image.rows)),
                                         SkeletonOptions());
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(cv::norm(a->skeleton, c->skeleton, cv::NORM_INF), 0);
}

TEST(ZhangSuenTest, SameAsOpenCvContrib) {
  // Random blobs and a drawing, with an empty border (ximgproc never thins
  // the border).
  cv::RNG rng(12345);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat mask = cv::Mat::zeros(90, 110, CV_8UC1);
    for (int i = 0; i < 12; ++i) {
      const cv::Point c(rng.uniform(10, 100), rng.uniform(10, 80));
      cv::ellipse(mask, c, cv::Size(rng.uniform(1, 15), rng.uniform(1, 15)),
                  rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(255), cv::FILLED);
    }
    mask.row(0).setTo(0);
    mask.row(mask.rows - 1).setTo(0);
    mask.col(0).setTo(0);
    mask.col(mask.cols - 1).setTo(0);
    cv::Mat expected;
    cv::ximgproc::thinning(mask, expected, cv::ximgproc::THINNING_ZHANGSUEN);
    EXPECT_EQ(cv::norm(internal::ZhangSuenThinning(mask), expected, cv::NORM_INF), 0)
        << "trial " << trial;
  }
  DrawingOptions o;
  o.thickness = 6;
  const testing::Drawing d = GenerateDrawing(o);
  const cv::Mat ink = d.image < 128;
  cv::Mat expected;
  cv::ximgproc::thinning(ink, expected, cv::ximgproc::THINNING_ZHANGSUEN);
  EXPECT_EQ(cv::norm(internal::ZhangSuenThinning(ink), expected, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace parsimony::models::sketch
