#include "tests/support/networks.h"

#include <algorithm>
#include <cmath>
#include <deque>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::testing {
namespace {

// Stream purposes: the noise has a stream of its own, so that changing
// noise_sigma leaves the geometry and colours as they were.
constexpr uint64_t kVesselGeometry = 0x56455353454c47;  // "VESSELG"
constexpr uint64_t kVesselNoise = 0x56455353454c4e;     // "VESSELN"
constexpr uint64_t kTileGeometry = 0x54494c4547;        // "TILEG"
constexpr uint64_t kTileNoise = 0x54494c454e;           // "TILEN"
constexpr uint64_t kSceneGeometry = 0x5343454e4547;     // "SCENEG"
constexpr uint64_t kSceneNoise = 0x5343454e454e;        // "SCENEN"

double SquaredDistanceToSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).squaredNorm();
}

// Rasters are computed here rather than drawn with cv::polylines or
// cv::fillPoly, whose thick strokes come out 1-2 px wider than asked and whose
// edges are biased by half a sample: the truth must match the pixels.

// Calls f(x, y, d) for every pixel whose centre lies within `reach` px of a
// segment of `points`, d being that distance (once per segment: a pixel near
// several segments is visited several times).
template <typename F>
void ForPixelsNear(const std::vector<Vec2>& points, double reach, cv::Size size, F&& f) {
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const Vec2& a = points[i];
    const Vec2& b = points[i + 1];
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min(a.x(), b.x()) - reach)));
    const int x1 =
        std::min(size.width - 1, static_cast<int>(std::ceil(std::max(a.x(), b.x()) + reach)));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min(a.y(), b.y()) - reach)));
    const int y1 =
        std::min(size.height - 1, static_cast<int>(std::ceil(std::max(a.y(), b.y()) + reach)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double d = std::sqrt(SquaredDistanceToSegment(Vec2(x + 0.5, y + 0.5), a, b));
        if (d <= reach) f(x, y, d);
      }
    }
  }
}

// Antialiased stroke of `width_px` along a polyline, max-combined into
// `coverage` (CV_32F). Across a straight edge a pixel's box-filtered coverage
// ramps linearly over one pixel, so the coverage at distance d from the
// centerline is clamp(width/2 + 0.5 - d, 0, 1): it integrates to exactly the
// width across the stroke.
void AccumulateStroke(const std::vector<Vec2>& points, double width_px, cv::Mat* coverage) {
  const double reach = 0.5 * width_px + 0.5;
  ForPixelsNear(points, reach, coverage->size(), [&](int x, int y, double d) {
    float& c = coverage->at<float>(y, x);
    c = std::max(c, static_cast<float>(std::min(1.0, reach - d)));
  });
}

// Adds N(0, sigma) per channel and rounds into 8 bits.
cv::Mat AddNoiseAndQuantize(const cv::Mat& bgr_float, double sigma, Rng& rng) {
  CHECK_EQ(bgr_float.type(), CV_32FC3);
  cv::Mat out(bgr_float.size(), CV_8UC3);
  for (int y = 0; y < bgr_float.rows; ++y) {
    const cv::Vec3f* in = bgr_float.ptr<cv::Vec3f>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgr_float.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double v = in[x][c] + (sigma > 0 ? rng.Normal(0, sigma) : 0.0);
        o[x][c] = static_cast<uchar>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return out;
}

// Clips the segment a-b to the rectangle [x0, x1] x [y0, y1] (Liang-Barsky);
// false when nothing of it is inside.
bool ClipSegment(double x0, double y0, double x1, double y1, Vec2* a, Vec2* b) {
  const Vec2 d = *b - *a;
  double t0 = 0, t1 = 1;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a->x() - x0, x1 - a->x(), a->y() - y0, y1 - a->y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0) {
      t0 = std::max(t0, t);
    } else {
      t1 = std::min(t1, t);
    }
    if (t0 > t1) return false;
  }
  const Vec2 start = *a;
  *a = start + t0 * d;
  *b = start + t1 * d;
  return true;
}

