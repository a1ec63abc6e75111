#include "models/sketch/graph.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "models/sketch/skeleton.h"
#include "tests/support/drawings.h"

namespace parsimony::models::sketch {
namespace {

using parsimony::testing::DrawCurve;

// One-pixel, 8-connected lines (cv::line LINE_8) on an empty skeleton.
cv::Mat Lines(cv::Size size, const std::vector<std::pair<cv::Point, cv::Point>>& lines) {
  cv::Mat skeleton = cv::Mat::zeros(size, CV_8UC1);
  for (const auto& [a, b] : lines) cv::line(skeleton, a, b, cv::Scalar(255), 1, cv::LINE_8);
  return skeleton;
}

cv::Mat ConstantThickness(const cv::Mat& skeleton, float t) {
  cv::Mat thickness = cv::Mat::zeros(skeleton.size(), CV_32FC1);
  thickness.setTo(t, skeleton);
  return thickness;
}

int NonIsolatedPixels(const cv::Mat& skeleton) {
  int n = 0;
  for (int y = 0; y < skeleton.rows; ++y) {
    for (int x = 0; x < skeleton.cols; ++x) {
      if (!skeleton.at<uint8_t>(y, x)) continue;
      int neighbours = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((dx || dy) && nx >= 0 && ny >= 0 && nx < skeleton.cols && ny < skeleton.rows &&
              skeleton.at<uint8_t>(ny, nx)) {
            ++neighbours;
          }
        }
      }
      n += neighbours > 0;
    }
  }
  return n;
}

// The contract of BuildGraph, checked on any skeleton.
void ExpectConsistent(const TopoGraph& g, const cv::Mat& skeleton, const cv::Mat& thickness) {
  // Every kept pixel is a node pixel or one edge's interior point, once.
  int accounted = 0;
  for (const TopoGraph::Node& n : g.nodes) accounted += n.num_pixels;
  std::set<std::pair<int, int>> interior;
  for (const TopoGraph::Edge& e : g.edges) {
    accounted += static_cast<int>(e.pixels.points.size()) - 2;
    for (size_t i = 1; i + 1 < e.pixels.points.size(); ++i) {
      const Vec2& p = e.pixels.points[i];
      const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
      EXPECT_TRUE(interior.insert({x, y}).second) << "pixel twice: " << x << "," << y;
      ASSERT_TRUE(skeleton.at<uint8_t>(y, x)) << "not a skeleton pixel: " << x << "," << y;
      EXPECT_FLOAT_EQ(e.pixels.thickness[i], thickness.at<float>(y, x));
    }
  }
  EXPECT_EQ(accounted, NonIsolatedPixels(skeleton));

  // Degrees are the edge ends; chains start and end at their nodes and are
  // 8-connected.
  std::vector<int> degree(g.nodes.size(), 0);
  for (const TopoGraph::Edge& e : g.edges) {
    ASSERT_GE(e.from, 0);
    ASSERT_GE(e.to, 0);
    ASSERT_LT(e.from, static_cast<int>(g.nodes.size()));
    ASSERT_LT(e.to, static_cast<int>(g.nodes.size()));
    ++degree[e.from];
    ++degree[e.to];
    const std::vector<Vec2>& pts = e.pixels.points;
    ASSERT_GE(pts.size(), 2u);
    ASSERT_EQ(e.pixels.thickness.size(), pts.size());
    EXPECT_TRUE(pts.front().isApprox(g.nodes[e.from].position));
    EXPECT_TRUE(pts.back().isApprox(g.nodes[e.to].position));
    // A junction cluster's pixels are 8-connected, so its centroid is at
    // most (num_pixels - 1) * sqrt(2) from any of them.
    auto node_reach = [&](int n) {
      return std::sqrt(2.0) * g.nodes[n].num_pixels + 1e-9;
    };
    for (size_t i = 1; i < pts.size(); ++i) {
      const double step = (pts[i] - pts[i - 1]).norm();
      double limit = std::sqrt(2.0) + 1e-9;
      if (pts.size() == 2) {
        limit = node_reach(e.from) + node_reach(e.to);
      } else if (i == 1) {
        limit = node_reach(e.from);
      } else if (i + 1 == pts.size()) {
        limit = node_reach(e.to);
      }
      EXPECT_LE(step, limit) << "step " << i << " of " << pts.size();
    }
  }
  for (size_t n = 0; n < g.nodes.size(); ++n) {
    EXPECT_EQ(g.nodes[n].degree, degree[n]) << "node " << n;
    // Degree 0 only for a blob of junction pixels with no branch.
    if (g.nodes[n].num_pixels == 1) {
      EXPECT_GE(g.nodes[n].degree, 1) << "node " << n;
    }
    EXPECT_GE(g.nodes[n].num_pixels, 1);
  }
}

