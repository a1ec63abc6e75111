#include "engine/geometry.h"

#include <gtest/gtest.h>

namespace parsimony {
namespace {

TEST(BezierTest, EndsAndMidpointOfCubic) {
  const Bezier b({Vec2(0, 0), Vec2(0, 1), Vec2(1, 1), Vec2(1, 0)});
  EXPECT_TRUE(b.Eval(0).isApprox(Vec2(0, 0)));
  EXPECT_TRUE(b.Eval(1).isApprox(Vec2(1, 0)));
  EXPECT_TRUE(b.Eval(0.5).isApprox(Vec2(0.5, 0.75)));
  EXPECT_TRUE(b.Derivative(0).isApprox(Vec2(0, 3)));
}

TEST(BezierTest, DegreeElevationKeepsTheCurve) {
  const Bezier q({Vec2(0, 0), Vec2(2, 4), Vec2(4, 0)});
  const Bezier c = q.ToCubic();
  ASSERT_EQ(c.degree(), 3);
  for (double t = 0; t <= 1; t += 0.125) {
    EXPECT_LT((q.Eval(t) - c.Eval(t)).norm(), 1e-12);
  }
  const Bezier line({Vec2(0, 0), Vec2(3, 4)});
  EXPECT_NEAR(line.Length(), 5.0, 1e-12);
  EXPECT_NEAR(line.ToCubic().Length(), 5.0, 1e-9);
}

TEST(GradientTest, PadsBeyondTheEndsAndComposites) {
  LinearGradient g;
  g.p0 = Vec2(10, 0);
  g.p1 = Vec2(20, 0);
  g.from = {1, 0, 0, 1};
  g.to = {0, 0, 1, 0.5};
  EXPECT_DOUBLE_EQ(g.At(Vec2(0, 5)).r, 1.0);
  EXPECT_DOUBLE_EQ(g.At(Vec2(15, 5)).a, 0.75);
  EXPECT_DOUBLE_EQ(g.At(Vec2(30, 5)).b, 1.0);
  const Rgba over = Over({0, 0, 1, 0.5}, {1, 1, 1, 1});
  EXPECT_DOUBLE_EQ(over.r, 0.5);
  EXPECT_DOUBLE_EQ(over.b, 1.0);
  EXPECT_DOUBLE_EQ(over.a, 1.0);
}

}  // namespace
}  // namespace parsimony