// Calls f(a, b) for every segment of every polyline (closing ones included).
template <typename F>
void ForEachSegment(const std::vector<Polyline>& lines, F&& f) {
  for (const Polyline& line : lines) {
    const size_t n = line.points.size();
    for (size_t i = 0; i + 1 < n; ++i) f(line.points[i], line.points[i + 1]);
    if (line.closed && n > 2) f(line.points[n - 1], line.points[0]);
  }
}

// A uniform grid over the frame, each cell listing the segment pieces that
// come within `radius` of it, for exact "any segment within radius" queries.
class SegmentIndex {
 public:
  SegmentIndex(const std::vector<Polyline>& lines, double radius, int width, int height)
      : radius_(radius),
        cell_(std::max(8.0, 2 * radius)),
        nx_(std::max(1, static_cast<int>(std::ceil(width / cell_)))),
        ny_(std::max(1, static_cast<int>(std::ceil(height / cell_)))),
        cells_(static_cast<size_t>(nx_) * ny_) {
    ForEachSegment(lines, [&](Vec2 a, Vec2 b) {
      // What lies beyond the frame grown by the radius cannot be near a
      // point inside it, and clipping keeps wild coordinates from making
      // millions of pieces.
      if (!ClipSegment(-radius, -radius, width + radius, height + radius, &a, &b)) return;
      // Short pieces keep each one's bounding box to a few cells.
      const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / cell_)));
      for (int k = 0; k < pieces; ++k) {
        const Vec2 p = a + (b - a) * (static_cast<double>(k) / pieces);
        const Vec2 q = a + (b - a) * (static_cast<double>(k + 1) / pieces);
        const int segment = static_cast<int>(segments_.size());
        segments_.push_back({p, q});
        const int cx0 = CellX(std::min(p.x(), q.x()) - radius);
        const int cx1 = CellX(std::max(p.x(), q.x()) + radius);
        const int cy0 = CellY(std::min(p.y(), q.y()) - radius);
        const int cy1 = CellY(std::max(p.y(), q.y()) + radius);
        for (int cy = cy0; cy <= cy1; ++cy) {
          for (int cx = cx0; cx <= cx1; ++cx) cells_[cy * nx_ + cx].push_back(segment);
        }
      }
    });
  }

  bool AnyWithin(const Vec2& p) const {
    const double r2 = radius_ * radius_;
    for (int s : cells_[CellY(p.y()) * nx_ + CellX(p.x())]) {
      if (SquaredDistanceToSegment(p, segments_[s].first, segments_[s].second) <= r2) {
        return true;
      }
    }
    return false;
  }

 private:
  // Clamped, so that out-of-frame boxes land on border cells: extra
  // candidates there, never missing ones.
  int CellX(double x) const {
    return std::clamp(static_cast<int>(std::floor(x / cell_)), 0, nx_ - 1);
  }
  int CellY(double y) const {
    return std::clamp(static_cast<int>(std::floor(y / cell_)), 0, ny_ - 1);
  }

  double radius_;
  double cell_;
  int nx_, ny_;
  std::vector<std::pair<Vec2, Vec2>> segments_;
  std::vector<std::vector<int>> cells_;
};

// Fraction of the in-frame length of `lines` within the index's radius of
// the other network; -1 when `lines` has no length in the frame.
double CoveredFraction(const std::vector<Polyline>& lines, const SegmentIndex& other, int width,
                       int height) {
  constexpr double kStepPx = 0.5;
  double total = 0, covered = 0;
  ForEachSegment(lines, [&](Vec2 a, Vec2 b) {
    if (!ClipSegment(0, 0, width, height, &a, &b)) return;
    const double len = (b - a).norm();
    if (len <= 0) return;
    const int n = static_cast<int>(std::ceil(len / kStepPx));
    const double w = len / n;
    for (int i = 0; i < n; ++i) {
      total += w;
      if (other.AnyWithin(a + (b - a) * ((i + 0.5) / n))) covered += w;
    }
  });
  return total > 0 ? covered / total : -1;
}

// ---------------------------------------------------------------------------
// Vessel tree.

// Sample points of a placed vessel, for the separation test.
class PointGrid {
 public:
  PointGrid(double cell, int width, int height)
      : cell_(cell),
        nx_(static_cast<int>(std::ceil(width / cell)) + 1),
        ny_(static_cast<int>(std::ceil(height / cell)) + 1),
        cells_(static_cast<size_t>(nx_) * ny_) {}

