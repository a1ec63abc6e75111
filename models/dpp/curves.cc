// ---------------------------------------------------------------------------
// Curve networks on the active edges of a Delaunay point process (thesis
// 6.3.2, eq. 6.11-6.12).
// ---------------------------------------------------------------------------
#include "models/dpp/curves.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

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
      : vertices_(std::move(vertices)),
        options_(options),
        ends_(vertices_.size()),
        through_(vertices_.size()),
        stamp_(vertices_.size(), 0) {
    neighbours_.resize(vertices_.size());
    edge_of_.resize(vertices_.size());
    for (const auto& [a, b] : edges) {
      const int e = static_cast<int>(cover_.size());
      cover_.push_back(0);
      neighbours_[a].push_back(b);
      edge_of_[a].push_back(e);
      neighbours_[b].push_back(a);
      edge_of_[b].push_back(e);
    }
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
    const double u = rng.Uniform();
    if (u < 0.3) return ProposeMerge(rng);
    if (u < 0.6) return ProposeSplit(rng);
    if (u < 0.8) return ProposeReconnect(rng);
    return ProposeEndMove(rng, /*extend=*/u < 0.9);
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
    // The chain proposes the same paths again and again (a split undone by
    // a merge, a rejected move retried): fits are kept per path, in one
    // orientation, and reversed for the other.
    const bool reversed = c.path.back() < c.path.front();
    std::vector<int> key = c.path;
    if (reversed) std::reverse(key.begin(), key.end());
    auto it = fits_.find(key);
    if (it == fits_.end()) {
      if (fits_.size() >= kMaxCachedFits) fits_.clear();
      Fit fit;
      std::vector<Vec2> pts;
      pts.reserve(key.size());
      for (int v : key) pts.push_back(vertices_[v]);
      fit.bezier = FitCubic(pts, &fit.residual);
      it = fits_.emplace(std::move(key), std::move(fit)).first;
    }
    c.residual = it->second.residual;
    c.bezier = it->second.bezier;
    if (reversed) {
      std::vector<Vec2>& cp = c.bezier.mutable_control_points();
      std::reverse(cp.begin(), cp.end());
    }
    return c;
  }
  struct Fit {
    Bezier bezier;
    double residual = 0;
  };
  struct PathHash {
    size_t operator()(const std::vector<int>& path) const {
      uint64_t h = 1469598103934665603ULL;  // FNV-1a over the vertex ids
      for (int v : path) h = (h ^ static_cast<uint32_t>(v)) * 1099511628211ULL;
      return static_cast<size_t>(h);
    }
  };
  static constexpr size_t kMaxCachedFits = 1 << 18;
  mutable std::unordered_map<std::vector<int>, Fit, PathHash> fits_;
  int AddCurve(Curve c) {
    const int id = next_id_++;
    for (int v : {c.path.front(), c.path.back()}) {
      ends_[v].push_back(id);
      if (ends_[v].size() == 2) merge_vertices_.insert(v);
    }
    interior_ += static_cast<int64_t>(c.path.size()) - 2;
    for (size_t i = 1; i + 1 < c.path.size(); ++i) through_[c.path[i]].push_back(id);
    for (size_t i = 0; i + 1 < c.path.size(); ++i) ++cover_[EdgeIndex(c.path[i], c.path[i + 1])];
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
      if (e.size() == 1) merge_vertices_.erase(v);
    }
    interior_ -= static_cast<int64_t>(c.path.size()) - 2;
    for (size_t i = 1; i + 1 < c.path.size(); ++i) {
      auto& t = through_[c.path[i]];
      t.erase(std::find(t.begin(), t.end(), id));
    }
    for (size_t i = 0; i + 1 < c.path.size(); ++i) --cover_[EdgeIndex(c.path[i], c.path[i + 1])];
    return c;
  }
  // Pairs of curves ending at v whose union is a simple path (they share
  // no vertex but v).
  std::vector<std::pair<int, int>> MergesAt(int v) const {
    std::vector<int> e = ends_[v];
    std::sort(e.begin(), e.end());
    std::vector<std::pair<int, int>> pairs;
    for (size_t i = 0; i < e.size(); ++i) {
      const Curve& a = curves_.at(e[i]);
      ++stamp_id_;
      for (int u : a.path) stamp_[u] = stamp_id_;
      for (size_t j = i + 1; j < e.size(); ++j) {
        const Curve& b = curves_.at(e[j]);
        int common = 0;
        for (int u : b.path) common += stamp_[u] == stamp_id_;
        if (common == 1) pairs.push_back({e[i], e[j]});
      }
    }
    return pairs;
  }
  int64_t CountMerges() const {
    int64_t n = 0;
    for (int v : merge_vertices_) n += static_cast<int64_t>(MergesAt(v).size());
    return n;
  }

  Proposal ProposeMerge(Rng& rng) {
    Proposal p;
    p.move = 0;
    // Every (vertex, pair) site, in vertex order.
    std::vector<std::pair<int, std::pair<int, int>>> sites;
    for (int v : merge_vertices_) {
      for (const auto& pr : MergesAt(v)) sites.push_back({v, pr});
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

  // Reconnection at a junction: a curve A passing through v and a curve B
  // ending there; A is cut at v and one of its halves continues into B
  // (a T-junction's stem and its bar exchange a half). Sites (v, A, B,
  // half) number Σ_v |through_v|·|ends_v|·2 and the move leaves every
  // vertex's counts as they were, so it is its own reverse with a
  // proposal ratio of 1; a site whose join would repeat a vertex is
  // infeasible.
  Proposal ProposeReconnect(Rng& rng) {
    Proposal p;
    p.move = 2;
    int64_t sites = 0;
    for (size_t v = 0; v < vertices_.size(); ++v) {
      sites += static_cast<int64_t>(through_[v].size() * ends_[v].size()) * 2;
    }
    if (sites == 0) {
      p.feasible = false;
      return p;
    }
    int64_t k = static_cast<int64_t>(rng.UniformInt(uint64_t(sites)));
    int v = 0;
    for (;; ++v) {
      const int64_t here = static_cast<int64_t>(through_[v].size() * ends_[v].size()) * 2;
      if (k < here) break;
      k -= here;
    }
    const int half = static_cast<int>(k % 2);
    k /= 2;
    const int a_id = through_[v][k / static_cast<int64_t>(ends_[v].size())];
    const int b_id = ends_[v][k % static_cast<int64_t>(ends_[v].size())];
    const Curve& a = curves_.at(a_id);
    const Curve& b = curves_.at(b_id);
    const size_t at = std::find(a.path.begin(), a.path.end(), v) - a.path.begin();
    // The half that joins B runs from its far end to v; B from v on.
    std::vector<int> joined, rest;
    if (half == 0) {
      joined.assign(a.path.begin(), a.path.begin() + at + 1);
      rest.assign(a.path.begin() + at, a.path.end());
    } else {
      joined.assign(a.path.rbegin(), a.path.rend() - at);
      rest.assign(a.path.rbegin() + (a.path.size() - 1 - at), a.path.rend());
    }
    std::vector<int> pb = b.path;
    if (pb.back() == v) std::reverse(pb.begin(), pb.end());
    std::vector<int> seen = joined;
    seen.insert(seen.end(), pb.begin() + 1, pb.end());
    std::vector<int> sorted = seen;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
      p.feasible = false;
      return p;
    }
    Curve ca = RemoveCurve(a_id);
    Curve cb = RemoveCurve(b_id);
    const double before = CurveEnergy(ca) + CurveEnergy(cb);
    undo_removed_ = {std::move(ca), std::move(cb)};
    Curve x = MakeCurve(std::move(seen)), y = MakeCurve(std::move(rest));
    const double after = CurveEnergy(x) + CurveEnergy(y);
    undo_added_ = {AddCurve(std::move(x)), AddCurve(std::move(y))};
    energy_ += after - before;
    p.delta_energy = after - before;
    p.log_proposal_ratio = 0;
    return p;
  }

  // The index of edge ab (a vertex has a handful of edges: a scan).
  int EdgeIndex(int a, int b) const {
    const std::vector<int>& n = neighbours_[a];
    for (size_t k = 0; k < n.size(); ++k) {
      if (n[k] == b) return edge_of_[a][k];
    }
    LOG(FATAL) << "no edge " << a << "-" << b;
    return -1;
  }
  int Cover(int a, int b) const { return cover_[EdgeIndex(a, b)]; }

  // Curve sets per edge (thesis 6.3.2: a mark is a set of curve indices):
  // a curve may run on over an edge that another curve already covers, so
  // that at a crossing resolved into two junctions joined by a short edge
  // both strokes pass through it. Extend: a curve end takes one more edge,
  // covered by another curve and leading to a vertex not on the curve;
  // retract, its reverse: a curve of >= 2 edges gives back an end edge
  // that another curve also covers.
  struct EndSite {
    int id;
    bool back;     // the curve's last vertex (else its first)
    int to = -1;   // extend: the vertex reached
  };
  std::vector<EndSite> ExtendSites() const {
    std::vector<EndSite> sites;
    for (const auto& [id, c] : curves_) {
      for (bool back : {false, true}) {
        const int v = back ? c.path.back() : c.path.front();
        for (int w : neighbours_[v]) {
          if (Cover(v, w) == 0) continue;
          if (std::find(c.path.begin(), c.path.end(), w) != c.path.end()) continue;
          sites.push_back({id, back, w});
        }
      }
    }
    return sites;
  }
  std::vector<EndSite> RetractSites() const {
    std::vector<EndSite> sites;
    for (const auto& [id, c] : curves_) {
      if (c.path.size() < 3) continue;
      const size_t n = c.path.size();
      if (Cover(c.path[0], c.path[1]) >= 2) sites.push_back({id, false});
      if (Cover(c.path[n - 1], c.path[n - 2]) >= 2) sites.push_back({id, true});
    }
    return sites;
  }
  Proposal ReplaceCurve(int id, std::vector<int> path) {
    Proposal p;
    Curve old = RemoveCurve(id);
    const double before = CurveEnergy(old);
    undo_removed_ = {std::move(old)};
    Curve c = MakeCurve(std::move(path));
    const double after = CurveEnergy(c);
    undo_added_ = {AddCurve(std::move(c))};
    energy_ += after - before;
    p.delta_energy = after - before;
    return p;
  }
  Proposal ProposeEndMove(Rng& rng, bool extend) {
    const int move = extend ? 3 : 4;
    const std::vector<EndSite> sites = extend ? ExtendSites() : RetractSites();
    if (sites.empty()) return Infeasible(move);
    const EndSite site = sites[rng.UniformInt(uint64_t(sites.size()))];
    std::vector<int> path = curves_.at(site.id).path;
    if (extend && site.back) {
      path.push_back(site.to);
    } else if (extend) {
      path.insert(path.begin(), site.to);
    } else if (site.back) {
      path.pop_back();
    } else {
      path.erase(path.begin());
    }
    Proposal p = ReplaceCurve(site.id, std::move(path));
    p.move = move;
    const size_t reverse = extend ? RetractSites().size() : ExtendSites().size();
    p.log_proposal_ratio = std::log(double(sites.size())) - std::log(double(reverse));
    return p;
  }
  static Proposal Infeasible(int move) {
    Proposal p;
    p.move = move;
    p.feasible = false;
    return p;
  }

  std::vector<std::vector<int>> neighbours_;
  std::vector<std::vector<int>> edge_of_;  // the edge index of each neighbour
  std::vector<int> cover_;                 // curves covering each edge
  std::vector<Vec2> vertices_;
  CurveNetworkOptions options_;
  std::map<int, Curve> curves_;           // by id: a deterministic order
  std::vector<std::vector<int>> ends_;    // curve ids ending at each vertex
  std::vector<std::vector<int>> through_; // curve ids passing through each vertex
  std::set<int> merge_vertices_;          // vertices where >= 2 curves end, in order
  mutable std::vector<uint32_t> stamp_;   // MergesAt's marks, by vertex
  mutable uint32_t stamp_id_ = 0;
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
  // Every move updates the energy by its difference; what the chain ends
  // with must equal the sum over its curves (tests read it).
  out.energy_drift = std::fabs(model.Energy() - model.RecomputeEnergy());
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
