// Geometry that results are made of, independent of any file format.
//
// Conventions (engine/README.md): pixel x right, y down; the centre of pixel
// (i, j) is at (i + 0.5, j + 0.5); lengths are in pixels.
#ifndef PARSIMONY_ENGINE_GEOMETRY_H_
#define PARSIMONY_ENGINE_GEOMETRY_H_

#include <array>
#include <vector>

#include <Eigen/Core>

namespace parsimony {

using Vec2 = Eigen::Vector2d;

// A Bézier curve of degree 1 (segment), 2 (quadratic) or 3 (cubic), given by
// its degree + 1 control points.
class Bezier {
 public:
  Bezier() = default;
  explicit Bezier(std::vector<Vec2> control_points);

  int degree() const { return static_cast<int>(points_.size()) - 1; }
  const std::vector<Vec2>& control_points() const { return points_; }
  std::vector<Vec2>& mutable_control_points() { return points_; }
  const Vec2& front() const { return points_.front(); }
  const Vec2& back() const { return points_.back(); }

  // Point at parameter t in [0, 1] (de Casteljau, stable for any degree).
  Vec2 Eval(double t) const;
  // First derivative with respect to t.
  Vec2 Derivative(double t) const;
  // Same curve as a cubic (degree elevation is exact).
  Bezier ToCubic() const;
  // Length by adaptive-free uniform sampling with `samples` chords.
  double Length(int samples = 64) const;
  // Points at `n` + 1 uniformly spaced parameters, ends included.
  std::vector<Vec2> Sample(int n) const;

 private:
  std::vector<Vec2> points_;
};

// A path of Bézier pieces joined end to start; closed when the last piece
// ends where the first begins and `closed` is set.
struct BezierPath {
  std::vector<Bezier> pieces;
  bool closed = false;
};

struct Polyline {
  std::vector<Vec2> points;
  bool closed = false;
};

// sRGB colour components (8-bit value / 255) in [0, 1] and opacity in [0, 1];
// blending is done on these values, as SVG renderers do.
struct Rgba {
  double r = 0, g = 0, b = 0, a = 1;
};

// A 2-stop linear gradient: colour `from` at point `p0`, `to` at `p1`, linear
// in between along p1 - p0 and constant beyond (SVG's "pad" spread).
struct LinearGradient {
  Vec2 p0 = Vec2::Zero();
  Vec2 p1 = Vec2(1, 0);
  Rgba from;
  Rgba to;

  // Colour at point p.
  Rgba At(const Vec2& p) const;
};

// A layer of a clipart: a region (outline paths, even-odd) filled with a
// gradient.
struct Layer {
  std::vector<BezierPath> outline;
  LinearGradient fill;
};

// Source-over compositing of `top` on `bottom` (non-premultiplied in and out).
Rgba Over(const Rgba& top, const Rgba& bottom);

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_GEOMETRY_H_
