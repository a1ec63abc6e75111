#include "tests/support/drawings.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::testing {
namespace {

struct Sample {
  Vec2 p;
  Vec2 tangent;
  int curve;
  double t;
  double arc_to_end = 1e9;  // along its chain, to the nearer end
};

std::vector<Sample> SampleCurve(const Bezier& c, int id, double step) {
  std::vector<Sample> out;
  const int n = std::max(2, static_cast<int>(c.Length() / step));
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    out.push_back({c.Eval(t), c.Derivative(t).normalized(), id, t});
  }
  return out;
}

// A uniform grid over sample points for nearest-neighbour queries.
class Grid {
 public:
  explicit Grid(double cell) : cell_(cell) {}
  void Add(const Sample& s) { cells_[Key(s.p)].push_back(s); }
  // Nearest sample within `radius`, optionally skipping a curve.
  const Sample* Nearest(const Vec2& p, double radius, int skip_curve, double* dist) const {
    const Sample* best = nullptr;
    double best_d = radius;
    const int r = static_cast<int>(std::ceil(radius / cell_));
    const long cx = static_cast<long>(std::floor(p.x() / cell_));
    const long cy = static_cast<long>(std::floor(p.y() / cell_));
    for (long dy = -r; dy <= r; ++dy) {
      for (long dx = -r; dx <= r; ++dx) {
        auto it = cells_.find(Pack(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const Sample& s : it->second) {
          if (s.curve == skip_curve) continue;
          const double d = (s.p - p).norm();
          if (d < best_d) {
            best_d = d;
            best = &s;
          }
        }
      }
    }
    *dist = best_d;
    return best;
  }

 private:
  // Unsigned: shifting a negative cell index left is undefined.
  static long long Pack(long x, long y) {
    return static_cast<long long>((static_cast<unsigned long long>(x) << 32) ^
                                  (static_cast<unsigned long long>(y) & 0xffffffffULL));
  }
  long long Key(const Vec2& p) const {
    return Pack(static_cast<long>(std::floor(p.x() / cell_)),
                static_cast<long>(std::floor(p.y() / cell_)));
  }
  double cell_;
  std::unordered_map<long long, std::vector<Sample>> cells_;
};

}  // namespace

void DrawCurve(const Bezier& curve, double thickness, const cv::Scalar& color,
               cv::Mat* image) {
  // Sub-pixel coordinates through OpenCV's fixed-point shift, so that the
  // stroke sits where the curve is, not rounded to pixel centres.
  constexpr int kShift = 4;
  const double scale = 1 << kShift;
  const int samples = std::max(16, static_cast<int>(curve.Length() / 2));
  std::vector<cv::Point> pts;
  for (const Vec2& p : curve.Sample(samples)) {
    // Pixel centres are at +0.5 (engine/README.md); OpenCV's are at 0.
    pts.emplace_back(cvRound((p.x() - 0.5) * scale), cvRound((p.y() - 0.5) * scale));
  }
  cv::polylines(*image, pts, false, color,
                std::max(1, static_cast<int>(std::lround(thickness))), cv::LINE_AA,
                kShift);
}