  void Add(const Vec2& p) { cells_[Index(p)].push_back(p); }

  // Whether any stored point is closer than the cell size to p.
  bool AnyCloser(const Vec2& p) const {
    const int cx = CellX(p.x()), cy = CellY(p.y());
    for (int y = std::max(0, cy - 1); y <= std::min(ny_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(nx_ - 1, cx + 1); ++x) {
        for (const Vec2& q : cells_[y * nx_ + x]) {
          if ((q - p).squaredNorm() < cell_ * cell_) return true;
        }
      }
    }
    return false;
  }

 private:
  int CellX(double x) const {
    return std::clamp(static_cast<int>(std::floor(x / cell_)), 0, nx_ - 1);
  }
  int CellY(double y) const {
    return std::clamp(static_cast<int>(std::floor(y / cell_)), 0, ny_ - 1);
  }
  size_t Index(const Vec2& p) const { return CellY(p.y()) * nx_ + CellX(p.x()); }

  double cell_;
  int nx_, ny_;
  std::vector<std::vector<Vec2>> cells_;
};

struct PendingBranch {
  Vec2 start;
  double heading = 0;  // radians, of the parent's end (the root's own heading)
  double side = 0;     // -1 or +1: which way the child turns off; 0 for the root
  int level = 0;
};

// A smooth path: heading = h0 + curvature * s + a gentle wiggle, integrated
// with midpoint headings; points lie <= 2 px apart along the path.
std::vector<Vec2> TracePath(const Vec2& start, double h0, double length, double curvature,
                            double wiggle, double wiggle_period, double wiggle_phase,
                            double* end_heading) {
  constexpr double kStepPx = 2;
  const int n = std::max(2, static_cast<int>(std::ceil(length / kStepPx)));
  const double ds = length / n;
  auto heading = [&](double s) {
    return h0 + curvature * s + wiggle * std::sin(2 * M_PI * s / wiggle_period + wiggle_phase) -
           wiggle * std::sin(wiggle_phase);
  };
  std::vector<Vec2> points{start};
  for (int i = 1; i <= n; ++i) {
    const double h = heading((i - 0.5) * ds);
    points.push_back(points.back() + ds * Vec2(std::cos(h), std::sin(h)));
  }
  *end_heading = heading(length);
  return points;
}

}  // namespace

