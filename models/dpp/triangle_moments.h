// Triangle moments as the compression model uses them: barycentric
// coordinates as affine functions of the pixel centre, their cross moments
// over a triangle's pixels, and the squared error of a linearly interpolated
// triangle, all from ImageStats' per-triangle sums. Internal to models/dpp
// (compression*.cc).
#ifndef PARSIMONY_MODELS_DPP_TRIANGLE_MOMENTS_H_
#define PARSIMONY_MODELS_DPP_TRIANGLE_MOMENTS_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "engine/geometry.h"
#include "models/dpp/cgal_types.h"
#include "models/dpp/image_stats.h"

namespace parsimony::models::dpp::internal {

// Barycentric coordinates as affine functions: λ_k(x, y) = a[k] + b[k] x + c[k] y.
struct Affine {
  double a[3], b[3], c[3];
  bool valid = false;
};

inline Affine Barycentric(const Point& p0, const Point& p1, const Point& p2) {
  Affine f;
  const double x0 = p0.x(), y0 = p0.y(), x1 = p1.x(), y1 = p1.y(), x2 = p2.x(), y2 = p2.y();
  const double d = x0 * (y1 - y2) + x1 * (y2 - y0) + x2 * (y0 - y1);
  if (std::fabs(d) < 1e-12) return f;
  f.a[0] = (x1 * y2 - x2 * y1) / d;
  f.b[0] = (y1 - y2) / d;
  f.c[0] = (x2 - x1) / d;
  f.a[1] = (x2 * y0 - x0 * y2) / d;
  f.b[1] = (y2 - y0) / d;
  f.c[1] = (x0 - x2) / d;
  f.a[2] = (x0 * y1 - x1 * y0) / d;
  f.b[2] = (y0 - y1) / d;
  f.c[2] = (x1 - x0) / d;
  f.valid = true;
  return f;
}

// Σ λ_k λ_l over the pixels with sums `s`.
inline double Cross(const Affine& f, const PixelSums& s, int k, int l) {
  return f.a[k] * f.a[l] * s.count + (f.a[k] * f.b[l] + f.a[l] * f.b[k]) * s.sum_px +
         (f.a[k] * f.c[l] + f.a[l] * f.c[k]) * s.sum_py + f.b[k] * f.b[l] * s.sum_pxx +
         (f.b[k] * f.c[l] + f.b[l] * f.c[k]) * s.sum_pxy + f.c[k] * f.c[l] * s.sum_pyy;
}

// Σ λ_k I_ch.
inline double Data(const Affine& f, const PixelSums& s, int k, int ch) {
  return f.a[k] * s.sum[ch] + f.b[k] * s.sum_x[ch] + f.c[k] * s.sum_y[ch];
}


static_assert(kMaxChannels == 3, "FaceMoments (cgal_types.h) holds three channels");

// The moments of triangle p over the image.
inline FaceMoments MomentsOf(const ImageStats& stats, int channels,
                             const std::array<Point, 3>& p) {
  FaceMoments m;
  const Affine bary = Barycentric(p[0], p[1], p[2]);
  if (!bary.valid) return m;
  const PixelSums s = stats.Triangle(Vec2(p[0].x(), p[0].y()), Vec2(p[1].x(), p[1].y()),
                                     Vec2(p[2].x(), p[2].y()));
  if (s.count == 0) return m;
  m.empty = false;
  for (int k = 0; k < 3; ++k) {
    for (int l = k; l < 3; ++l) m.cross[k][l] = m.cross[l][k] = Cross(bary, s, k, l);
    for (int ch = 0; ch < channels; ++ch) m.data[k][ch] = Data(bary, s, k, ch);
  }
  for (int ch = 0; ch < channels; ++ch) m.sum_sq[ch] = s.sum_sq[ch];
  return m;
}

// Σ over a triangle's pixels of the squared error of vertex colours c.
inline double ErrorOf(const FaceMoments& m, int channels,
                      const std::array<const std::array<double, 3>*, 3>& c) {
  if (m.empty) return 0;
  double e = 0;
  for (int ch = 0; ch < channels; ++ch) {
    double v = m.sum_sq[ch];
    for (int k = 0; k < 3; ++k) {
      const double ck = (*c[k])[ch];
      v -= 2 * ck * m.data[k][ch];
      for (int l = 0; l < 3; ++l) v += ck * (*c[l])[ch] * m.cross[k][l];
    }
    e += v;
  }
  return std::max(0.0, e);
}

// Σ over the pixels of triangle p with vertex colours c of the squared
// error, from the image's moments.
inline double TriangleError(const ImageStats& stats, int channels, const std::array<Point, 3>& p,
                            const std::array<const std::array<double, 3>*, 3>& c) {
  return ErrorOf(MomentsOf(stats, channels, p), channels, c);
}

// Calls fn(x, y, l) for every pixel (x, y) of a width x height raster whose
// centre lies in triangle p (l: its barycentric coordinates there). A centre
// on an edge shared by two triangles is visited by both (the renderers write
// it twice with the same value: linear interpolation is continuous there).
template <typename Fn>
void ForEachPixelCentre(const Point& p0, const Point& p1, const Point& p2, int width, int height,
                        Fn&& fn) {
  const Affine bary = Barycentric(p0, p1, p2);
  if (!bary.valid) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.x(), p1.x(), p2.x()}))));
  const int x1 =
      std::min(width - 1, static_cast<int>(std::ceil(std::max({p0.x(), p1.x(), p2.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.y(), p1.y(), p2.y()}))));
  const int y1 =
      std::min(height - 1, static_cast<int>(std::ceil(std::max({p0.y(), p1.y(), p2.y()}))));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5, py = y + 0.5;
      double l[3];
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        l[k] = bary.a[k] + bary.b[k] * px + bary.c[k] * py;
        inside = inside && l[k] >= -1e-9;
      }
      if (inside) fn(x, y, l);
    }
  }
}

// Even-odd rule; `polygon` closed implicitly.
inline bool PointInPolygon(const std::vector<Vec2>& polygon, const Vec2& p) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}


}  // namespace parsimony::models::dpp::internal

#endif  // PARSIMONY_MODELS_DPP_TRIANGLE_MOMENTS_H_