void DrawVariableCurve(const Bezier& curve, const std::function<double(double)>& width_at,
                       const cv::Scalar& color, cv::Mat* image) {
  // Coverage of each pixel: the largest over samples every 0.2 px of
  // clamp(r(t) + 0.5 - distance to the sample, 0, 1), then blended with the
  // colour: round ends, and a width that follows width_at exactly.
  const int n = std::max(16, static_cast<int>(curve.Length() / 0.2));
  cv::Mat coverage(image->size(), CV_32F, cv::Scalar(0));
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const Vec2 c = curve.Eval(t);
    const double r = 0.5 * std::max(0.5, width_at(t));
    const int x0 = std::max(0, static_cast<int>(std::floor(c.x() - r - 1)));
    const int x1 = std::min(image->cols - 1, static_cast<int>(std::ceil(c.x() + r + 1)));
    const int y0 = std::max(0, static_cast<int>(std::floor(c.y() - r - 1)));
    const int y1 = std::min(image->rows - 1, static_cast<int>(std::ceil(c.y() + r + 1)));
    for (int y = y0; y <= y1; ++y) {
      float* row = coverage.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        // Pixel centres at +0.5 (engine/README.md).
        const double d = std::hypot(x + 0.5 - c.x(), y + 0.5 - c.y());
        const float v = static_cast<float>(std::clamp(r + 0.5 - d, 0.0, 1.0));
        row[x] = std::max(row[x], v);
      }
    }
  }
  for (int y = 0; y < image->rows; ++y) {
    const float* cov = coverage.ptr<float>(y);
    uint8_t* px = image->ptr<uint8_t>(y);
    for (int x = 0; x < image->cols; ++x) {
      if (cov[x] <= 0) continue;
      for (int ch = 0; ch < image->channels(); ++ch) {
        uint8_t& v = px[x * image->channels() + ch];
        v = cv::saturate_cast<uint8_t>(v + cov[x] * (color[ch] - v));
      }
    }
  }
}