LineNetwork GenerateVesselTree(const VesselTreeOptions& o) {
  CHECK_GT(o.width, 40);
  CHECK_GT(o.height, 40);
  CHECK_GE(o.depth, 0);
  CHECK_GT(o.min_width_px, 0);
  constexpr double kMarginPx = 10;
  constexpr double kSeparationPx = 8;
  // Along its first stretch a branch is still close to its parent and
  // sibling by construction; beyond it, siblings 50+ degrees apart are more
  // than the separation away.
  constexpr double kFreeStartPx = 16;
  constexpr int kTries = 6;

  Rng rng(StreamKey{o.seed, 0, 0, 0, kVesselGeometry});
  const double base_length = 0.22 * std::min(o.width, o.height);
  PointGrid placed(kSeparationPx, o.width, o.height);
  std::vector<double> widths;
  LineNetwork net;

  // Breadth first, so that thick vessels claim space before thin ones.
  std::deque<PendingBranch> queue;
  queue.push_back({Vec2(rng.Uniform(0.15, 0.25) * o.width, rng.Uniform(0.42, 0.58) * o.height),
                   rng.Uniform(-15, 15) * M_PI / 180, 0, 0});
  while (!queue.empty()) {
    const PendingBranch b = queue.front();
    queue.pop_front();
    for (int attempt = 0; attempt < kTries; ++attempt) {
      const double h0 = b.heading + b.side * rng.Uniform(25, 50) * M_PI / 180;
      const double length =
          base_length * std::pow(o.length_decay, b.level) * rng.Uniform(0.8, 1.2) * (1 - 0.08 * attempt);
      // At most ~35 degrees of steady turn plus a few degrees of wiggle.
      const double curvature = rng.Uniform(-0.6, 0.6) / length;
      const double wiggle = rng.Uniform(0, 0.08);
      const double period = rng.Uniform(0.5, 1.0) * length;
      const double phase = rng.Uniform(0, 2 * M_PI);
      double end_heading = 0;
      std::vector<Vec2> points =
          TracePath(b.start, h0, length, curvature, wiggle, period, phase, &end_heading);
      bool ok = true;
      const double step = length / (points.size() - 1);
      for (size_t i = 0; i < points.size() && ok; ++i) {
        const Vec2& p = points[i];
        ok = p.x() >= kMarginPx && p.y() >= kMarginPx && p.x() <= o.width - kMarginPx &&
             p.y() <= o.height - kMarginPx;
        if (ok && i * step >= kFreeStartPx) ok = !placed.AnyCloser(p);
      }
      if (!ok) continue;
      for (const Vec2& p : points) placed.Add(p);
      widths.push_back(std::max(o.min_width_px, o.root_width_px * std::pow(0.75, b.level)));
      if (b.level < o.depth) {
        queue.push_back({points.back(), end_heading, -1, b.level + 1});
        queue.push_back({points.back(), end_heading, +1, b.level + 1});
      }
      Polyline line;
      line.points = std::move(points);
      net.centerlines.push_back(std::move(line));
      break;
    }
  }

  // Coverage of all vessels together (their union: the strokes overlap at
  // junctions).
  cv::Mat coverage(o.height, o.width, CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < net.centerlines.size(); ++i) {
    AccumulateStroke(net.centerlines[i].points, widths[i], &coverage);
  }

  // Fundus-like colours (BGR): grey ~174 background, ~60 vessels, both
  // dimmed by up to 12% towards the corners (vignetting) and tinted by a
  // gentle left-right gradient.
  const cv::Vec3f background(70, 160, 240), vessel(30, 35, 120);
  const Vec2 centre(0.5 * o.width, 0.5 * o.height);
  const double r_max2 = centre.squaredNorm();
  cv::Mat bgr(o.height, o.width, CV_32FC3);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      const Vec2 p(x + 0.5, y + 0.5);
      const double vignette = 1 - 0.12 * (p - centre).squaredNorm() / r_max2;
      const double tint = 8 * (p.x() / o.width - 0.5);
      const float a = coverage.at<float>(y, x);
      cv::Vec3f c = (1 - a) * background + a * vessel;
      c[2] += static_cast<float>(tint);
      c[0] -= static_cast<float>(tint);
      bgr.at<cv::Vec3f>(y, x) = c * static_cast<float>(vignette);
    }
  }
  Rng noise(StreamKey{o.seed, 0, 0, 0, kVesselNoise});
  net.image = AddNoiseAndQuantize(bgr, o.noise_sigma, noise);
  return net;
}