std::vector<int> NodesOfDegree(const TopoGraph& g, int degree) {
  std::vector<int> out;
  for (size_t n = 0; n < g.nodes.size(); ++n) {
    if (g.nodes[n].degree == degree) out.push_back(static_cast<int>(n));
  }
  return out;
}

TEST(BuildGraphTest, EmptyAndIsolated) {
  cv::Mat skeleton = cv::Mat::zeros(20, 30, CV_8UC1);
  TopoGraph g = BuildGraph(skeleton, ConstantThickness(skeleton, 1));
  EXPECT_TRUE(g.nodes.empty());
  EXPECT_TRUE(g.edges.empty());
  skeleton.at<uint8_t>(5, 5) = 255;  // isolated: dropped
  g = BuildGraph(skeleton, ConstantThickness(skeleton, 1));
  EXPECT_TRUE(g.nodes.empty());
  EXPECT_TRUE(g.edges.empty());
  skeleton.at<uint8_t>(10, 20) = 255;  // two pixels: two ends, one edge
  skeleton.at<uint8_t>(11, 21) = 255;
  g = BuildGraph(skeleton, ConstantThickness(skeleton, 2));
  ASSERT_EQ(g.nodes.size(), 2u);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].pixels.points.size(), 2u);
  EXPECT_TRUE(g.nodes[0].position.isApprox(Vec2(20.5, 10.5)));
  ExpectConsistent(g, skeleton, ConstantThickness(skeleton, 2));
  EXPECT_TRUE(BuildGraph(cv::Mat(0, 0, CV_8UC1), cv::Mat(0, 0, CV_32FC1)).nodes.empty());
}

TEST(BuildGraphTest, StraightLineIsOneEdge) {
  const cv::Mat skeleton = Lines({60, 20}, {{{5, 10}, {50, 10}}});
  const cv::Mat thickness = ConstantThickness(skeleton, 3);
  const TopoGraph g = BuildGraph(skeleton, thickness);
  ASSERT_EQ(g.nodes.size(), 2u);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].pixels.points.size(), 46u);
  EXPECT_TRUE(g.edges[0].pixels.points.front().isApprox(Vec2(5.5, 10.5)));
  EXPECT_TRUE(g.edges[0].pixels.points.back().isApprox(Vec2(50.5, 10.5)));
  for (double t : g.edges[0].pixels.thickness) EXPECT_EQ(t, 3);
  ExpectConsistent(g, skeleton, thickness);
}

