// Object contouring by Delaunay point process (thesis 6.3.3) on generated
// scenes with a known object mask: intersection over union with the truth,
// and the fidelity/simplicity trade-off of α (thesis Fig. 6.15: fewer
// vertices as α grows).
#include "models/dpp/contour.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/networks.h"

namespace parsimony::models::dpp {
namespace {

using parsimony::testing::ContourScene;

struct Outcome {
  ContourResult result;
  double iou = 0;
  double seconds = 0;
};

double SignedArea(const Polyline& ring) {
  double a = 0;
  for (size_t i = 0; i < ring.points.size(); ++i) {
    const Vec2& p = ring.points[i];
    const Vec2& q = ring.points[(i + 1) % ring.points.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return a / 2;
}

// The rings drawn over the image, for a human to look at
// (PARSIMONY_TEST_DUMP=dir).
void Dump(const ContourScene& scene, const ContourResult& r, const std::string& name) {
  const char* dir = std::getenv("PARSIMONY_TEST_DUMP");
  if (!dir) return;
  cv::Mat overlay = scene.image.clone();
  cv::Mat tint(overlay.size(), overlay.type(), cv::Scalar(255, 160, 0));
  cv::Mat blended;
  cv::addWeighted(overlay, 0.6, tint, 0.4, 0, blended);
  blended.copyTo(overlay, r.mask);
  cv::Mat white;
  cv::inRange(scene.scribbles, cv::Scalar(255, 255, 255), cv::Scalar(255, 255, 255), white);
  scene.scribbles.copyTo(overlay, 255 - white);
  for (const Polyline& ring : r.rings) {
    for (size_t i = 0; i < ring.points.size(); ++i) {
      const Vec2& p = ring.points[i];
      const Vec2& q = ring.points[(i + 1) % ring.points.size()];
      cv::line(overlay, cv::Point2d(p.x(), p.y()), cv::Point2d(q.x(), q.y()),
               cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
      cv::circle(overlay, cv::Point2d(p.x(), p.y()), 2, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
    }
  }
  cv::imwrite(std::string(dir) + "/contour_" + name + ".png", overlay);
}

Outcome Extract(const ContourScene& scene, const ContourRunOptions& o, const std::string& name) {
  SerialExecutor executor;
  const auto start = std::chrono::steady_clock::now();
  RunSummary summary;
  auto result = ExtractContour(scene.image, scene.scribbles, o, executor, {}, &summary);
  Outcome out;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return out;
  out.result = *result;
  out.iou = parsimony::testing::MaskIoU(scene.mask, result->mask);
  std::printf(
      "%s: alpha %g: %d points, %d object faces, %zu rings, %d "
      "vertices: IoU %.4f, %.1f s\n",
      name.c_str(), o.model.alpha, result->num_points, result->num_object_faces,
      result->rings.size(), result->num_vertices, out.iou, out.seconds);
  Dump(scene, *result, name);
  return out;
}

TEST(ContourOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(ContourOptions().Check().ok());
  EXPECT_TRUE(ContourRunOptions().Check().ok());
  EXPECT_TRUE(ScribbleOptions().Check().ok());
}

TEST(ContourOptionsTest, BadFieldsAreNamed) {
  ContourOptions o;
  o.alpha = 1;
  EXPECT_NE(o.Check().message().find("alpha"), std::string::npos);
  o = ContourOptions();
  o.scribbles.blur_px = 4;
  EXPECT_NE(o.Check().message().find("blur_px"), std::string::npos);
}

TEST(ForegroundProbabilityTest, FollowsTheScribbledColours) {
  parsimony::testing::ContourSceneOptions so;
  const ContourScene scene = parsimony::testing::GenerateContourScene(so);
  auto h = ForegroundProbability(scene.image, scene.scribbles, ScribbleOptions());
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  // Mean H(i|1) over the true object and over the rest.
  const double inside = cv::mean(*h, scene.mask)[0];
  const double outside = cv::mean(*h, 255 - scene.mask)[0];
  EXPECT_GT(inside, 0.8);
  EXPECT_LT(outside, 0.2);
}

// Antialiased or JPEG strokes are off pure blue and red by a few tens of
// levels: the same map.
TEST(ForegroundProbabilityTest, StrokesWithinTheToleranceCount) {
  const ContourScene scene =
      parsimony::testing::GenerateContourScene(parsimony::testing::ContourSceneOptions());
  cv::Mat off = scene.scribbles.clone(), blue, red;
  cv::inRange(off, cv::Scalar(255, 0, 0), cv::Scalar(255, 0, 0), blue);
  cv::inRange(off, cv::Scalar(0, 0, 255), cv::Scalar(0, 0, 255), red);
  off.setTo(cv::Scalar(200, 55, 30), blue);  // BGR
  off.setTo(cv::Scalar(40, 60, 196), red);
  auto exact = ForegroundProbability(scene.image, scene.scribbles, ScribbleOptions());
  auto tolerant = ForegroundProbability(scene.image, off, ScribbleOptions());
  ASSERT_TRUE(exact.ok() && tolerant.ok());
  EXPECT_EQ(cv::norm(*exact, *tolerant, cv::NORM_INF), 0);
  off.setTo(cv::Scalar(190, 0, 0), blue);  // 65 below pure blue: ignored
  EXPECT_FALSE(ForegroundProbability(scene.image, off, ScribbleOptions()).ok());
}

// Two objects of one colour, a blue stroke on the left one: the right one is
// not "this object" (unless --anywhere).
TEST(ForegroundProbabilityTest, OnlyWhatTheBlueStrokesReachIsObject) {
  cv::Mat image(120, 200, CV_8UC3, cv::Scalar(60, 150, 90));
  cv::rectangle(image, cv::Rect(20, 30, 50, 60), cv::Scalar(200, 90, 170), cv::FILLED);
  cv::rectangle(image, cv::Rect(130, 30, 50, 60), cv::Scalar(200, 90, 170), cv::FILLED);
  cv::Mat scribbles(image.size(), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::line(scribbles, {35, 60}, {55, 60}, cv::Scalar(255, 0, 0), 3);
  cv::rectangle(scribbles, cv::Rect(8, 18, 74, 84), cv::Scalar(0, 0, 255), 2);
  ScribbleOptions o;
  auto h = ForegroundProbability(image, scribbles, o);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_GT(cv::mean((*h)(cv::Rect(25, 35, 40, 50)))[0], 0.8);
  EXPECT_LT(cv::mean((*h)(cv::Rect(135, 35, 40, 50)))[0], 0.25);
  o.anywhere = true;
  h = ForegroundProbability(image, scribbles, o);
  ASSERT_TRUE(h.ok());
  EXPECT_GT(cv::mean((*h)(cv::Rect(135, 35, 40, 50)))[0], 0.8);
}

// A striped two-colour, noisy object on a background that shares neither
// colour: both colour models find it (the real-photo difference between
// them is in docs/BENCHMARKS.md).
TEST(ForegroundProbabilityTest, BothColourModelsFindAStripedNoisyObject) {
  cv::Mat image(120, 160, CV_8UC3, cv::Scalar(40, 160, 60));
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(0));
  cv::circle(mask, {80, 60}, 40, cv::Scalar(255), cv::FILLED);
  cv::Mat object(image.size(), CV_8UC3);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      object.at<cv::Vec3b>(y, x) = ((x / 6) % 2) ? cv::Vec3b(30, 40, 200) : cv::Vec3b(210, 200, 40);
    }
  }
  object.copyTo(image, mask);
  cv::Mat noise(image.size(), CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(12));
  cv::add(image, noise, image);
  cv::Mat scribbles(image.size(), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::line(scribbles, {60, 60}, {100, 60}, cv::Scalar(255, 0, 0), 3);
  cv::circle(scribbles, {80, 60}, 52, cv::Scalar(0, 0, 255), 3);
  for (auto model : {ScribbleOptions::ColorModel::kMixture, ScribbleOptions::ColorModel::kNearest}) {
    ScribbleOptions o;
    o.color_model = model;
    auto h = ForegroundProbability(image, scribbles, o);
    ASSERT_TRUE(h.ok());
    cv::Mat inner, outer;
    cv::erode(mask, inner, cv::Mat(), {-1, -1}, 6);
    cv::dilate(mask, outer, cv::Mat(), {-1, -1}, 6);
    EXPECT_GT(cv::mean(*h, inner)[0], 0.85);
    EXPECT_LT(cv::mean(*h, 255 - outer)[0], 0.15);
  }
}

TEST(ForegroundProbabilityTest, BadScribblesSayWhatToDo) {
  const ContourScene scene =
      parsimony::testing::GenerateContourScene(parsimony::testing::ContourSceneOptions());
  cv::Mat small;
  cv::resize(scene.scribbles, small, cv::Size(100, 80), 0, 0, cv::INTER_NEAREST);
  auto r = ForegroundProbability(scene.image, small, ScribbleOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(),
            "scribbles are 100x80 but the image is "
            "320x240: draw them on a copy of the image");
  cv::Mat no_blue = scene.scribbles.clone(), blue;
  cv::inRange(scene.scribbles, cv::Scalar(255, 0, 0), cv::Scalar(255, 0, 0), blue);
  ASSERT_GT(cv::countNonZero(blue), 0);
  no_blue.setTo(cv::Scalar(255, 255, 255), blue);
  r = ForegroundProbability(scene.image, no_blue, ScribbleOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no blue (object)"), std::string::npos)
      << r.status().message();
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos);
}

// IoU with the true mask on three scenes; the mask matches the rings (the
// outer ones positive), and the rings are closed.
TEST(ContourQualityTest, IoUOnGeneratedScenes) {
  for (uint64_t seed : {1, 2, 3}) {
    parsimony::testing::ContourSceneOptions so;
    so.seed = seed;
    const ContourScene scene = parsimony::testing::GenerateContourScene(so);
    ContourRunOptions o;
    const Outcome r = Extract(scene, o, "seed" + std::to_string(seed));
    RecordProperty("iou_seed" + std::to_string(seed), std::to_string(r.iou));
    EXPECT_GE(r.iou, 0.9) << "seed " << seed;
    double area = 0, perimeter = 0;
    for (const Polyline& ring : r.result.rings) {
      EXPECT_TRUE(ring.closed);
      area += SignedArea(ring);
      for (size_t i = 0; i < ring.points.size(); ++i) {
        perimeter += (ring.points[(i + 1) % ring.points.size()] - ring.points[i]).norm();
      }
    }
    // Pixel centres in the polygons vs its area: off by at most about half
    // a pixel along the outline.
    EXPECT_NEAR(cv::countNonZero(r.result.mask), area, 0.5 * perimeter + 10) << "seed " << seed;
    EXPECT_GT(area, 0) << "seed " << seed;
  }
}

// Flat-coloured rectangles for the topology of the output: a frame (one
// outer ring, one hole) and a band along the left border (one ring that
// runs along the border).
ContourScene RectangleScene(const std::vector<cv::Rect>& object, const std::vector<cv::Rect>& holes,
                            const std::vector<std::pair<cv::Point, cv::Point>>& blue,
                            const std::vector<std::pair<cv::Point, cv::Point>>& red) {
  ContourScene scene;
  scene.image = cv::Mat(120, 160, CV_8UC3, cv::Scalar(60, 150, 90));
  scene.mask = cv::Mat(120, 160, CV_8UC1, cv::Scalar(0));
  for (const cv::Rect& r : object) scene.mask(r).setTo(255);
  for (const cv::Rect& r : holes) scene.mask(r).setTo(0);
  scene.image.setTo(cv::Scalar(200, 90, 170), scene.mask);
  scene.scribbles = cv::Mat(120, 160, CV_8UC3, cv::Scalar(255, 255, 255));
  for (const auto& [a, b] : blue) cv::line(scene.scribbles, a, b, cv::Scalar(255, 0, 0), 3);
  for (const auto& [a, b] : red) cv::line(scene.scribbles, a, b, cv::Scalar(0, 0, 255), 3);
  return scene;
}

ContourRunOptions Quick() {
  ContourRunOptions o;
  o.anneal.proposals = 60000;
  return o;
}

// Two object triangles that touch at one vertex: two rings, each a
// triangle, not one figure-eight.
TEST(ContourTopologyTest, APinchMakesTwoRings) {
  const cv::Mat image(100, 100, CV_8UC3, cv::Scalar(128, 128, 128));
  const cv::Mat h(100, 100, CV_32F, cv::Scalar(0.5));
  auto energy = std::make_shared<ContourEnergy>(image, h, ContourOptions());
  auto problem = std::make_shared<ProcessProblem>(100, 100, std::vector<double>(100 * 100, 1.0),
                                                  energy, ContourOptions().process);
  DelaunayProcess::Snapshot s;
  s.points = {{50, 50}, {20, 50}, {50, 20}, {80, 50}, {50, 80}};
  s.ids = {4, 5, 6, 7, 8};
  s.next_id = 9;
  s.faces = {{4, 5, 6}, {4, 7, 8}};
  DelaunayProcess process(problem);
  process.Restore(s);
  const std::vector<Polyline> rings = ChainObjectBoundary(process);
  ASSERT_EQ(rings.size(), 2u);
  for (const Polyline& ring : rings) {
    EXPECT_EQ(ring.points.size(), 3u);
    EXPECT_NEAR(SignedArea(ring), 30 * 30 / 2.0, 1e-9);
  }
  // The mask holds the pixel centres of both triangles, by the energy's rule.
  const cv::Mat mask = RasterizeObject(process, 100, 100);
  const ImageStats stats(image);
  const double expected = stats.Triangle({50, 50}, {20, 50}, {50, 20}).count +
                          stats.Triangle({50, 50}, {80, 50}, {50, 80}).count;
  EXPECT_EQ(cv::countNonZero(mask), expected);
}

TEST(ContourTopologyTest, AHoleIsASecondRingOfNegativeArea) {
  const ContourScene scene =
      RectangleScene({cv::Rect(30, 20, 100, 80)}, {cv::Rect(65, 45, 30, 30)},
                     {{{40, 30}, {120, 30}}}, {{{72, 60}, {88, 60}}, {{10, 110}, {150, 110}}});
  const Outcome r = Extract(scene, Quick(), "frame");
  EXPECT_GE(r.iou, 0.95);
  ASSERT_EQ(r.result.rings.size(), 2u);
  std::vector<double> areas = {SignedArea(r.result.rings[0]), SignedArea(r.result.rings[1])};
  std::sort(areas.begin(), areas.end());
  EXPECT_NEAR(areas[0], -30 * 30, 150);
  EXPECT_NEAR(areas[1], 100 * 80, 400);

  // The same seed gives the same outline.
  const Outcome again = Extract(scene, Quick(), "frame_again");
  ASSERT_EQ(again.result.rings.size(), r.result.rings.size());
  for (size_t i = 0; i < r.result.rings.size(); ++i) {
    EXPECT_EQ(again.result.rings[i].points, r.result.rings[i].points);
  }
}

TEST(ContourTopologyTest, AnObjectAlongTheBorderIsOneRingThroughTheBorder) {
  const ContourScene scene = RectangleScene({cv::Rect(0, 0, 60, 120)}, {}, {{{20, 10}, {20, 110}}},
                                            {{{110, 10}, {110, 110}}});
  const Outcome r = Extract(scene, Quick(), "border");
  EXPECT_GE(r.iou, 0.95);
  ASSERT_EQ(r.result.rings.size(), 1u);
  EXPECT_NEAR(SignedArea(r.result.rings[0]), 60 * 120, 400);
  int on_border = 0;
  for (const Vec2& p : r.result.rings[0].points) on_border += p.x() == 0;
  EXPECT_GE(on_border, 2);  // the image corners (0, 0) and (0, 120)
}

TEST(ContourQualityTest, FewerVerticesAsAlphaGrows) {
  const ContourScene scene =
      parsimony::testing::GenerateContourScene(parsimony::testing::ContourSceneOptions());
  std::vector<int> vertices;
  // The thesis' smallest α, the default, and close to 1.
  for (double alpha : {0.0005, 0.05, 0.9}) {
    ContourRunOptions o;
    o.model.alpha = alpha;
    o.anneal.proposals = 100000;
    vertices.push_back(Extract(scene, o, "alpha" + std::to_string(alpha)).result.num_vertices);
    RecordProperty("vertices_alpha" + std::to_string(alpha), std::to_string(vertices.back()));
  }
  EXPECT_GE(vertices[0], vertices[1]);
  EXPECT_GE(vertices[1], vertices[2]);
  EXPECT_GT(vertices[0], vertices[2]);
}

}  // namespace
}  // namespace parsimony::models::dpp

namespace parsimony::models::dpp {
namespace {

// Thin objects (a twig on snow, BSDS 167062) 4 to 8 px wide and about 120 px
// long on a photo-sized image, bent twice, each marked by one stroke along
// it: each gives its outline. (The line model's short-edge prior, edges
// under 14 px paying here, lost all of them.)
TEST(ContourQualityTest, ThinObjectsAreKept) {
  for (int width : {4, 6, 8}) {
    ContourScene scene;
    scene.image = cv::Mat(320, 480, CV_8UC3, cv::Scalar(225, 230, 235));
    cv::Mat noise(scene.image.size(), CV_8UC3);
    cv::theRNG().state = 7 + width;
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(6));
    scene.mask = cv::Mat(scene.image.size(), CV_8UC1, cv::Scalar(0));
    const std::vector<cv::Point> twig = {{150, 200}, {190, 185 - width}, {230, 190}, {270, 170}};
    cv::polylines(scene.mask, twig, false, cv::Scalar(255), width);
    scene.image.setTo(cv::Scalar(40, 55, 70), scene.mask);
    cv::add(scene.image, noise, scene.image);
    scene.scribbles = cv::Mat(scene.image.size(), CV_8UC3, cv::Scalar(255, 255, 255));
    cv::polylines(scene.scribbles, std::vector<cv::Point>{{165, 195}, {190, 185 - width}, {230, 190}},
                  false, cv::Scalar(255, 0, 0), 1);
    cv::Mat ring, inner;
    cv::dilate(scene.mask, ring, cv::Mat(), {-1, -1}, 14);
    cv::dilate(scene.mask, inner, cv::Mat(), {-1, -1}, 10);
    scene.scribbles.setTo(cv::Scalar(0, 0, 255), ring - inner);
    const Outcome r = Extract(scene, Quick(), "thin" + std::to_string(width));
    EXPECT_GE(r.iou, 0.8) << width << " px wide";  // the old prior: 0.44-0.62
  }
}

// Two objects of one colour, a blue stroke on one: the other is not in the
// outline, unless --anywhere.
TEST(ContourQualityTest, OnlyTheMarkedObjectIsOutlined) {
  ContourScene scene = RectangleScene({cv::Rect(15, 30, 50, 60)}, {}, {{{25, 60}, {55, 60}}},
                                      {{{5, 10}, {150, 10}}, {{5, 110}, {150, 110}}});
  cv::rectangle(scene.image, cv::Rect(100, 30, 50, 60), cv::Scalar(200, 90, 170), cv::FILLED);
  const cv::Rect twin(100, 30, 50, 60);
  const Outcome marked = Extract(scene, Quick(), "marked");
  EXPECT_GE(marked.iou, 0.9);
  EXPECT_LT(cv::countNonZero(marked.result.mask(twin)), 0.05 * twin.area());
  ContourRunOptions anywhere = Quick();
  anywhere.model.scribbles.anywhere = true;
  const Outcome both = Extract(scene, anywhere, "anywhere");
  EXPECT_GT(cv::countNonZero(both.result.mask(twin)), 0.8 * twin.area());
}

}  // namespace
// The refinement (contour_refine.h): an object whose outline has 48 teeth
// 5 px deep, on noisy colours, which a polygon of a few dozen vertices
// cannot follow and a cut over the pixels near it can. Measured: IoU 0.918
// for the process' polygon (116 vertices), 0.983 refined (211). Both are
// judged as drawn: the rings rasterized, not the masks.
TEST(ContourQualityTest, TheRefinedOutlineFollowsADetailedEdge) {
  ContourScene scene;
  const int w = 240, h = 200;
  scene.mask = cv::Mat(h, w, CV_8UC1, cv::Scalar(0));
  std::vector<cv::Point> outline;
  for (int k = 0; k < 480; ++k) {
    const double a = 2 * M_PI * k / 480;
    const double r = 60 + 5 * (((k / 5) % 2) ? 1 : -1);  // 48 square teeth
    outline.emplace_back(cvRound(120 + r * std::cos(a)), cvRound(100 + r * std::sin(a)));
  }
  cv::fillPoly(scene.mask, std::vector<std::vector<cv::Point>>{outline}, cv::Scalar(255));
  scene.image = cv::Mat(h, w, CV_8UC3, cv::Scalar(70, 140, 90));
  scene.image.setTo(cv::Scalar(190, 100, 160), scene.mask);
  cv::Mat noise(h, w, CV_16SC3);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0, 12);
  cv::Mat image16;
  scene.image.convertTo(image16, CV_16SC3);
  image16 += noise;
  image16.convertTo(scene.image, CV_8UC3);
  scene.scribbles = cv::Mat(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::line(scene.scribbles, {90, 100}, {150, 100}, cv::Scalar(255, 0, 0), 3);
  cv::circle(scene.scribbles, {120, 100}, 85, cv::Scalar(0, 0, 255), 3);
  const auto drawn_iou = [&](const ContourResult& r) {
    cv::Mat drawn(h, w, CV_8UC1, cv::Scalar(0));
    std::vector<std::vector<cv::Point>> polys;
    for (const Polyline& ring : r.rings) {
      std::vector<cv::Point> p;
      for (const Vec2& v : ring.points) p.emplace_back(cvRound(v.x() * 16), cvRound(v.y() * 16));
      polys.push_back(p);
    }
    // Pixel centres at +0.5: shift by half a pixel, 4 fractional bits.
    cv::fillPoly(drawn, polys, cv::Scalar(255), cv::LINE_8, 4, cv::Point(-8, -8));
    return parsimony::testing::MaskIoU(scene.mask, drawn);
  };
  ContourRunOptions plain = Quick();
  plain.model.refine.band_px = 0;
  const Outcome before = Extract(scene, plain, "teeth_polygon");
  const Outcome after = Extract(scene, Quick(), "teeth_refined");
  const double iou_before = drawn_iou(before.result), iou_after = drawn_iou(after.result);
  std::printf("teeth: drawn IoU %.4f (%d vertices) -> %.4f refined (%d vertices)\n", iou_before,
              before.result.num_vertices, iou_after, after.result.num_vertices);
  EXPECT_GE(iou_after, 0.97);
  EXPECT_GE(iou_after, iou_before + 0.02);
  ASSERT_EQ(after.result.rings.size(), 1u);
  EXPECT_GT(SignedArea(after.result.rings[0]), 0);
}

}  // namespace parsimony::models::dpp
