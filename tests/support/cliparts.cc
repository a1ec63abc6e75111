#include "tests/support/cliparts.h"

#include <algorithm>
#include <cmath>

#include "engine/rng.h"

namespace parsimony::testing {
namespace {

struct Shape {
  enum Kind { kCanvas, kEllipse, kPolygon, kBand } kind = kCanvas;
  Vec2 centre = Vec2::Zero();
  double rx = 0, ry = 0, angle = 0, half_width = 0;
  std::vector<Vec2> polygon;  // convex, counter-clockwise

  bool Inside(const Vec2& p) const {
    switch (kind) {
      case kCanvas:
        return true;
      case kEllipse: {
        const Vec2 d = p - centre;
        const double u = std::cos(angle) * d.x() + std::sin(angle) * d.y();
        const double v = -std::sin(angle) * d.x() + std::cos(angle) * d.y();
        return (u * u) / (rx * rx) + (v * v) / (ry * ry) <= 1;
      }
      case kPolygon: {
        for (size_t i = 0; i < polygon.size(); ++i) {
          const Vec2& a = polygon[i];
          const Vec2& b = polygon[(i + 1) % polygon.size()];
          if ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x() < 0) return false;
        }
        return true;
      }
      case kBand: {
        const Vec2 n(-std::sin(angle), std::cos(angle));
        return std::abs(n.dot(p - centre)) <= half_width;
      }
    }
    return false;
  }
};

Rgba RandomColor(Rng& rng) {
  return {rng.Uniform(0.05, 0.95), rng.Uniform(0.05, 0.95), rng.Uniform(0.05, 0.95), 1};
}

double Distance(const Rgba& a, const Rgba& b) {
  return std::sqrt((a.r - b.r) * (a.r - b.r) + (a.g - b.g) * (a.g - b.g) + (a.b - b.b) * (a.b - b.b));
}

// A gradient across `extent` px around `centre` in a random direction, from
// `base` to a shade of it.
LinearGradient RandomGradient(Rng& rng, const Vec2& centre, double extent, const Rgba& base) {
  const double dir = rng.Uniform(0, 2 * M_PI);
  const Vec2 o(std::cos(dir), std::sin(dir));
  LinearGradient g;
  g.p0 = centre - 0.5 * extent * o;
  g.p1 = centre + 0.5 * extent * o;
  const double shade = rng.Uniform(-0.3, 0.3);
  g.from = base;
  g.to = {std::clamp(base.r + shade, 0.0, 1.0), std::clamp(base.g + shade, 0.0, 1.0),
          std::clamp(base.b + shade * rng.Uniform(0.5, 1.5), 0.0, 1.0), base.a};
  return g;
}

Shape RandomShape(Rng& rng, int size, bool band_allowed) {
  Shape s;
  const double r = rng.Uniform(0.15, 0.3) * size;
  s.centre = Vec2(rng.Uniform(0.25, 0.75) * size, rng.Uniform(0.25, 0.75) * size);
  const int kind = static_cast<int>(rng.UniformInt(static_cast<uint64_t>(band_allowed ? 3 : 2)));
  if (kind == 0) {
    s.kind = Shape::kEllipse;
    s.rx = r;
    s.ry = r * rng.Uniform(0.5, 1.0);
    s.angle = rng.Uniform(0, M_PI);
  } else if (kind == 1) {
    s.kind = Shape::kPolygon;
    const int k = 3 + static_cast<int>(rng.UniformInt(uint64_t{4}));
    std::vector<double> angles;
    for (int i = 0; i < k; ++i) angles.push_back(rng.Uniform(0, 2 * M_PI));
    std::sort(angles.begin(), angles.end());
    for (double a : angles) {
      s.polygon.push_back(s.centre + r * rng.Uniform(0.8, 1.1) * Vec2(std::cos(a), std::sin(a)));
    }
  } else {
    s.kind = Shape::kBand;
    s.angle = rng.Uniform(0, M_PI);
    s.half_width = rng.Uniform(0.06, 0.12) * size;
  }
  return s;
}

// Colour of the layers at p, bottom first (eq. 5.1).
Rgba ColorAt(const std::vector<Shape>& shapes, const std::vector<TrueLayer>& layers, const Vec2& p) {
  Rgba out{1, 1, 1, 1};
  for (size_t i = 0; i < shapes.size(); ++i) {
    if (!shapes[i].Inside(p)) continue;
    Rgba c = layers[i].fill.At(p);
    if (layers[i].opaque) c.a = 1;
    out = Over(c, out);
  }
  return out;
}

// Whether every layer shows enough of itself: opaque ones where nothing
// opaque covers them, semi-transparent ones over at least two different
// opaque layers (which is what makes their opacity recoverable).
bool Visible(const std::vector<Shape>& shapes, const std::vector<TrueLayer>& layers, int size) {
  const int n = static_cast<int>(shapes.size());
  std::vector<int64_t> shown(n, 0);
  std::vector<std::vector<int64_t>> over(n, std::vector<int64_t>(n, 0));
  for (int y = 0; y < size; y += 2) {
    for (int x = 0; x < size; x += 2) {
      const Vec2 p(x + 0.5, y + 0.5);
      int base = 0;
      for (int i = 0; i < n; ++i) {
        if (layers[i].opaque && shapes[i].Inside(p)) base = i;
      }
      ++shown[base];
      for (int i = base + 1; i < n; ++i) {
        if (!layers[i].opaque && shapes[i].Inside(p)) {
          ++shown[i];
          ++over[i][base];
        }
      }
    }
  }
  const int64_t total = int64_t{size / 2} * (size / 2);
  for (int i = 0; i < n; ++i) {
    if (shown[i] < 0.015 * total) return false;
    if (layers[i].opaque) continue;
    int bases = 0;
    for (int b = 0; b < n; ++b) bases += over[i][b] >= 0.006 * total;
    if (bases < 2) return false;
  }
  return true;
}

}  // namespace

