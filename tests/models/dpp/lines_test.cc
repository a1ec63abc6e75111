// Line networks by Delaunay point process (thesis 6.3.1) on generated images
// with known centerlines: precision and F-measure at 2 px (thesis Table
// 6.1: 0.79 / 0.73 on real images).
#include "models/dpp/lines.h"

#include <chrono>
#include <cstdlib>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/drawings.h"
#include "tests/support/networks.h"

namespace parsimony::models::dpp {
namespace {

using parsimony::testing::LineScore;

struct Outcome {
  LineScore score;
  LineNetwork network;
  double seconds = 0;
};

Outcome Extract(const parsimony::testing::LineNetwork& truth, const LineRunOptions& o) {
  SerialExecutor executor;
  const auto start = std::chrono::steady_clock::now();
  auto result = ExtractLineNetwork(truth.image, o, executor);
  Outcome out;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return out;
  out.network = *result;
  out.score = parsimony::testing::ScoreLines(truth.centerlines, result->lines, 2.0,
                                             truth.image.cols, truth.image.rows);
  std::printf("%d points, %d active edges, %zu lines: precision %.3f recall %.3f F %.3f, %.1f s\n",
              result->num_points, result->num_active_edges, result->lines.size(),
              out.score.precision, out.score.recall, out.score.f_measure, out.seconds);
  if (const char* dir = std::getenv("PARSIMONY_TEST_DUMP")) {
    cv::Mat overlay = truth.image.clone();
    for (const Polyline& l : result->lines) {
      for (size_t i = 0; i + 1 < l.points.size(); ++i) {
        cv::line(overlay, cv::Point2d(l.points[i].x(), l.points[i].y()),
                 cv::Point2d(l.points[i + 1].x(), l.points[i + 1].y()), cv::Scalar(255, 255, 0), 1,
                 cv::LINE_AA);
      }
    }
    static int n = 0;
    cv::imwrite(std::string(dir) + "/lines_" + std::to_string(n++) + ".png", overlay);
  }
  return out;
}

class VesselTreeTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(VesselTreeTest, PrecisionAndFMeasureAtTwoPixels) {
  parsimony::testing::VesselTreeOptions v;  // 565 x 584, the DRIVE size
  v.seed = GetParam();
  v.depth = 4;  // 16 tips, branches of 40-70 px
  const auto truth = parsimony::testing::GenerateVesselTree(v);
  const Outcome r = Extract(truth, LineRunOptions());
  EXPECT_GE(r.score.precision, 0.9);
  EXPECT_GE(r.score.f_measure, 0.9);
  // An editable network: polylines between junctions and ends, not one per
  // edge (a ladder of parallel edges would give hundreds).
  EXPECT_LE(r.network.lines.size(), 80u);
}

// A fifth level of short tips (about 30 px, 1.5 px wide): what a length
// prior tied to the image size used to drop (recall 0.51-0.65).
TEST_P(VesselTreeTest, ShortTipsOfAFifthLevelAreFound) {
  parsimony::testing::VesselTreeOptions v;
  v.seed = GetParam();
  v.depth = 5;
  const auto truth = parsimony::testing::GenerateVesselTree(v);
  const Outcome r = Extract(truth, LineRunOptions());
  EXPECT_GE(r.score.recall, 0.75);
  EXPECT_GE(r.score.precision, 0.9);
}

INSTANTIATE_TEST_SUITE_P(Seeds, VesselTreeTest, ::testing::Values(1, 2, 3));

class TileGridTest : public ::testing::TestWithParam<double> {};

TEST_P(TileGridTest, PrecisionAndFMeasureAtTwoPixels) {
  parsimony::testing::TileGridOptions t;
  t.angle_deg = GetParam();
  t.seed = static_cast<uint64_t>(GetParam()) + 1;
  const auto truth = parsimony::testing::GenerateTileGrid(t);
  const Outcome r = Extract(truth, LineRunOptions());
  EXPECT_GE(r.score.precision, 0.75);
  EXPECT_GE(r.score.f_measure, 0.75);
}

INSTANTIATE_TEST_SUITE_P(Angles, TileGridTest, ::testing::Values(7.0, 31.0));

// Thin curved strokes (not trees or grids): chains of cubic pieces with
// T-junctions, 1-2 px wide, on a 768 x 768 page, seeds and widths varied.
struct DrawingCase {
  uint64_t seed;
  double thickness;
  int num_curves;
};

class ThinDrawingTest : public ::testing::TestWithParam<DrawingCase> {};

TEST_P(ThinDrawingTest, CurvesAreFollowedAtTwoPixels) {
  parsimony::testing::DrawingOptions d;
  d.width = d.height = 768;
  d.seed = GetParam().seed;
  d.thickness = GetParam().thickness;
  d.num_curves = GetParam().num_curves;
  d.max_pieces = 3;
  const parsimony::testing::Drawing drawing = parsimony::testing::GenerateDrawing(d);
  parsimony::testing::LineNetwork truth;
  truth.image = drawing.image;
  for (const Bezier& c : drawing.curves) {
    Polyline l;
    l.points = c.Sample(std::max(8, static_cast<int>(c.Length())));
    truth.centerlines.push_back(l);
  }
  const Outcome r = Extract(truth, LineRunOptions());
  EXPECT_GE(r.score.precision, 0.9);
  EXPECT_GE(r.score.f_measure, 0.8);
}

INSTANTIATE_TEST_SUITE_P(SeedsAndWidths, ThinDrawingTest,
                         ::testing::Values(DrawingCase{11, 1.0, 10}, DrawingCase{12, 2.0, 14},
                                           DrawingCase{13, 1.5, 8}));

TEST(LineNetworkTest, BlankImageGivesNoLines) {
  cv::Mat blank(64, 80, CV_8UC1, cv::Scalar(200));
  SerialExecutor executor;
  LineRunOptions o;
  o.anneal.proposals = 20000;
  auto result = ExtractLineNetwork(blank, o, executor);
  ASSERT_TRUE(result.ok());
  EXPECT_TRUE(result->lines.empty());
}

TEST(LineNetworkTest, BadInputIsRefused) {
  SerialExecutor executor;
  EXPECT_FALSE(ExtractLineNetwork(cv::Mat(), LineRunOptions(), executor).ok());
  EXPECT_FALSE(ExtractLineNetwork(cv::Mat(4, 4, CV_8UC1), LineRunOptions(), executor).ok());
  LineRunOptions o;
  o.model.alpha = 1;
  EXPECT_FALSE(ExtractLineNetwork(cv::Mat(64, 64, CV_8UC1), o, executor).ok());
}

}  // namespace
}  // namespace parsimony::models::dpp
