// Tiled `dpp lines` (scheduler/dpp_lines_tiled.h): clipping to a tile's
// core, joining line ends across tile borders, and a tiled extraction that
// scores like an untiled one, whole lines across borders, for any thread
// count.
#include "scheduler/dpp_lines_tiled.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "scheduler/parallel.h"
#include "tests/support/networks.h"

namespace parsimony::scheduler {
namespace {

double Length(const Polyline& l) {
  double s = 0;
  for (size_t i = 0; i + 1 < l.points.size(); ++i) s += (l.points[i + 1] - l.points[i]).norm();
  if (l.closed && l.points.size() > 2) s += (l.points.front() - l.points.back()).norm();
  return s;
}

TEST(ClipPolylineTest, KeepsThePartsInsideWithEndsOnTheBorder) {
  Polyline zigzag;
  zigzag.points = {{-10, 5}, {5, 5}, {5, 20}, {8, 20}, {8, 5}, {30, 5}};
  const std::vector<Polyline> parts = ClipPolyline(zigzag, cv::Rect2d(0, 0, 10, 10));
  ASSERT_EQ(parts.size(), 2u);
  EXPECT_NEAR(parts[0].points.front().x(), 0, 1e-12);
  EXPECT_NEAR(parts[0].points.back().y(), 10, 1e-12);
  EXPECT_NEAR(parts[1].points.front().y(), 10, 1e-12);
  EXPECT_NEAR(parts[1].points.back().x(), 10, 1e-12);
  EXPECT_NEAR(Length(parts[0]) + Length(parts[1]), 5 + 5 + 5 + 2, 1e-9);
}

TEST(ClipPolylineTest, ClosedLinesStayClosedInsideAndOpenWhereTheyLeave) {
  Polyline square;
  square.closed = true;
  square.points = {{2, 2}, {8, 2}, {8, 8}, {2, 8}};
  const std::vector<Polyline> inside = ClipPolyline(square, cv::Rect2d(0, 0, 10, 10));
  ASSERT_EQ(inside.size(), 1u);
  EXPECT_TRUE(inside[0].closed);
  EXPECT_NEAR(Length(inside[0]), 24, 1e-9);
  // Cut by x = 5: the left half is one open piece through the first point.
  const std::vector<Polyline> half = ClipPolyline(square, cv::Rect2d(0, 0, 5, 10));
  ASSERT_EQ(half.size(), 1u);
  EXPECT_FALSE(half[0].closed);
  EXPECT_NEAR(Length(half[0]), 3 + 6 + 3, 1e-9);
}

TEST(JoinEndsTest, PairsTheClosestEndsOnceAndClosesRings) {
  Polyline a, b, c, d, e;
  a.points = {{0, 0}, {10, 0}};
  b.points = {{11, 0.5}, {20, 0}};
  c.points = {{13, 2}, {12, 9}};  // its front is near both, but b's front is nearer a
  d.points = {{30, 0}, {40, 0}, {40, 10}};
  e.points = {{40.5, 10.5}, {30, 10}, {30, 1}};
  int joins = 0;
  const std::vector<Polyline> out =
      JoinEnds({a, b, c, d, e}, 4, [](const Vec2&) { return true; }, &joins);
  // a+b (and b's back end has nothing near), c alone, d+e closed.
  EXPECT_EQ(joins, 3);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(Length(out[0]), 10 + std::hypot(1, 0.5) + std::hypot(9, 0.5), 1e-9);
  EXPECT_FALSE(out[0].closed);
  EXPECT_EQ(out[1].points.size(), 2u);
  EXPECT_TRUE(out[2].closed);
  EXPECT_EQ(out[2].points.size(), 6u);
  // Ends that may not join stay apart.
  const std::vector<Polyline> apart =
      JoinEnds({a, b}, 4, [](const Vec2& p) { return p.x() > 10.5; }, &joins);
  EXPECT_EQ(joins, 0);
  EXPECT_EQ(apart.size(), 2u);
}

// A vessel tree at the DRIVE size cut into four tiles of about 290 px: the
// lines that cross the two borders come out whole, at the untiled score.
TEST(TiledLinesTest, ScoresLikeUntiledWithLinesJoinedForAnyThreadCount) {
  parsimony::testing::VesselTreeOptions v;
  v.depth = 4;
  v.seed = 4;
  const auto truth = parsimony::testing::GenerateVesselTree(v);
  TiledLineOptions o;
  auto score = [&](const models::dpp::LineNetwork& n) {
    return parsimony::testing::ScoreLines(truth.centerlines, n.lines, 2.0, truth.image.cols,
                                          truth.image.rows);
  };
  SerialExecutor serial;
  StatusOr<TiledLineNetwork> whole = ExtractLinesTiled(truth.image, o, serial);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  EXPECT_EQ(whole->num_tiles, 1);
  o.tiles.tile_px = 300;
  StatusOr<TiledLineNetwork> one = ExtractLinesTiled(truth.image, o, serial);
  OpenMpExecutor two_threads(2);
  StatusOr<TiledLineNetwork> two = ExtractLinesTiled(truth.image, o, two_threads);
  ASSERT_TRUE(one.ok() && two.ok());
  EXPECT_EQ(one->num_tiles, 4);
  const auto s_whole = score(whole->network), s_tiled = score(one->network);
  std::printf("untiled: P %.3f R %.3f F %.3f, %zu lines; 4 tiles: P %.3f R %.3f F %.3f, %zu "
              "lines, %d joins\n",
              s_whole.precision, s_whole.recall, s_whole.f_measure, whole->network.lines.size(),
              s_tiled.precision, s_tiled.recall, s_tiled.f_measure, one->network.lines.size(),
              one->num_joins);
  EXPECT_GE(s_tiled.f_measure, s_whole.f_measure - 0.05);
  EXPECT_GE(s_tiled.precision, 0.9);
  EXPECT_GT(one->num_joins, 0);
  // Joined across borders: a line end left exactly on a tile border (where
  // clipping cut it) had no partner from the other side.
  int cut_ends = 0;
  const double bx = truth.image.cols / 2, by = truth.image.rows / 2;  // SplitIntoTiles' cuts
  for (const Polyline& l : one->network.lines) {
    if (l.closed) continue;
    for (const Vec2& e : {l.points.front(), l.points.back()}) {
      if (std::abs(e.x() - bx) < 1e-9 || std::abs(e.y() - by) < 1e-9) ++cut_ends;
    }
  }
  std::printf("%d line ends left on a tile border\n", cut_ends);
  EXPECT_LE(cut_ends, 1 + one->num_joins / 4);

  ASSERT_EQ(one->network.lines.size(), two->network.lines.size());
  for (size_t i = 0; i < one->network.lines.size(); ++i) {
    const auto& p = one->network.lines[i].points;
    const auto& q = two->network.lines[i].points;
    ASSERT_EQ(p.size(), q.size());
    for (size_t k = 0; k < p.size(); ++k) {
      EXPECT_EQ(p[k].x(), q[k].x());
      EXPECT_EQ(p[k].y(), q[k].y());
    }
  }
}

// Light veins on black, as a leaf lit from behind: a 13 px midrib (wider
// than the default band of half-widths up to 3 px) and thin veins leaving it
// at varied angles and widths. The full-size pass follows the thin veins;
// the midrib needs the coarse pass.
TEST(CoarsePassTest, FindsAStrokeWiderThanTheBandWithoutDoublingTheThinOnes) {
  for (const uint64_t seed : {1, 2}) {
    cv::Mat image(512, 512, CV_8UC3, cv::Scalar(0, 0, 0));
    Rng rng(seed);
    const double y0 = 150 + 60 * rng.Uniform(), y1 = 320 + 60 * rng.Uniform();
    const Polyline midrib{{Vec2(30, y0), Vec2(480, y1)}, false};
    std::vector<Polyline> thin;
    // Veins leave at 35-70 degrees from the midrib, on alternate sides.
    const Vec2 along = (midrib.points[1] - midrib.points[0]).normalized();
    const double heading = std::atan2(along.y(), along.x());
    for (int k = 0; k < 6; ++k) {
      const double t = 0.1 + 0.14 * k + 0.04 * rng.Uniform();
      const Vec2 start = midrib.points[0] + t * (midrib.points[1] - midrib.points[0]);
      const double turn = (0.6 + 0.6 * rng.Uniform()) * (k % 2 ? 1 : -1);
      const double length = 100 + 50 * rng.Uniform();
      const Vec2 end =
          start + length * Vec2(std::cos(heading + turn), std::sin(heading + turn));
      thin.push_back(Polyline{{start, end}, false});
    }
    auto draw = [&](const Polyline& l, int width) {
      cv::line(image, cv::Point2d(l.points[0].x(), l.points[0].y()),
               cv::Point2d(l.points[1].x(), l.points[1].y()), cv::Scalar(235, 235, 235), width,
               cv::LINE_AA);
    };
    for (size_t k = 0; k < thin.size(); ++k) draw(thin[k], 2 + static_cast<int>(k % 3));
    draw(midrib, 13);
    // Thin veins are seen from outside the midrib only.
    std::vector<Polyline> thin_truth;
    for (const Polyline& l : thin) {
      const Vec2 d = (l.points[1] - l.points[0]).normalized();
      thin_truth.push_back(Polyline{{l.points[0] + 12 * d, l.points[1]}, false});
    }
    std::vector<Polyline> all_truth = thin_truth;
    all_truth.push_back(midrib);
    TiledLineOptions o;
    o.run.model.polarity = models::dpp::LinePolarity::kAuto;
    SerialExecutor serial;
    StatusOr<TiledLineNetwork> one_pass = ExtractLinesTiled(image, o, serial);
    o.coarse_factor = 2;
    StatusOr<TiledLineNetwork> two_pass = ExtractLinesTiled(image, o, serial);
    ASSERT_TRUE(one_pass.ok() && two_pass.ok());
    auto score = [&](const std::vector<Polyline>& truth, const TiledLineNetwork& n) {
      return parsimony::testing::ScoreLines(truth, n.network.lines, 3.0, 512, 512);
    };
    const auto midrib_one = score({midrib}, *one_pass), midrib_two = score({midrib}, *two_pass);
    const auto all_two = score(all_truth, *two_pass), thin_two = score(thin_truth, *two_pass);
    std::printf("seed %d: midrib recall %.3f one pass, %.3f two passes (%d coarse lines); two "
                "passes: P %.3f R %.3f, thin veins R %.3f\n",
                static_cast<int>(seed), midrib_one.recall, midrib_two.recall,
                two_pass->num_coarse_lines, all_two.precision, all_two.recall, thin_two.recall);
    if (const char* dir = std::getenv("PARSIMONY_TEST_DUMP")) {
      cv::Mat overlay = image * 0.5;
      for (const Polyline& l : two_pass->network.lines) {
        for (size_t i = 0; i + 1 < l.points.size(); ++i) {
          cv::line(overlay, cv::Point2d(l.points[i].x(), l.points[i].y()),
                   cv::Point2d(l.points[i + 1].x(), l.points[i + 1].y()), cv::Scalar(0, 0, 255), 1);
        }
      }
      cv::imwrite(std::string(dir) + "/coarse_" + std::to_string(seed) + ".png", overlay);
    }
    EXPECT_LT(midrib_one.recall, 0.5) << "the test needs a stroke the band misses";
    EXPECT_GE(midrib_two.recall, 0.85);
    EXPECT_GE(all_two.precision, 0.9);
    EXPECT_GE(thin_two.recall, 0.85);
  }
}

TEST(ResolvePolarityTest, LinesAreTheOppositeOfTheMedianGrey) {
  using models::dpp::LinePolarity;
  using models::dpp::ResolvePolarity;
  const cv::Mat paper(64, 64, CV_8UC1, cv::Scalar(240)), night(64, 64, CV_8UC3, cv::Scalar(20));
  EXPECT_EQ(ResolvePolarity(LinePolarity::kAuto, paper), LinePolarity::kDark);
  EXPECT_EQ(ResolvePolarity(LinePolarity::kAuto, night), LinePolarity::kLight);
  EXPECT_EQ(ResolvePolarity(LinePolarity::kEither, night), LinePolarity::kEither);
}

}  // namespace
}  // namespace parsimony::scheduler
