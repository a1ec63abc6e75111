// ---------------------------------------------------------------------------
// Curve networks on the active edges of a Delaunay point process (thesis
// 6.3.2, eq. 6.11-6.12).
// ---------------------------------------------------------------------------
#include "models/dpp/curves.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <glog/logging.h>

#include "engine/chain.h"
#include "engine/cooling.h"

namespace parsimony::models::dpp {

Status CurveNetworkOptions::Check() const {
  std::ostringstream err;
  if (!(lambda >= 0 && lambda < 1)) {
    err << "CurveNetworkOptions.lambda = " << lambda << " must be in [0, 1)";
  } else if (!(curve_cost_px2 > 0)) {
    err << "CurveNetworkOptions.curve_cost_px2 = " << curve_cost_px2 << " must be > 0";
  } else if (!(epsilon > 0)) {
    err << "CurveNetworkOptions.epsilon = " << epsilon << " must be > 0";
  } else if (proposals_per_edge < 1) {
    err << "CurveNetworkOptions.proposals_per_edge = " << proposals_per_edge << " must be >= 1";
  } else if (!(final_temperature > 0 && final_temperature < initial_temperature)) {
    err << "CurveNetworkOptions.final_temperature = " << final_temperature
        << " must be in (0, initial_temperature)";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

namespace {

// The polyline resampled every ~1 px, ends included, with chord-length
// parameters in [0, 1].
void Resample(const std::vector<Vec2>& points, std::vector<Vec2>* samples,
              std::vector<double>* t) {
  double total = 0;
  for (size_t i = 0; i + 1 < points.size(); ++i) total += (points[i + 1] - points[i]).norm();
  samples->clear();
  t->clear();
  samples->push_back(points.front());
  t->push_back(0);
  double done = 0;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const Vec2 d = points[i + 1] - points[i];
    const double len = d.norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len)));
    for (int k = 1; k <= n; ++k) {
      samples->push_back(points[i] + d * (double(k) / n));
      t->push_back(total > 0 ? (done + len * k / n) / total : 1.0);
    }
    done += len;
  }
}

}  // namespace

Bezier FitCubic(const std::vector<Vec2>& points, double* residual_px2) {
  CHECK_GE(points.size(), 2u);
  const Vec2 p0 = points.front(), p3 = points.back();
  std::vector<Vec2> s;
  std::vector<double> t;
  Resample(points, &s, &t);
  Bezier curve({p0, p0 + (p3 - p0) / 3, p0 + 2 * (p3 - p0) / 3, p3});
  if (points.size() > 2) {
    for (int iteration = 0; iteration < 12; ++iteration) {
      // Least squares for the inner control points, ends fixed.
      double a11 = 0, a12 = 0, a22 = 0;
      Vec2 r1 = Vec2::Zero(), r2 = Vec2::Zero();
      for (size_t i = 0; i < s.size(); ++i) {
        const double u = t[i], v = 1 - u;
        const double b0 = v * v * v, b1 = 3 * u * v * v, b2 = 3 * u * u * v, b3 = u * u * u;
        const Vec2 rhs = s[i] - b0 * p0 - b3 * p3;
        a11 += b1 * b1;
        a12 += b1 * b2;
        a22 += b2 * b2;
        r1 += b1 * rhs;
        r2 += b2 * rhs;
      }
      const double det = a11 * a22 - a12 * a12;
      if (std::fabs(det) < 1e-12) break;
      const Vec2 p1 = (a22 * r1 - a12 * r2) / det;
      const Vec2 p2 = (a11 * r2 - a12 * r1) / det;
      curve = Bezier({p0, p1, p2, p3});
      // One Newton step per sample on |B(t) − s|² (ends stay at 0 and 1).
      for (size_t i = 1; i + 1 < s.size(); ++i) {
        const Vec2 e = curve.Eval(t[i]) - s[i];
        const Vec2 d1 = curve.Derivative(t[i]);
        const double u = t[i], v = 1 - u;
        const Vec2 d2 = 6 * v * (p2 - 2 * p1 + p0) + 6 * u * (p3 - 2 * p2 + p1);
        const double den = d1.squaredNorm() + e.dot(d2);
        if (std::fabs(den) > 1e-12) t[i] = std::clamp(t[i] - e.dot(d1) / den, 0.0, 1.0);
      }
    }
  }
  double r = 0;
  for (size_t i = 0; i < s.size(); ++i) r += (curve.Eval(t[i]) - s[i]).squaredNorm();
  if (residual_px2) *residual_px2 = r;
  return curve;
}

namespace {

// The merge/split chain over a fixed graph of segments.
class CurveModel {
 public:
  struct Curve {
    std::vector<int> path;  // vertex indices, >= 2, no repeats
    double residual = 0;
    Bezier bezier;
  };
  using Snapshot = std::vector<Curve>;

  CurveModel(std::vector<Vec2> vertices, const std::vector<std::pair<int, int>>& edges,
             const CurveNetworkOptions& options)
      : vertices_(std::move(vertices)), options_(options), ends_(vertices_.size()) {
    for (const auto& [a, b] : edges) AddCurve(MakeCurve({a, b}));
    energy_ = RecomputeEnergy();
  }