Drawing GenerateDrawing(const DrawingOptions& o) {
  Rng rng(StreamKey{o.seed, 0, 0, 0, 0x4452415747});  // "DRAWG"
  Drawing d;
  d.image = cv::Mat(o.height, o.width, CV_8UC1, cv::Scalar(255));
  auto random_point = [&] {
    return Vec2(rng.Uniform(o.margin, o.width - o.margin),
                rng.Uniform(o.margin, o.height - o.margin));
  };
  auto inside = [&](const Vec2& p) {
    return p.x() >= o.margin && p.y() >= o.margin && p.x() <= o.width - o.margin &&
           p.y() <= o.height - o.margin;
  };
  const double widest =
      std::max(o.thickness, o.thickness_end) * (1 + std::max(0.0, o.pressure));
  const double sep = o.separation_px + widest;
  Grid grid(std::max(4.0, sep));
  const double diag = std::hypot(o.width, o.height);
  int attempts = 0;
  std::vector<int> host_of_piece;  // chain id of each piece
  // A page of short curves needs more tries than 4000; drawings without a
  // length keep the cap they were made with (the tests' and benchmarks').
  const int max_attempts = o.max_length_px > 0 ? std::max(4000, 40 * o.num_curves) : 4000;
  while (d.num_chains < o.num_curves && attempts < max_attempts) {
    ++attempts;
    Vec2 a = random_point();
    int host = -1;
    if (!d.curves.empty() && rng.Uniform() < o.t_junction_fraction) {
      const int piece = static_cast<int>(rng.UniformInt(uint64_t(d.curves.size())));
      host = host_of_piece[piece];
      a = d.curves[piece].Eval(rng.Uniform(0.25, 0.75));
    }
    // A long, gently bent curve: end 0.2-0.45 diagonals away, inner control
    // points off the chord by at most a quarter of its length; with
    // max_pieces > 1, a chain of cubics joined with continuous tangents,
    // each turning away from the last.
    const int pieces = 1 + static_cast<int>(rng.UniformInt(uint64_t(std::max(1, o.max_pieces))));
    double angle = rng.Uniform(0, 2 * M_PI);
    const double len = (o.max_length_px > 0 ? rng.Uniform(0.45, 1.0) * o.max_length_px
                                             : rng.Uniform(0.2, 0.45) * diag) /
                       pieces;
    std::vector<Bezier> chain;
    Vec2 start = a, lead = Vec2::Zero();
    bool placed = true;
    for (int k = 0; k < pieces && placed; ++k) {
      const Vec2 b = start + len * Vec2(std::cos(angle), std::sin(angle));
      const Vec2 chord = b - start;
      const Vec2 normal(-chord.y(), chord.x());
      const Vec2 c1 = k == 0 ? Vec2(start + chord / 3 + rng.Uniform(-0.25, 0.25) * normal)
                             : Vec2(start + lead * (chord.norm() / 3));
      const Vec2 c2 = start + 2 * chord / 3 + rng.Uniform(-0.25, 0.25) * normal;
      placed = inside(b) && inside(c1) && inside(c2);
      chain.push_back(Bezier({start, c1, c2, b}));
      lead = (b - c2).normalized();
      start = b;
      const double turn = rng.Uniform(35, 75) * M_PI / 180 * (rng.Uniform() < 0.5 ? -1 : 1);
      angle = std::atan2(lead.y(), lead.x()) + turn;
    }
    if (!placed) continue;
    double chain_length = 0;
    for (const Bezier& piece : chain) chain_length += piece.Length();
    const int id = static_cast<int>(d.curves.size());
    std::vector<Sample> samples;
    double walked = 0;
    for (const Bezier& piece : chain) {
      const double piece_length = piece.Length();
      for (Sample smp : SampleCurve(piece, id, 1.0)) {
        smp.t = (walked + smp.t * piece_length) / chain_length;  // along the chain
        samples.push_back(smp);
      }
      walked += piece_length;
    }
    for (Sample& smp : samples) {
      smp.arc_to_end = std::min(smp.t, 1 - smp.t) * chain_length;
    }
    std::vector<Junction> found;
    bool ok = true;
    if (o.separation_px > 0) {
      // Near another curve: only as a clean crossing, or at the T start.
      for (size_t i = 0; i < samples.size() && ok; ++i) {
        double dist;
        const Sample* s = grid.Nearest(samples[i].p, sep, -1, &dist);
        if (!s) continue;
        const double arc_from_start = samples[i].t * chain_length;
        const double cos_angle = std::fabs(samples[i].tangent.dot(s->tangent));
        if (host >= 0 && s->curve == host && arc_from_start < 3 * sep) {
          if (cos_angle > std::cos(50 * M_PI / 180)) ok = false;
          continue;
        }
        // Ends, the candidate's or the other curve's, stay clear of curves.
        const bool end_zone = samples[i].arc_to_end < 2 * sep || s->arc_to_end < 2 * sep;
        if (end_zone || cos_angle > std::cos(40 * M_PI / 180)) ok = false;
      }
      // Crossings: where the candidate passes within 1 px of another curve.
      for (size_t i = 0; i < samples.size() && ok; ++i) {
        double dist;
        const Sample* s = grid.Nearest(samples[i].p, 1.0, -1, &dist);
        if (!s || (host >= 0 && s->curve == host && samples[i].t * chain_length < 3 * sep)) {
          continue;
        }
        bool known = false;
        for (const auto& j : found) known = known || (j.position - samples[i].p).norm() < 2 * sep;
        if (!known) found.push_back({0.5 * (samples[i].p + s->p), 'X'});
      }
      // Junctions stay apart, so that each is unambiguous.
      if (host >= 0) found.push_back({a, 'T'});
      for (const auto& j : found) {
        for (const auto& k : d.junctions) ok = ok && (j.position - k.position).norm() > 3 * sep;
      }
    }
    if (!ok) continue;
    for (const auto& smp : samples) grid.Add(smp);
    host_of_piece.insert(host_of_piece.end(), chain.size(), id);
    d.curves.insert(d.curves.end(), chain.begin(), chain.end());
    ++d.num_chains;
    d.junctions.insert(d.junctions.end(), found.begin(), found.end());
  }
  for (int attempt = 0; static_cast<int>(d.dots.size()) < o.num_dots && attempt < 100 * o.num_dots;
       ++attempt) {
    const Drawing::Dot dot{random_point(), rng.Uniform(o.dot_min_px, o.dot_max_px)};
    double dist = 0;
    const double clear = 0.5 * dot.diameter_px + sep;
    if (grid.Nearest(dot.centre, clear, -1, &dist)) continue;
    bool apart = true;
    for (const auto& other : d.dots) {
      apart = apart && (other.centre - dot.centre).norm() > clear + 0.5 * other.diameter_px;
    }
    if (apart) d.dots.push_back(dot);
  }
  for (const auto& dot : d.dots) {
    // A disc through the variable-width brush: anti-aliased like the strokes.
    DrawVariableCurve(Bezier({dot.centre, dot.centre}), [&](double) { return dot.diameter_px; },
                      cv::Scalar(0), &d.image);
  }
  for (const Bezier& curve : d.curves) {
    int strokes = o.strokes_per_curve;
    if (o.min_strokes_per_curve > 0 && o.strokes_per_curve > o.min_strokes_per_curve) {
      strokes = o.min_strokes_per_curve +
                static_cast<int>(rng.UniformInt(
                    uint64_t(o.strokes_per_curve - o.min_strokes_per_curve + 1)));
    }
    for (int s = 0; s < strokes; ++s) {
      Bezier stroke = curve;
      if (strokes > 1) {
        for (Vec2& p : stroke.mutable_control_points()) {
          p += o.stroke_jitter * Vec2(rng.Normal(), rng.Normal());
        }
      }
      if (o.thickness_end > 0 || o.pressure != 0) {
        const double w0 = o.thickness, w1 = o.thickness_end > 0 ? o.thickness_end : o.thickness;
        DrawVariableCurve(
            stroke,
            [&](double t) {
              return (w0 + (w1 - w0) * t) * (1 + o.pressure * std::sin(6 * M_PI * t));
            },
            cv::Scalar(0), &d.image);
      } else {
        DrawCurve(stroke, o.thickness, cv::Scalar(0), &d.image);
      }
    }
  }
  return d;
}