LineNetwork GenerateTileGrid(const TileGridOptions& o) {
  CHECK_GT(o.width, 0);
  CHECK_GT(o.height, 0);
  CHECK_GT(o.tile_px, o.grout_width_px);
  CHECK_GT(o.grout_width_px, 0);
  Rng rng(StreamKey{o.seed, 0, 0, 0, kTileGeometry});
  const double angle = o.angle_deg * M_PI / 180;
  const double pitch = o.tile_px;
  const Vec2 centre(0.5 * o.width, 0.5 * o.height);
  // Family 0 runs along u (offsets measured along n), family 1 along n.
  const Vec2 u(std::cos(angle), std::sin(angle)), n(-std::sin(angle), std::cos(angle));
  const Vec2 normal[2] = {n, u};
  const Vec2 direction[2] = {u, n};
  const double phase[2] = {rng.Uniform(0, pitch), rng.Uniform(0, pitch)};
  const uint64_t tile_key = rng.NextU64();

  LineNetwork net;
  const Vec2 corners[4] = {Vec2(0, 0), Vec2(o.width, 0), Vec2(0, o.height),
                           Vec2(o.width, o.height)};
  const double diag = std::hypot(o.width, o.height);
  for (int f = 0; f < 2; ++f) {
    double lo = 1e300, hi = -1e300;
    for (const Vec2& c : corners) {
      lo = std::min(lo, normal[f].dot(c - centre));
      hi = std::max(hi, normal[f].dot(c - centre));
    }
    for (long k = static_cast<long>(std::ceil((lo - phase[f]) / pitch));
         k <= static_cast<long>(std::floor((hi - phase[f]) / pitch)); ++k) {
      const Vec2 q = centre + (phase[f] + k * pitch) * normal[f];
      Vec2 a = q - diag * direction[f], b = q + diag * direction[f];
      if (!ClipSegment(0, 0, o.width, o.height, &a, &b) || (b - a).norm() < 1) continue;
      Polyline line;
      line.points = {a, b};
      net.centerlines.push_back(std::move(line));
    }
  }

  // Exact-enough antialiasing without a raster: across a straight grout line
  // a pixel's box-filtered coverage ramps linearly over one pixel around the
  // edge.
  const cv::Vec3f tile(200, 214, 226), grout(62, 66, 72);  // BGR: warm white, dark grey
  const double half = 0.5 * o.grout_width_px;
  cv::Mat bgr(o.height, o.width, CV_32FC3);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      const Vec2 p = Vec2(x + 0.5, y + 0.5) - centre;
      double coverage = 0;
      long id[2];
      for (int f = 0; f < 2; ++f) {
        const double t = (normal[f].dot(p) - phase[f]) / pitch;
        id[f] = static_cast<long>(std::floor(t));
        const double d = std::abs(t - std::round(t)) * pitch;
        coverage = std::max(coverage, std::clamp(half + 0.5 - d, 0.0, 1.0));
      }
      // Each tile's own brightness, hashed from its grid index so that it
      // does not depend on the scan order.
      const uint64_t h = SplitMix64(tile_key ^ SplitMix64(static_cast<uint64_t>(id[0]) * 0x9e37 +
                                                          static_cast<uint64_t>(id[1])));
      const double shade = ((h >> 11) * 0x1.0p-53 - 0.5) * 28;  // +-14 grey levels
      const cv::Vec3f lit = tile + cv::Vec3f::all(static_cast<float>(shade));
      bgr.at<cv::Vec3f>(y, x) =
          static_cast<float>(1 - coverage) * lit + static_cast<float>(coverage) * grout;
    }
  }
  Rng noise(StreamKey{o.seed, 0, 0, 0, kTileNoise});
  net.image = AddNoiseAndQuantize(bgr, o.noise_sigma, noise);
  return net;
}

LineScore ScoreLines(const std::vector<Polyline>& truth, const std::vector<Polyline>& result,
                     double tolerance_px, int width, int height) {
  CHECK_GE(tolerance_px, 0);
  CHECK_GT(width, 0);
  CHECK_GT(height, 0);
  LineScore score;
  const double precision =
      CoveredFraction(result, SegmentIndex(truth, tolerance_px, width, height), width, height);
  const double recall =
      CoveredFraction(truth, SegmentIndex(result, tolerance_px, width, height), width, height);
  if (precision < 0 || recall < 0) return score;  // an empty side
  score.precision = precision;
  score.recall = recall;
  if (precision + recall > 0) score.f_measure = 2 * precision * recall / (precision + recall);
  return score;
}

// ---------------------------------------------------------------------------
// Contour scene.