  double Energy() const { return energy_; }
  double RecomputeEnergy() const {
    double e = 0;
    for (const auto& [id, c] : curves_) e += CurveEnergy(c);
    return e;
  }
  int num_curves() const { return static_cast<int>(curves_.size()); }
  Snapshot Save() const {
    Snapshot s;
    for (const auto& [id, c] : curves_) s.push_back(c);
    return s;
  }
  double Fidelity() const {
    double f = 0;
    for (const auto& [id, c] : curves_) f += c.residual;
    return f;
  }

  Proposal Propose(Rng& rng) {
    undo_removed_.clear();
    undo_added_.clear();
    undo_energy_ = energy_;
    return rng.Uniform() < 0.5 ? ProposeMerge(rng) : ProposeSplit(rng);
  }
  void Accept() {}
  void Reject() {
    for (int id : undo_added_) RemoveCurve(id);
    for (Curve& c : undo_removed_) AddCurve(std::move(c));
    energy_ = undo_energy_;
  }

 private:
  double CurveEnergy(const Curve& c) const {
    return (1 - options_.lambda) * c.residual + options_.lambda * options_.curve_cost_px2;
  }
  Curve MakeCurve(std::vector<int> path) const {
    Curve c;
    c.path = std::move(path);
    std::vector<Vec2> pts;
    for (int v : c.path) pts.push_back(vertices_[v]);
    c.bezier = FitCubic(pts, &c.residual);
    return c;
  }
  int AddCurve(Curve c) {
    const int id = next_id_++;
    ends_[c.path.front()].push_back(id);
    ends_[c.path.back()].push_back(id);
    interior_ += static_cast<int64_t>(c.path.size()) - 2;
    curves_.emplace(id, std::move(c));
    return id;
  }
  Curve RemoveCurve(int id) {
    auto it = curves_.find(id);
    Curve c = std::move(it->second);
    curves_.erase(it);
    for (int v : {c.path.front(), c.path.back()}) {
      auto& e = ends_[v];
      e.erase(std::find(e.begin(), e.end(), id));
    }
    interior_ -= static_cast<int64_t>(c.path.size()) - 2;
    return c;
  }
  // Pairs of curves ending at v whose union is a simple path.
  std::vector<std::pair<int, int>> MergesAt(int v) const {
    std::vector<int> e = ends_[v];
    std::sort(e.begin(), e.end());
    std::vector<std::pair<int, int>> pairs;
    for (size_t i = 0; i < e.size(); ++i) {
      for (size_t j = i + 1; j < e.size(); ++j) {
        const Curve& a = curves_.at(e[i]);
        const Curve& b = curves_.at(e[j]);
        std::vector<int> va = a.path, vb = b.path;
        std::sort(va.begin(), va.end());
        std::sort(vb.begin(), vb.end());
        std::vector<int> common;
        std::set_intersection(va.begin(), va.end(), vb.begin(), vb.end(),
                              std::back_inserter(common));
        if (common.size() == 1) pairs.push_back({e[i], e[j]});
      }
    }
    return pairs;
  }
  int64_t CountMerges() const {
    int64_t n = 0;
    for (size_t v = 0; v < vertices_.size(); ++v) {
      if (ends_[v].size() >= 2) n += static_cast<int64_t>(MergesAt(static_cast<int>(v)).size());
    }
    return n;
  }

  Proposal ProposeMerge(Rng& rng) {
    Proposal p;
    p.move = 0;
    // Every (vertex, pair) site, in vertex order.
    std::vector<std::pair<int, std::pair<int, int>>> sites;
    for (size_t v = 0; v < vertices_.size(); ++v) {
      if (ends_[v].size() < 2) continue;
      for (const auto& pr : MergesAt(static_cast<int>(v))) sites.push_back({int(v), pr});
    }
    if (sites.empty()) {
      p.feasible = false;
      return p;
    }
    const auto& [v, pr] = sites[rng.UniformInt(uint64_t(sites.size()))];
    const int64_t n_merge = static_cast<int64_t>(sites.size());
    Curve a = RemoveCurve(pr.first);
    Curve b = RemoveCurve(pr.second);
    // Join at v: a ends there (reversed if needed), b starts there.
    std::vector<int> pa = a.path, pb = b.path;
    if (pa.front() == v) std::reverse(pa.begin(), pa.end());
    if (pb.back() == v) std::reverse(pb.begin(), pb.end());
    std::vector<int> joined = pa;
    joined.insert(joined.end(), pb.begin() + 1, pb.end());
    const double before = CurveEnergy(a) + CurveEnergy(b);
    undo_removed_ = {std::move(a), std::move(b)};
    Curve c = MakeCurve(std::move(joined));
    const double after = CurveEnergy(c);
    undo_added_ = {AddCurve(std::move(c))};
    energy_ += after - before;
    p.delta_energy = after - before;
    // Reverse: a split of the merged curve at v, one of `interior_` sites.
    p.log_proposal_ratio = std::log(double(n_merge)) - std::log(double(interior_));
    return p;
  }