NetworkDistance CompareNetworks(const std::vector<Bezier>& truth,
                                const std::vector<Bezier>& result) {
  NetworkDistance out;
  auto one_way = [](const std::vector<Bezier>& from, const std::vector<Bezier>& to,
                    double* max_d) {
    Grid grid(4.0);
    for (size_t i = 0; i < to.size(); ++i) {
      for (const auto& s : SampleCurve(to[i], static_cast<int>(i), 0.25)) grid.Add(s);
    }
    double sum = 0;
    long n = 0;
    for (size_t i = 0; i < from.size(); ++i) {
      for (const auto& s : SampleCurve(from[i], static_cast<int>(i), 0.25)) {
        double dist = 0;
        double radius = 8;
        while (!grid.Nearest(s.p, radius, -1, &dist) && radius < 1e4) radius *= 4;
        if (radius >= 1e4) dist = 1e4;
        sum += dist;
        *max_d = std::max(*max_d, dist);
        ++n;
      }
    }
    return n ? sum / n : 0.0;
  };
  if (truth.empty() || result.empty()) {
    out.mean_px = out.max_px = std::numeric_limits<double>::infinity();
    return out;
  }
  out.truth_to_result_px = one_way(truth, result, &out.max_px);
  out.result_to_truth_px = one_way(result, truth, &out.max_px);
  out.mean_px = 0.5 * (out.truth_to_result_px + out.result_to_truth_px);
  return out;
}

double JunctionRecall(const std::vector<Junction>& junctions,
                      const std::vector<Bezier>& result, double tolerance_px) {
  if (junctions.empty()) return 1.0;
  int hit = 0;
  for (const auto& j : junctions) {
    int near = 0;
    for (const Bezier& c : result) {
      for (const auto& s : SampleCurve(c, 0, 0.25)) {
        if ((s.p - j.position).norm() <= tolerance_px) {
          ++near;
          break;
        }
      }
    }
    hit += near >= 2;
  }
  return static_cast<double>(hit) / junctions.size();
}

}  // namespace parsimony::testing