namespace {

bool InsidePolygon(const std::vector<Vec2>& poly, const Vec2& p) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

// A smooth random field in about [-1, 1]: a coarse grid of normals blended
// with smoothstep weights (written out rather than cv::resize, whose
// interpolation is free to differ between builds).
cv::Mat SmoothField(int width, int height, double cell_px, Rng& rng) {
  const int gx = static_cast<int>(std::ceil(width / cell_px)) + 2;
  const int gy = static_cast<int>(std::ceil(height / cell_px)) + 2;
  std::vector<double> grid(static_cast<size_t>(gx) * gy);
  for (double& v : grid) v = std::clamp(rng.Normal(), -2.0, 2.0) / 2;
  auto smooth = [](double t) { return t * t * (3 - 2 * t); };
  cv::Mat field(height, width, CV_32F);
  for (int y = 0; y < height; ++y) {
    const double fy = (y + 0.5) / cell_px;
    const int iy = static_cast<int>(fy);
    const double ty = smooth(fy - iy);
    for (int x = 0; x < width; ++x) {
      const double fx = (x + 0.5) / cell_px;
      const int ix = static_cast<int>(fx);
      const double tx = smooth(fx - ix);
      auto g = [&](int i, int j) { return grid[static_cast<size_t>(j) * gx + i]; };
      const double top = (1 - tx) * g(ix, iy) + tx * g(ix + 1, iy);
      const double bottom = (1 - tx) * g(ix, iy + 1) + tx * g(ix + 1, iy + 1);
      field.at<float>(y, x) = static_cast<float>((1 - ty) * top + ty * bottom);
    }
  }
  return field;
}

// Draws a 5 px scribble into `out` (CV_8UC1, 255 on the stroke) that stays in
// the region where `clearance` (px) is at least `min_clearance_px` for every
// stroke pixel, as a wandering walk that turns away from the region's edge.
// Returns the walk's length (0 when no start point fits).
double DrawScribble(const cv::Mat& clearance, double min_clearance_px, double length_px, Rng& rng,
                    cv::Mat* out) {
  constexpr double kThicknessPx = 5;
  constexpr double kStepPx = 3;
  constexpr double kBorderPx = 6;
  // The walk's points need more room than the stroke: the stroke reaches
  // 2.5 px beyond its centerline, which runs up to 1.5 px from a walk point,
  // and a point's pixel (where clearance is looked up) is up to 0.7 px off.
  const double walk_clearance = min_clearance_px + 5.5;
  auto allowed = [&](const Vec2& p) {
    if (p.x() < kBorderPx || p.y() < kBorderPx || p.x() > clearance.cols - kBorderPx ||
        p.y() > clearance.rows - kBorderPx) {
      return false;
    }
    return clearance.at<float>(static_cast<int>(p.y()), static_cast<int>(p.x())) >= walk_clearance;
  };
  double best_length = 0;
  for (int attempt = 0; attempt < 50 && best_length < 60; ++attempt) {
    Vec2 start;
    bool found = false;
    for (int k = 0; k < 2000 && !found; ++k) {
      start = Vec2(rng.Uniform(0, clearance.cols), rng.Uniform(0, clearance.rows));
      found = allowed(start);
    }
    if (!found) break;
    std::vector<Vec2> walk{start};
    double heading = rng.Uniform(0, 2 * M_PI);
    const double sign = rng.Bernoulli(0.5) ? 1 : -1;
    double length = 0;
    while (length + kStepPx <= length_px) {
      heading += rng.Normal(0, 0.12);
      bool moved = false;
      // Straight on if possible, else the smallest turn that stays inside.
      for (int turn = 0; turn <= 8 && !moved; ++turn) {
        const double h = heading + sign * ((turn + 1) / 2) * (turn % 2 ? 1 : -1) * M_PI / 9;
        const Vec2 next = walk.back() + kStepPx * Vec2(std::cos(h), std::sin(h));
        if (allowed(next)) {
          walk.push_back(next);
          heading = h;
          moved = true;
        }
      }
      if (!moved) break;
      length += kStepPx;
    }
    // The stroke: pixel centres within half the thickness of the walk,
    // checked pixel by pixel to be sure.
    cv::Mat stroke(clearance.size(), CV_8UC1, cv::Scalar(0));
    ForPixelsNear(walk, 0.5 * kThicknessPx, stroke.size(),
                  [&](int x, int y, double) { stroke.at<uchar>(y, x) = 255; });
    cv::Mat bad = (clearance < min_clearance_px) & stroke;
    if (cv::countNonZero(bad) > 0) continue;
    if (length > best_length) {
      best_length = length;
      *out = stroke;
    }
  }
  return best_length;
}

}  // namespace