TEST(BuildGraphTest, PlusSignIsOneJunctionOfDegreeFour) {
  for (bool diagonal : {false, true}) {
    const cv::Mat skeleton =
        diagonal ? Lines({80, 80}, {{{10, 10}, {70, 70}}, {{10, 70}, {70, 10}}})
                 : Lines({80, 80}, {{{10, 40}, {70, 40}}, {{40, 10}, {40, 70}}});
    const cv::Mat thickness = ConstantThickness(skeleton, 1);
    const TopoGraph g = BuildGraph(skeleton, thickness);
    ExpectConsistent(g, skeleton, thickness);
    ASSERT_EQ(g.nodes.size(), 5u) << diagonal;
    ASSERT_EQ(g.edges.size(), 4u);
    const std::vector<int> junctions = NodesOfDegree(g, 4);
    ASSERT_EQ(junctions.size(), 1u);
    EXPECT_LT((g.nodes[junctions[0]].position - Vec2(40.5, 40.5)).norm(), 0.5);
    EXPECT_EQ(NodesOfDegree(g, 1).size(), 4u);
    for (const TopoGraph::Edge& e : g.edges) {
      EXPECT_TRUE(e.from == junctions[0] || e.to == junctions[0]);
      EXPECT_NE(e.from, e.to);
    }
  }
}

TEST(BuildGraphTest, TeeIsOneJunctionOfDegreeThree) {
  const cv::Mat skeleton = Lines({80, 80}, {{{10, 20}, {70, 20}}, {{40, 21}, {40, 70}}});
  const cv::Mat thickness = ConstantThickness(skeleton, 2);
  const TopoGraph g = BuildGraph(skeleton, thickness);
  ExpectConsistent(g, skeleton, thickness);
  ASSERT_EQ(NodesOfDegree(g, 3).size(), 1u);
  EXPECT_EQ(NodesOfDegree(g, 1).size(), 3u);
  EXPECT_EQ(g.nodes.size(), 4u);
  EXPECT_EQ(g.edges.size(), 3u);
  EXPECT_LT((g.nodes[NodesOfDegree(g, 3)[0]].position - Vec2(40.5, 20.5)).norm(), 1.0);
}

TEST(BuildGraphTest, ClosedLoopIsOneNodeAndOneLoopEdge) {
  // An octagon: 8-connected, every pixel with exactly two neighbours.
  const std::vector<cv::Point> v = {{30, 10}, {50, 10}, {70, 30}, {70, 50},
                                    {50, 70}, {30, 70}, {10, 50}, {10, 30}};
  std::vector<std::pair<cv::Point, cv::Point>> lines;
  for (size_t i = 0; i < v.size(); ++i) lines.push_back({v[i], v[(i + 1) % v.size()]});
  const cv::Mat skeleton = Lines({80, 80}, lines);
  const cv::Mat thickness = ConstantThickness(skeleton, 2);
  const TopoGraph g = BuildGraph(skeleton, thickness);
  ExpectConsistent(g, skeleton, thickness);
  ASSERT_EQ(g.nodes.size(), 1u);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].from, 0);
  EXPECT_EQ(g.edges[0].to, 0);
  EXPECT_EQ(g.nodes[0].degree, 2);
  EXPECT_EQ(static_cast<int>(g.edges[0].pixels.points.size()), cv::countNonZero(skeleton) + 1);
  // The node is the loop's first pixel in raster order.
  EXPECT_TRUE(g.nodes[0].position.isApprox(Vec2(30.5, 10.5)));
}

TEST(BuildGraphTest, LoopOnAStickIsASelfLoopAtTheJunction) {
  std::vector<std::pair<cv::Point, cv::Point>> lines = {
      {{40, 10}, {60, 30}}, {{60, 30}, {40, 50}}, {{40, 50}, {20, 30}},
      {{20, 30}, {39, 11}}, {{40, 51}, {40, 75}}};
  const cv::Mat skeleton = Lines({80, 80}, lines);
  const cv::Mat thickness = ConstantThickness(skeleton, 1);
  const TopoGraph g = BuildGraph(skeleton, thickness);
  ExpectConsistent(g, skeleton, thickness);
  ASSERT_EQ(g.edges.size(), 2u);
  const std::vector<int> junctions = NodesOfDegree(g, 3);
  ASSERT_EQ(junctions.size(), 1u);
  int loops = 0;
  for (const TopoGraph::Edge& e : g.edges) loops += e.from == e.to && e.from == junctions[0];
  EXPECT_EQ(loops, 1);
}