Clipart MakeClipart(const ClipartSpec& spec, uint64_t seed) {
  Rng rng(StreamKey{seed, 0, 0, 0, 0x434c4950});  // "CLIP"
  const int size = spec.size_px;
  std::vector<Shape> shapes;
  std::vector<TrueLayer> layers;
  for (int attempt = 0; attempt < 1000; ++attempt) {
    shapes.assign(1, Shape{});
    layers.assign(1, TrueLayer{});
    const Vec2 middle(size / 2.0, size / 2.0);
    layers[0].fill = RandomGradient(rng, middle, size * rng.Uniform(1.5, 2.5), RandomColor(rng));
    std::vector<Rgba> used = {layers[0].fill.from};
    for (int k = 0; k < spec.opaque_shapes; ++k) {
      Shape s = RandomShape(rng, size, false);
      Rgba base = RandomColor(rng);
      for (int tries = 0; tries < 50; ++tries) {
        bool far = true;
        for (const Rgba& u : used) far = far && Distance(u, base) > 0.35;
        if (far) break;
        base = RandomColor(rng);
      }
      used.push_back(base);
      TrueLayer l;
      // Wider than the shape, so that the gradient is linear all over it.
      l.fill = RandomGradient(rng, s.centre, size * rng.Uniform(0.8, 1.4), base);
      shapes.push_back(s);
      layers.push_back(l);
    }
    for (int k = 0; k < spec.transparent_shapes; ++k) {
      Shape s = RandomShape(rng, size, true);
      // Highlights and shadows: light or dark, sometimes tinted.
      const double v = rng.Bernoulli(0.5) ? rng.Uniform(0.85, 1.0) : rng.Uniform(0.0, 0.15);
      Rgba c{v, v, v, rng.Uniform(0.35, 0.7)};
      if (rng.Bernoulli(0.3)) c = {rng.Uniform(0, 1), rng.Uniform(0, 1), rng.Uniform(0, 1), c.a};
      TrueLayer l;
      l.opaque = false;
      // The opacity ramp spans the whole shape (a band crosses the image):
      // beyond its ends SVG pads, which no linear layer reproduces, and the
      // truth would not be in the model's class.
      const double reach = s.kind == Shape::kBand ? 0.75 : 0.35;
      l.fill.p0 = s.centre - Vec2(size * reach, 0);
      l.fill.p1 = s.centre + Vec2(size * reach, 0);
      l.fill.from = l.fill.to = c;
      if (rng.Bernoulli(0.5)) l.fill.to.a = std::clamp(c.a + rng.Uniform(-0.15, 0.15), 0.2, 0.8);
      shapes.push_back(s);
      layers.push_back(l);
    }
    if (Visible(shapes, layers, size)) break;
  }

  Clipart out;
  out.image = cv::Mat(size, size, CV_8UC3);
  for (TrueLayer& l : layers) l.mask = cv::Mat(size, size, CV_8U, cv::Scalar(0));
  std::vector<double> alpha_sum(layers.size(), 0);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      double r = 0, g = 0, b = 0;
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          const Rgba c = ColorAt(shapes, layers, Vec2(x + (sx + 0.5) / 4, y + (sy + 0.5) / 4));
          r += c.r;
          g += c.g;
          b += c.b;
        }
      }
      out.image.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * b / 16),
                                                cv::saturate_cast<uint8_t>(255 * g / 16),
                                                cv::saturate_cast<uint8_t>(255 * r / 16));
      const Vec2 centre(x + 0.5, y + 0.5);
      for (size_t i = 0; i < layers.size(); ++i) {
        if (!shapes[i].Inside(centre)) continue;
        layers[i].mask.at<uint8_t>(y, x) = 255;
        alpha_sum[i] += layers[i].opaque ? 1.0 : layers[i].fill.At(centre).a;
      }
    }
  }
  for (size_t i = 0; i < layers.size(); ++i) {
    const int n = cv::countNonZero(layers[i].mask);
    layers[i].mean_opacity = n > 0 ? alpha_sum[i] / n : 1;
  }
  out.layers = std::move(layers);
  return out;
}

}  // namespace parsimony::testing