ContourScene GenerateContourScene(const ContourSceneOptions& o) {
  CHECK_GE(std::min(o.width, o.height), 64);
  CHECK_GE(o.vertices, 3);
  Rng rng(StreamKey{o.seed, 0, 0, 0, kSceneGeometry});
  const double side = std::min(o.width, o.height);
  const Vec2 centre(o.width * (0.5 + rng.Uniform(-0.05, 0.05)),
                    o.height * (0.5 + rng.Uniform(-0.05, 0.05)));
  // Star-shaped about `centre`: angles increase (jitter below half a
  // sector), radii vary.
  std::vector<Vec2> polygon;
  const double base = rng.Uniform(0, 2 * M_PI);
  for (int i = 0; i < o.vertices; ++i) {
    const double a = base + 2 * M_PI * (i + rng.Uniform(-0.3, 0.3)) / o.vertices;
    const double r = rng.Uniform(0.25, 0.4) * side;
    polygon.push_back(centre + r * Vec2(std::cos(a), std::sin(a)));
  }

  // Colours: uniform in the RGB cube's inner part, redrawn until clearly
  // apart.
  auto colour = [&] {
    return cv::Vec3f(static_cast<float>(rng.Uniform(30, 225)),
                     static_cast<float>(rng.Uniform(30, 225)),
                     static_cast<float>(rng.Uniform(30, 225)));
  };
  cv::Vec3f object = colour(), background = colour();
  while (cv::norm(object - background) <= 100) background = colour();
  auto direction = [&] {
    const double a = rng.Uniform(0, 2 * M_PI);
    return Vec2(std::cos(a), std::sin(a));
  };
  const Vec2 object_shading = direction(), background_shading = direction();

  ContourScene scene;
  scene.mask = cv::Mat(o.height, o.width, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      if (InsidePolygon(polygon, Vec2(x + 0.5, y + 0.5))) scene.mask.at<uchar>(y, x) = 255;
    }
  }

  // Coverage from 4 x 4 point samples per pixel.
  constexpr int kSamples = 4;
  cv::Mat coverage(o.height, o.width, CV_32F, cv::Scalar(0));
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      int hits = 0;
      for (int j = 0; j < kSamples; ++j) {
        for (int i = 0; i < kSamples; ++i) {
          hits += InsidePolygon(polygon, Vec2(x + (i + 0.5) / kSamples, y + (j + 0.5) / kSamples));
        }
      }
      coverage.at<float>(y, x) = static_cast<float>(hits) / (kSamples * kSamples);
    }
  }

  const cv::Mat texture = SmoothField(o.width, o.height, 0.08 * side, rng);
  const Vec2 middle(0.5 * o.width, 0.5 * o.height);
  cv::Mat bgr(o.height, o.width, CV_32FC3);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      const Vec2 p = Vec2(x + 0.5, y + 0.5) - middle;
      // +-8% shading per half side, and +-12 grey levels of texture on the
      // background only.
      const float fo = static_cast<float>(1 + 0.08 * object_shading.dot(p) / (0.5 * side));
      const float fb = static_cast<float>(1 + 0.08 * background_shading.dot(p) / (0.5 * side));
      const cv::Vec3f bg = background * fb + cv::Vec3f::all(12 * texture.at<float>(y, x));
      const float a = coverage.at<float>(y, x);
      bgr.at<cv::Vec3f>(y, x) = (1 - a) * bg + a * (object * fo);
    }
  }
  Rng noise(StreamKey{o.seed, 0, 0, 0, kSceneNoise});
  scene.image = AddNoiseAndQuantize(bgr, o.noise_sigma, noise);

  // Pixel-centre distance to the nearest pixel on the other side of the
  // mask (distanceTransform measures to the nearest zero pixel).
  constexpr double kClearancePx = 8;
  cv::Mat inside_clearance, outside_clearance;
  cv::distanceTransform(scene.mask, inside_clearance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(255 - scene.mask, outside_clearance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  scene.scribbles = cv::Mat(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat stroke;
  if (DrawScribble(inside_clearance, kClearancePx, rng.Uniform(60, 150), rng, &stroke) > 0) {
    scene.scribbles.setTo(cv::Scalar(255, 0, 0), stroke);
  }
  if (DrawScribble(outside_clearance, kClearancePx, rng.Uniform(60, 150), rng, &stroke) > 0) {
    scene.scribbles.setTo(cv::Scalar(0, 0, 255), stroke);
  }
  return scene;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  CHECK_EQ(a.type(), CV_8UC1);
  CHECK_EQ(b.type(), CV_8UC1);
  CHECK(a.size() == b.size());
  const cv::Mat in_a = a != 0, in_b = b != 0;
  const int intersection = cv::countNonZero(in_a & in_b);
  const int uni = cv::countNonZero(in_a | in_b);
  return uni == 0 ? 1.0 : static_cast<double>(intersection) / uni;
}

}  // namespace parsimony::testing
