#include "engine/geometry.h"

#include <algorithm>
#include <utility>

#include <glog/logging.h>

namespace parsimony {

Bezier::Bezier(std::vector<Vec2> control_points)
    : points_(std::move(control_points)) {
  CHECK(points_.size() >= 2 && points_.size() <= 4)
      << "a Bézier curve has degree 1 to 3, got " << points_.size()
      << " control points";
}

Vec2 Bezier::Eval(double t) const {
  std::array<Vec2, 4> q;
  const int n = static_cast<int>(points_.size());
  for (int i = 0; i < n; ++i) q[i] = points_[i];
  for (int level = n - 1; level > 0; --level) {
    for (int i = 0; i < level; ++i) q[i] = (1 - t) * q[i] + t * q[i + 1];
  }
  return q[0];
}

Vec2 Bezier::Derivative(double t) const {
  const int d = degree();
  std::array<Vec2, 3> q;
  for (int i = 0; i < d; ++i) q[i] = d * (points_[i + 1] - points_[i]);
  for (int level = d - 1; level > 0; --level) {
    for (int i = 0; i < level; ++i) q[i] = (1 - t) * q[i] + t * q[i + 1];
  }
  return q[0];
}

Bezier Bezier::ToCubic() const {
  const auto& p = points_;
  switch (degree()) {
    case 1:
      return Bezier({p[0], (2 * p[0] + p[1]) / 3, (p[0] + 2 * p[1]) / 3, p[1]});
    case 2:
      return Bezier({p[0], (p[0] + 2 * p[1]) / 3, (2 * p[1] + p[2]) / 3, p[2]});
    default:
      return *this;
  }
}

double Bezier::Length(int samples) const {
  double length = 0;
  Vec2 prev = Eval(0);
  for (int i = 1; i <= samples; ++i) {
    const Vec2 cur = Eval(static_cast<double>(i) / samples);
    length += (cur - prev).norm();
    prev = cur;
  }
  return length;
}

std::vector<Vec2> Bezier::Sample(int n) const {
  std::vector<Vec2> out;
  out.reserve(n + 1);
  for (int i = 0; i <= n; ++i) out.push_back(Eval(static_cast<double>(i) / n));
  return out;
}

Rgba LinearGradient::At(const Vec2& p) const {
  const Vec2 axis = p1 - p0;
  const double len2 = axis.squaredNorm();
  double t = len2 > 0 ? (p - p0).dot(axis) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return {from.r + t * (to.r - from.r), from.g + t * (to.g - from.g),
          from.b + t * (to.b - from.b), from.a + t * (to.a - from.a)};
}

Rgba Over(const Rgba& top, const Rgba& bottom) {
  const double a = top.a + bottom.a * (1 - top.a);
  if (a <= 0) return {0, 0, 0, 0};
  auto mix = [&](double t, double b) {
    return (t * top.a + b * bottom.a * (1 - top.a)) / a;
  };
  return {mix(top.r, bottom.r), mix(top.g, bottom.g), mix(top.b, bottom.b), a};
}

}  // namespace parsimony