TEST(BuildGraphTest, ToleratesBlobsAndStaircases) {
  // A line through a 2x2 block, a staircase, and an end touching a
  // junction: each pixel accounted for once, no crash.
  cv::Mat skeleton = Lines({80, 60}, {{{5, 10}, {40, 10}}, {{42, 11}, {70, 11}}});
  skeleton(cv::Rect(40, 10, 2, 2)).setTo(255);
  for (int i = 0; i < 10; ++i) {
    skeleton.at<uint8_t>(30 + i, 10 + i) = 255;
    skeleton.at<uint8_t>(30 + i, 11 + i) = 255;
  }
  skeleton(cv::Rect(50, 40, 3, 3)).setTo(255);
  skeleton.at<uint8_t>(39, 53) = 255;
  const cv::Mat thickness = ConstantThickness(skeleton, 1.5);
  const TopoGraph g = BuildGraph(skeleton, thickness);
  ExpectConsistent(g, skeleton, thickness);
  int sum = 0;
  for (const TopoGraph::Node& n : g.nodes) sum += n.degree;
  EXPECT_EQ(sum, 2 * static_cast<int>(g.edges.size()));
}

// What ExtractSkeleton feeds in: drawn strokes, thinned.
TopoGraph GraphOfDrawing(const cv::Mat& page, Skeleton* skeleton) {
  StatusOr<Skeleton> s = ExtractSkeleton(page, SkeletonOptions());
  CHECK(s.ok()) << s.status().ToString();
  *skeleton = std::move(s).value();
  return BuildGraph(skeleton->skeleton, skeleton->thickness);
}

TEST(BuildGraphTest, DrawnPlusTeeAndCircle) {
  for (int width : {2, 5, 9}) {
    SCOPED_TRACE(width);
    Skeleton s;
    // A plus: four ends near the stroke ends; the crossing is one junction
    // of degree 4, or two of degree 3 joined by an edge shorter than the
    // line is thick (thinning may split a crossing).
    cv::Mat page(140, 140, CV_8UC1, cv::Scalar(255));
    DrawCurve(Bezier({Vec2(20, 70.5), Vec2(120, 70.5)}), width, cv::Scalar(0), &page);
    DrawCurve(Bezier({Vec2(70.5, 20), Vec2(70.5, 120)}), width, cv::Scalar(0), &page);
    TopoGraph g = GraphOfDrawing(page, &s);
    ExpectConsistent(g, s.skeleton, s.thickness);
    ASSERT_EQ(NodesOfDegree(g, 1).size(), 4u);
    for (int n : NodesOfDegree(g, 1)) {
      const Vec2 p = g.nodes[n].position - Vec2(70.5, 70.5);
      EXPECT_NEAR(std::max(std::abs(p.x()), std::abs(p.y())), 50, width / 2.0 + 2);
      EXPECT_LT(std::min(std::abs(p.x()), std::abs(p.y())), 1.0);
    }
    const std::vector<int> four = NodesOfDegree(g, 4), three = NodesOfDegree(g, 3);
    if (four.size() == 1) {
      EXPECT_TRUE(three.empty());
      EXPECT_EQ(g.edges.size(), 4u);
      EXPECT_LT((g.nodes[four[0]].position - Vec2(70.5, 70.5)).norm(), 1.5);
    } else {
      ASSERT_EQ(three.size(), 2u);
      ASSERT_EQ(g.edges.size(), 5u);
      int links = 0;
      for (const TopoGraph::Edge& e : g.edges) {
        if ((e.from == three[0] && e.to == three[1]) || (e.from == three[1] && e.to == three[0])) {
          ++links;
          EXPECT_LT((g.nodes[e.from].position - g.nodes[e.to].position).norm(), width + 2.0);
        }
      }
      EXPECT_EQ(links, 1);
    }
    EXPECT_EQ(g.nodes.size(), 4 + four.size() + three.size());

    // A T: one junction of degree 3 where the stem meets the bar.
    page.setTo(255);
    DrawCurve(Bezier({Vec2(20, 40.5), Vec2(120, 40.5)}), width, cv::Scalar(0), &page);
    DrawCurve(Bezier({Vec2(70.5, 40.5), Vec2(70.5, 120)}), width, cv::Scalar(0), &page);
    g = GraphOfDrawing(page, &s);
    ExpectConsistent(g, s.skeleton, s.thickness);
    ASSERT_EQ(NodesOfDegree(g, 3).size(), 1u);
    EXPECT_EQ(NodesOfDegree(g, 1).size(), 3u);
    EXPECT_EQ(g.nodes.size(), 4u);
    EXPECT_EQ(g.edges.size(), 3u);
    EXPECT_LT((g.nodes[NodesOfDegree(g, 3)[0]].position - Vec2(70.5, 40.5)).norm(), 2.0);

    // A circle: one node, one loop edge.
    page.setTo(255);
    const Vec2 c(70.2, 69.9);
    const double r = 45, k = 0.5522847498 * r;
    for (const Bezier& arc :
         {Bezier({c + Vec2(r, 0), c + Vec2(r, k), c + Vec2(k, r), c + Vec2(0, r)}),
          Bezier({c + Vec2(0, r), c + Vec2(-k, r), c + Vec2(-r, k), c + Vec2(-r, 0)}),
          Bezier({c + Vec2(-r, 0), c + Vec2(-r, -k), c + Vec2(-k, -r), c + Vec2(0, -r)}),
          Bezier({c + Vec2(0, -r), c + Vec2(k, -r), c + Vec2(r, -k), c + Vec2(r, 0)})}) {
      DrawCurve(arc, width, cv::Scalar(0), &page);
    }
    g = GraphOfDrawing(page, &s);
    ExpectConsistent(g, s.skeleton, s.thickness);
    ASSERT_EQ(g.nodes.size(), 1u);
    ASSERT_EQ(g.edges.size(), 1u);
    EXPECT_EQ(g.edges[0].from, g.edges[0].to);
    EXPECT_EQ(g.nodes[0].degree, 2);
  }
}