  Proposal ProposeSplit(Rng& rng) {
    Proposal p;
    p.move = 1;
    if (interior_ == 0) {
      p.feasible = false;
      return p;
    }
    const int64_t n_split = interior_;
    // The k-th interior vertex over curves in id order.
    int64_t k = static_cast<int64_t>(rng.UniformInt(uint64_t(n_split)));
    int id = -1;
    int at = -1;
    for (const auto& [cid, c] : curves_) {
      const int64_t m = static_cast<int64_t>(c.path.size()) - 2;
      if (k < m) {
        id = cid;
        at = static_cast<int>(k) + 1;
        break;
      }
      k -= m;
    }
    CHECK_GE(id, 0);
    Curve c = RemoveCurve(id);
    std::vector<int> first(c.path.begin(), c.path.begin() + at + 1);
    std::vector<int> second(c.path.begin() + at, c.path.end());
    const double before = CurveEnergy(c);
    undo_removed_ = {std::move(c)};
    Curve x = MakeCurve(std::move(first)), y = MakeCurve(std::move(second));
    const double after = CurveEnergy(x) + CurveEnergy(y);
    undo_added_ = {AddCurve(std::move(x)), AddCurve(std::move(y))};
    energy_ += after - before;
    p.delta_energy = after - before;
    // Reverse: the merge of the two halves, one of the merge sites now.
    p.log_proposal_ratio = std::log(double(n_split)) - std::log(double(CountMerges()));
    return p;
  }

  std::vector<Vec2> vertices_;
  CurveNetworkOptions options_;
  std::map<int, Curve> curves_;           // by id: a deterministic order
  std::vector<std::vector<int>> ends_;    // curve ids ending at each vertex
  int64_t interior_ = 0;                  // Σ (path length − 2): split sites
  int next_id_ = 0;
  double energy_ = 0;
  double undo_energy_ = 0;
  std::vector<Curve> undo_removed_;
  std::vector<int> undo_added_;
};

}  // namespace

CurveNetwork GroupIntoCurves(const std::vector<Polyline>& lines,
                             const CurveNetworkOptions& options, Rng& rng) {
  // Vertices by exact position: chained polylines share their junction
  // points bit for bit.
  std::map<std::pair<double, double>, int> index;
  std::vector<Vec2> vertices;
  std::vector<std::pair<int, int>> edges;
  auto id = [&](const Vec2& p) {
    auto [it, inserted] = index.emplace(std::make_pair(p.x(), p.y()), int(vertices.size()));
    if (inserted) vertices.push_back(p);
    return it->second;
  };
  for (const Polyline& l : lines) {
    const size_t n = l.points.size();
    for (size_t i = 0; i + 1 < n + (l.closed ? 1 : 0); ++i) {
      const int a = id(l.points[i]), b = id(l.points[(i + 1) % n]);
      if (a != b) edges.push_back({a, b});
    }
  }
  CurveNetwork out;
  if (edges.empty()) return out;
  CurveModel model(vertices, edges, options);
  const int64_t steps = static_cast<int64_t>(options.proposals_per_edge) * edges.size();
  const double rate =
      GeometricRateForSteps(options.initial_temperature, options.final_temperature, steps);
  double t = options.initial_temperature;
  double best = model.Energy();
  CurveModel::Snapshot best_state = model.Save();
  for (int64_t i = 0; i < steps; ++i, t *= rate) {
    Step(model, t, rng, nullptr);
    if (model.Energy() < best - 1e-12) {
      best = model.Energy();
      best_state = model.Save();
    }
  }
  for (const auto& c : best_state) {
    out.curves.push_back(c.bezier);
    out.fidelity_px2 += c.residual;
  }
  out.energy = best;
  return out;
}

DppSketchOptions::DppSketchOptions() = default;

Status DppSketchOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(lines.Check());
  return curves.Check();
}

StatusOr<DppSketch> VectorizeByDpp(const cv::Mat& image, const DppSketchOptions& options,
                                   ParallelExecutor& executor,
                                   const TemperingCallback& callback, RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  // Checked here too, so that the message names this command, not the
  // line-network stage it runs first.
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp sketch", 8));
  RunSummary run;
  StatusOr<LineNetwork> lines =
      ExtractLineNetwork(image, options.lines, executor, callback, &run);
  if (!lines.ok()) return lines.status();
  DppSketch out;
  out.lines = *lines;
  // Its own stream: the curve stage must not shift the line stage's draws.
  constexpr uint64_t kCurveStream = 0x4355525645ULL;  // "CURVE"
  Rng rng(StreamKey{options.lines.anneal.seed, options.lines.anneal.image_id, 0, 0, kCurveStream});
  out.network = GroupIntoCurves(out.lines.lines, options.curves, rng);
  out.energy = run.best_energy + options.curves.epsilon * out.network.energy;
  if (summary) *summary = run;
  return out;
}

}  // namespace parsimony::models::dpp
