#include "models/sketch/fit.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/models/sketch/graph_builder.h"

namespace parsimony::models::sketch {
namespace {

using testing::ChainOf;
using testing::GraphBuilder;

double MaxControlDistance(const Bezier& a, const Bezier& b) {
  double d = 0;
  for (int i = 0; i <= a.degree(); ++i) {
    d = std::max(d, (a.control_points()[i] - b.control_points()[i]).norm());
  }
  return d;
}

TEST(FitTest, CubicSamplesAreFitClosely) {
  const Bezier truth({Vec2(10, 10), Vec2(40, 80), Vec2(90, -20), Vec2(120, 50)});
  const PixelChain chain = ChainOf(truth);
  std::vector<double> w(chain.points.size(), 1.0);
  double sse = 0;
  const Bezier fit = FitPoints(chain.points, w, ChordLengthParameters(chain.points), 3, nullptr,
                               nullptr, &sse);
  // Chord-length parameters are only an approximation of the curve's own.
  EXPECT_LT(std::sqrt(sse / w.size()), 1.5);
  std::vector<double> t = ChordLengthParameters(chain.points);
  Bezier refit = fit;
  for (int i = 0; i < 30; ++i) {
    Reparametrize(refit, chain.points, &t);
    refit = FitPoints(chain.points, w, t, 3, nullptr, nullptr, &sse);
  }
  EXPECT_LT(std::sqrt(sse / w.size()), 0.2);  // reparametrization recovers it
  EXPECT_LT(MaxControlDistance(refit, truth), 3.0);
}

TEST(FitTest, MomentsGiveTheDirectFitOfAConcatenation) {
  // Three edges along one curve, the middle one stored reversed.
  const Bezier truth({Vec2(0, 0), Vec2(30, 60), Vec2(70, -40), Vec2(100, 20)});
  GraphBuilder b;
  const Vec2 p1 = truth.Eval(0.3), p2 = truth.Eval(0.7);
  const int n0 = b.Node(truth.Eval(0)), n1 = b.Node(p1), n2 = b.Node(p2), n3 = b.Node(truth.Eval(1));
  auto piece = [&](double lo, double hi) {
    std::vector<Vec2> pts;
    for (int i = 0; i <= 200; ++i) pts.push_back(truth.Eval(lo + (hi - lo) * i / 200.0));
    return pts;
  };
  auto add = [&](int from, int to, std::vector<Vec2> pts) {
    TopoGraph::Edge e;
    e.from = from;
    e.to = to;
    e.pixels.points = pts;
    e.pixels.thickness.assign(pts.size(), 2.0);
    b.graph().edges.push_back(e);
  };
  add(n0, n1, piece(0, 0.3));
  std::vector<Vec2> mid = piece(0.3, 0.7);
  std::reverse(mid.begin(), mid.end());
  add(n2, n1, mid);
  add(n2, n3, piece(0.7, 1));
  std::vector<EdgeMoments> moments;
  for (const auto& e : b.graph().edges) moments.push_back(ComputeMoments(e.pixels, 4.0));
  const std::vector<OrientedEdge> h = {{0, false}, {1, true}, {2, false}};

  // The direct fit on the concatenated pixels with per-edge chord lengths.
  std::vector<Vec2> pts;
  std::vector<double> w, t;
  double offset = 0, total = 0;
  for (const auto& m : moments) total += m.length_px;
  for (const auto& oe : h) {
    std::vector<Vec2> p = b.graph().edges[oe.edge].pixels.points;
    if (oe.reversed) std::reverse(p.begin(), p.end());
    std::vector<double> s = ChordLengthParameters(p);
    for (size_t i = 0; i < p.size(); ++i) {
      pts.push_back(p[i]);
      w.push_back(PixelWeight(2.0, 4.0));
      t.push_back((offset + s[i] * moments[oe.edge].length_px) / total);
    }
    offset += moments[oe.edge].length_px;
  }
  for (int degree = 1; degree <= 3; ++degree) {
    double sse_direct = 0;
    const Bezier direct = FitPoints(pts, w, t, degree, nullptr, nullptr, &sse_direct);
    const ChainFit fast = FitFromMoments(h, moments, degree);
    EXPECT_LT(MaxControlDistance(direct, fast.curve), 1e-5) << "degree " << degree;
    EXPECT_NEAR(fast.sse, sse_direct, 1e-6 * std::max(1.0, sse_direct));
    std::array<double, 4> mse;
    FitErrorsAllDegrees(h, moments, &mse);
    EXPECT_NEAR(mse[degree], fast.Mse(), 1e-9 * std::max(1.0, fast.Mse()));
  }
}

TEST(FitTest, ErrorFallsWithDegreeAndIsZeroForALine) {
  const PixelChain line = ChainOf(Bezier({Vec2(0, 0), Vec2(100, 30)}));
  const PixelChain arc = ChainOf(Bezier({Vec2(0, 0), Vec2(50, 80), Vec2(100, 0)}));
  std::vector<EdgeMoments> m = {ComputeMoments(line, 1), ComputeMoments(arc, 1)};
  std::array<double, 4> e;
  FitErrorsAllDegrees({{0, false}}, m, &e);
  EXPECT_LT(e[1], 1e-9);
  FitErrorsAllDegrees({{1, false}}, m, &e);
  EXPECT_GT(e[1], 50.0);
  EXPECT_LT(e[2], e[1] / 10);
  EXPECT_LE(e[3], e[2] + 1e-9);
}

TEST(FitTest, SplittingFindsTheCorner) {
  // An L: 60 px right, then 60 px down; one cubic cannot follow it.
  GraphBuilder b;
  const int a = b.Node(Vec2(10, 10)), c = b.Node(Vec2(70, 70));
  TopoGraph::Edge e;
  e.from = a;
  e.to = c;
  for (int i = 0; i <= 60; ++i) e.pixels.points.emplace_back(10 + i, 10);
  for (int i = 1; i <= 60; ++i) e.pixels.points.emplace_back(70, 10 + i);
  e.pixels.thickness.assign(e.pixels.points.size(), 1.0);
  b.graph().edges.push_back(e);
  const int splits = SplitEdges(SplitOptions(), 1.0, &b.graph());
  EXPECT_GE(splits, 1);
  bool corner = false;
  for (const auto& n : b.graph().nodes) corner = corner || (n.position - Vec2(70, 10)).norm() < 3;
  EXPECT_TRUE(corner);
  // A smooth cubic edge is not split.
  GraphBuilder smooth;
  const Bezier s({Vec2(0, 0), Vec2(30, 60), Vec2(70, -40), Vec2(100, 20)});
  smooth.Edge(smooth.Node(s.front()), smooth.Node(s.back()), s);
  EXPECT_EQ(SplitEdges(SplitOptions(), 1.0, &smooth.graph()), 0);
}

}  // namespace
}  // namespace parsimony::models::sketch