TEST(BuildGraphTest, GeneratedDrawingsAreConsistent) {
  for (double thickness : {2.0, 8.0}) {
    for (int strokes : {1, 3}) {
      for (uint64_t seed : {1, 5}) {  // 5 once made a one-pixel hole
        SCOPED_TRACE(::testing::Message() << "thickness " << thickness << " strokes "
                                          << strokes << " seed " << seed);
        parsimony::testing::DrawingOptions o;
        o.thickness = thickness;
        o.strokes_per_curve = strokes;
        o.seed = seed;
        const parsimony::testing::Drawing d = parsimony::testing::GenerateDrawing(o);
        Skeleton s;
        const TopoGraph g = GraphOfDrawing(d.image, &s);
        ExpectConsistent(g, s.skeleton, s.thickness);
        // ExtractSkeleton leaves no blobs: a node of degree 2 is a closed
        // curve's node, never a junction cluster in the middle of a line.
        for (size_t n = 0; n < g.nodes.size(); ++n) {
          if (g.nodes[n].degree != 2) continue;
          bool loop_node = false;
          for (const TopoGraph::Edge& e : g.edges) {
            loop_node |= e.from == static_cast<int>(n) && e.to == static_cast<int>(n);
          }
          EXPECT_TRUE(loop_node) << "degree-2 node at " << g.nodes[n].position.transpose();
        }
        // Same pixels, same graph.
        const TopoGraph again = BuildGraph(s.skeleton, s.thickness);
        ASSERT_EQ(again.edges.size(), g.edges.size());
        for (size_t i = 0; i < g.edges.size(); ++i) {
          EXPECT_EQ(again.edges[i].from, g.edges[i].from);
          EXPECT_EQ(again.edges[i].pixels.points, g.edges[i].pixels.points);
        }
      }
    }
  }
}

}  // namespace
}  // namespace parsimony::models::sketch
