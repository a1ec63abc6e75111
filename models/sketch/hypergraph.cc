// ---------------------------------------------------------------------------
// Hypergraph exploration (thesis 4.1.2, 4.1.3, 4.2.1): energy eq. 4.2-4.4 and
// the merge/split, degree switch and overlap/dissociation operators.
// ---------------------------------------------------------------------------
#include "models/sketch/hypergraph.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <glog/logging.h>

namespace parsimony::models::sketch {
namespace {

enum Move { kMerge = 0, kSplit = 1, kDegree = 2, kOverlap = 3, kDissociate = 4 };

std::vector<OrientedEdge> Reversed(const std::vector<OrientedEdge>& edges) {
  std::vector<OrientedEdge> out(edges.rbegin(), edges.rend());
  for (auto& e : out) e.reversed = !e.reversed;
  return out;
}

Proposal Infeasible(int move) {
  Proposal p;
  p.move = move;
  p.feasible = false;
  return p;
}

}  // namespace

Status EnergyOptions::Check() const {
  std::ostringstream err;
  if (!(lambda >= 0 && lambda <= 1)) {
    err << "EnergyOptions.lambda = " << lambda << " must be in [0, 1]";
  } else if (!(mu >= 0)) {
    err << "EnergyOptions.mu = " << mu << " must be >= 0";
  } else if (!(degree_proposal_temperature > 0)) {
    err << "EnergyOptions.degree_proposal_temperature = " << degree_proposal_temperature
        << " must be > 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

std::shared_ptr<const HypergraphProblem> MakeProblem(const TopoGraph& graph,
                                                     const EnergyOptions& energy,
                                                     const Constraints& constraints,
                                                     double max_thickness_px) {
  auto p = std::make_shared<HypergraphProblem>();
  p->graph = &graph;
  p->energy = energy;
  p->constraints = constraints;
  const int num_edges = static_cast<int>(graph.edges.size());
  p->moments.reserve(num_edges);
  for (int e = 0; e < num_edges; ++e) {
    p->moments.push_back(ComputeMoments(graph.edges[e].pixels, max_thickness_px,
                                        JunctionTrimWeights(graph, e)));
  }
  p->node_edges.assign(graph.nodes.size(), {});
  for (int e = 0; e < num_edges; ++e) {
    p->node_edges[graph.edges[e].from].push_back({e, 0});
    p->node_edges[graph.edges[e].to].push_back({e, 1});
  }
  p->frozen_edge.assign(num_edges, false);
  for (int e : constraints.frozen) {
    if (e >= 0 && e < num_edges) p->frozen_edge[e] = true;
  }
  p->edge_merge_groups.assign(num_edges, {});
  for (size_t g = 0; g < constraints.merge_groups.size(); ++g) {
    for (int e : constraints.merge_groups[g]) {
      if (e >= 0 && e < num_edges) p->edge_merge_groups[e].push_back(static_cast<int>(g));
    }
  }
  p->edge_split_partners.assign(num_edges, {});
  for (const auto& [a, b] : constraints.split_pairs) {
    if (a < 0 || b < 0 || a >= num_edges || b >= num_edges) continue;
    p->edge_split_partners[a].push_back(b);
    p->edge_split_partners[b].push_back(a);
  }
  return p;
}

HypergraphModel::HypergraphModel(std::shared_ptr<const HypergraphProblem> problem,
                                 const std::vector<HyperEdge>& initial)
    : problem_(std::move(problem)) {
  Restore(initial);
}

DotEnergy DotEnergyOf(double area_px, const EnergyOptions& energy) {
  DotEnergy e;
  e.keep = energy.lambda * (1 + energy.mu);
  e.drop = (1 - energy.lambda) * area_px / M_PI;
  return e;
}

double HypergraphModel::HyperedgeEnergy(const std::array<double, 4>& mse,
                                        int degree) const {
  const EnergyOptions& o = problem_->energy;
  return (1 - o.lambda) * mse[degree] + o.lambda * (1 + o.mu * degree);
}

double HypergraphModel::HyperedgeEnergy(const Slot& s) const {
  return HyperedgeEnergy(s.mse, s.h.degree);
}

void HypergraphModel::ComputeEnds(const HyperEdge& h, int* start, int* end) const {
  const auto& edges = problem_->graph->edges;
  const OrientedEdge& f = h.edges.front();
  const OrientedEdge& b = h.edges.back();
  *start = f.reversed ? edges[f.edge].to : edges[f.edge].from;
  *end = b.reversed ? edges[b.edge].from : edges[b.edge].to;
}

int HypergraphModel::AddHyperedge(HyperEdge h, const std::array<double, 4>& mse) {
  int id;
  if (!free_slots_.empty()) {
    id = free_slots_.back();
    free_slots_.pop_back();
  } else {
    id = static_cast<int>(slots_.size());
    slots_.emplace_back();
  }
  Slot& s = slots_[id];
  s.h = std::move(h);
  s.mse = mse;
  s.alive = true;
  ComputeEnds(s.h, &s.start_node, &s.end_node);
  s.active_pos = static_cast<int>(active_.size());
  active_.push_back(id);
  node_ends_[s.start_node].push_back({id, 0});
  node_ends_[s.end_node].push_back({id, 1});
  for (const auto& e : s.h.edges) ++coverage_[e.edge];
  return id;
}

void HypergraphModel::RemoveHyperedge(int id) {
  Slot& s = slots_[id];
  CHECK(s.alive);
  for (const auto& e : s.h.edges) --coverage_[e.edge];
  for (int which = 0; which < 2; ++which) {
    auto& ends = node_ends_[which == 0 ? s.start_node : s.end_node];
    auto it = std::find(ends.begin(), ends.end(), std::make_pair(id, which));
    DCHECK(it != ends.end());
    ends.erase(it);
  }
  const int pos = s.active_pos;
  active_[pos] = active_.back();
  slots_[active_[pos]].active_pos = pos;
  active_.pop_back();
  s.alive = false;
  s.active_pos = -1;
  free_slots_.push_back(id);
}

double HypergraphModel::DegreeProbability(const std::array<double, 4>& mse,
                                          int degree) const {
  return std::exp(LogDegreeProbability(mse, degree));
}

double HypergraphModel::LogDegreeProbability(const std::array<double, 4>& mse,
                                             int degree) const {
  // Log-softmax, shifted by the minimum: (1 - λ) mse / τ easily exceeds the
  // range of exp(), and a probability that underflows to 0 would make a
  // proposal ratio -inf or NaN.
  const double tau = problem_->energy.degree_proposal_temperature;
  double e[4], lo = 1e300;
  for (int d = 1; d <= 3; ++d) {
    e[d] = HyperedgeEnergy(mse, d);
    lo = std::min(lo, e[d]);
  }
  double z = 0;
  for (int d = 1; d <= 3; ++d) z += std::exp(-(e[d] - lo) / tau);
  return -(e[degree] - lo) / tau - std::log(z);
}

int HypergraphModel::DrawDegree(const std::array<double, 4>& mse, Rng& rng,
                                double* log_prob) const {
  const double u = rng.Uniform();
  double acc = 0;
  for (int d = 1; d <= 3; ++d) {
    acc += DegreeProbability(mse, d);
    if (u < acc || d == 3) {
      *log_prob = LogDegreeProbability(mse, d);
      return d;
    }
  }
  return 3;
}

bool HypergraphModel::ContainsEdge(const HyperEdge& h, int edge) const {
  for (const auto& e : h.edges) {
    if (e.edge == edge) return true;
  }
  return false;
}

bool HypergraphModel::TouchesFrozen(const HyperEdge& h) const {
  for (const auto& e : h.edges) {
    if (problem_->frozen_edge[e.edge]) return true;
  }
  return false;
}

bool HypergraphModel::SatisfiesConstraints(const std::vector<int>& removed,
                                           const std::vector<HyperEdge>& added) const {
  const Constraints& c = problem_->constraints;
  // Split: no new hyperedge holds both segments of a pair.
  for (const HyperEdge& h : added) {
    for (const auto& e : h.edges) {
      for (int partner : problem_->edge_split_partners[e.edge]) {
        if (ContainsEdge(h, partner)) return false;
      }
    }
  }
  // Merge: a group held by a removed hyperedge must stay held by one.
  auto holds = [&](const HyperEdge& h, int g) {
    for (int e : c.merge_groups[g]) {
      if (!ContainsEdge(h, e)) return false;
    }
    return true;
  };
  for (int id : removed) {
    const HyperEdge& h = slots_[id].h;
    std::vector<int> groups;
    for (const auto& e : h.edges) {
      for (int g : problem_->edge_merge_groups[e.edge]) groups.push_back(g);
    }
    for (int g : groups) {
      if (!holds(h, g)) continue;
      bool kept = false;
      for (const HyperEdge& a : added) kept = kept || holds(a, g);
      for (size_t i = 0; i < active_.size() && !kept; ++i) {
        const int other = active_[i];
        if (std::find(removed.begin(), removed.end(), other) != removed.end()) continue;
        kept = holds(slots_[other].h, g);
      }
      if (!kept) return false;
    }
  }
  return true;
}

double HypergraphModel::Apply(const std::vector<int>& removed, std::vector<HyperEdge> added,
                              std::vector<std::array<double, 4>> added_mse) {
  undo_removed_.clear();
  undo_added_.clear();
  undo_energy_ = energy_;
  double delta = 0;
  for (int id : removed) {
    delta -= HyperedgeEnergy(slots_[id]);
    undo_removed_.push_back({slots_[id].h, slots_[id].mse});
  }
  for (size_t i = 0; i < added.size(); ++i) delta += HyperedgeEnergy(added_mse[i], added[i].degree);
  for (int id : removed) RemoveHyperedge(id);
  for (size_t i = 0; i < added.size(); ++i) {
    undo_added_.push_back(AddHyperedge(std::move(added[i]), added_mse[i]));
  }
  energy_ += delta;
  return delta;
}

void HypergraphModel::Accept() {
  undo_removed_.clear();
  undo_added_.clear();
}

void HypergraphModel::Reject() {
  for (int id : undo_added_) RemoveHyperedge(id);
  for (auto& [h, mse] : undo_removed_) AddHyperedge(std::move(h), mse);
  undo_removed_.clear();
  undo_added_.clear();
  energy_ = undo_energy_;
}

Proposal HypergraphModel::Propose(Rng& rng) {
  // Three operator types with equal probability, each direction with 1/2:
  // the selection probabilities cancel in every ratio.
  const int type = static_cast<int>(rng.UniformInt(uint64_t{3}));
  const bool forward = rng.Uniform() < 0.5;
  switch (type) {
    case 0: return forward ? ProposeMerge(rng) : ProposeSplit(rng);
    case 1: return ProposeDegree(rng);
    default: return forward ? ProposeOverlap(rng) : ProposeDissociation(rng);
  }
}

Proposal HypergraphModel::ProposeMerge(Rng& rng) {
  const int num = static_cast<int>(active_.size());
  if (num < 2) return Infeasible(kMerge);
  const int id = active_[rng.UniformInt(uint64_t(num))];
  const int end = static_cast<int>(rng.UniformInt(uint64_t{2}));
  const Slot& s = slots_[id];
  const int v = end == 0 ? s.start_node : s.end_node;
  const int k = EndsAt(v);
  if (k < 2) return Infeasible(kMerge);
  int pick = static_cast<int>(rng.UniformInt(uint64_t(k - 1)));
  std::pair<int, int> other{-1, -1};
  for (const auto& entry : node_ends_[v]) {
    if (entry == std::make_pair(id, end)) continue;
    if (pick-- == 0) {
      other = entry;
      break;
    }
  }
  const int id2 = other.first;
  if (id2 == id) return Infeasible(kMerge);
  const Slot& s2 = slots_[id2];
  if (TouchesFrozen(s.h) || TouchesFrozen(s2.h)) return Infeasible(kMerge);
  std::vector<OrientedEdge> a = end == 1 ? s.h.edges : Reversed(s.h.edges);
  const std::vector<OrientedEdge> b = other.second == 0 ? s2.h.edges : Reversed(s2.h.edges);
  for (const auto& x : a) {
    for (const auto& y : b) {
      if (x.edge == y.edge) return Infeasible(kMerge);  // would repeat an edge
    }
  }
  a.insert(a.end(), b.begin(), b.end());
  HyperEdge merged;
  merged.edges = std::move(a);
  std::array<double, 4> mse;
  FitErrorsAllDegrees(merged.edges, problem_->moments, &mse);
  double log_q_degree = 0;
  merged.degree = DrawDegree(mse, rng, &log_q_degree);
  if (!SatisfiesConstraints({id, id2}, {merged})) return Infeasible(kMerge);

  const int len = static_cast<int>(merged.edges.size());
  const double log_forward = log_q_degree - std::log(double(num)) - std::log(double(k - 1));
  const double log_reverse = -std::log(double(num - 1)) - std::log(double(len - 1)) +
                             LogDegreeProbability(s.mse, s.h.degree) +
                             LogDegreeProbability(s2.mse, s2.h.degree);
  Proposal p;
  p.move = kMerge;
  p.log_proposal_ratio = log_reverse - log_forward;
  p.delta_energy = Apply({id, id2}, {std::move(merged)}, {mse});
  return p;
}

Proposal HypergraphModel::ProposeSplit(Rng& rng) {
  const int num = static_cast<int>(active_.size());
  if (num < 1) return Infeasible(kSplit);
  const int id = active_[rng.UniformInt(uint64_t(num))];
  const Slot& s = slots_[id];
  const int len = static_cast<int>(s.h.edges.size());
  if (len < 2 || TouchesFrozen(s.h)) return Infeasible(kSplit);
  const int cut = 1 + static_cast<int>(rng.UniformInt(uint64_t(len - 1)));
  HyperEdge h1, h2;
  h1.edges.assign(s.h.edges.begin(), s.h.edges.begin() + cut);
  h2.edges.assign(s.h.edges.begin() + cut, s.h.edges.end());
  std::array<double, 4> mse1, mse2;
  FitErrorsAllDegrees(h1.edges, problem_->moments, &mse1);
  FitErrorsAllDegrees(h2.edges, problem_->moments, &mse2);
  double log_q1 = 0, log_q2 = 0;
  h1.degree = DrawDegree(mse1, rng, &log_q1);
  h2.degree = DrawDegree(mse2, rng, &log_q2);
  if (!SatisfiesConstraints({id}, {h1, h2})) return Infeasible(kSplit);
  int v_start, v;
  ComputeEnds(h1, &v_start, &v);
  const int k_after = EndsAt(v) + 2;
  const double log_forward = -std::log(double(num)) - std::log(double(len - 1)) +
                             log_q1 + log_q2;
  const double log_reverse = LogDegreeProbability(s.mse, s.h.degree) -
                             std::log(double(num + 1)) - std::log(double(k_after - 1));
  Proposal p;
  p.move = kSplit;
  p.log_proposal_ratio = log_reverse - log_forward;
  p.delta_energy = Apply({id}, {std::move(h1), std::move(h2)}, {mse1, mse2});
  return p;
}

Proposal HypergraphModel::ProposeDegree(Rng& rng) {
  const int num = static_cast<int>(active_.size());
  if (num < 1) return Infeasible(kDegree);
  const int id = active_[rng.UniformInt(uint64_t(num))];
  const Slot& s = slots_[id];
  if (TouchesFrozen(s.h)) return Infeasible(kDegree);
  // Uniform over the two other degrees: symmetric.
  int d = 1 + static_cast<int>(rng.UniformInt(uint64_t{2}));
  if (d >= s.h.degree) ++d;
  HyperEdge h = s.h;
  h.degree = d;
  const std::array<double, 4> mse = s.mse;
  Proposal p;
  p.move = kDegree;
  p.delta_energy = Apply({id}, {std::move(h)}, {mse});
  return p;
}

Proposal HypergraphModel::ProposeOverlap(Rng& rng) {
  // Half of the overlap proposals extend a hyperedge by an adjacent edge;
  // the other half add a one-edge hyperedge on an edge that is already
  // covered (the reverse of dissociating a hyperedge's last edge, which
  // deletes it: without that pair a hyperedge covered entirely by others
  // could never disappear).
  if (rng.Uniform() < 0.5) return ProposeDuplicate(rng);
  const int num = static_cast<int>(active_.size());
  if (num < 1) return Infeasible(kOverlap);
  const int id = active_[rng.UniformInt(uint64_t(num))];
  const int end = static_cast<int>(rng.UniformInt(uint64_t{2}));
  const Slot& s = slots_[id];
  if (TouchesFrozen(s.h)) return Infeasible(kOverlap);
  const int v = end == 0 ? s.start_node : s.end_node;
  const OrientedEdge& tip = end == 0 ? s.h.edges.front() : s.h.edges.back();
  // The graph edge-end through which the hyperedge arrives at v.
  const int tip_endpoint = end == 1 ? (tip.reversed ? 0 : 1) : (tip.reversed ? 1 : 0);
  const auto& incident = problem_->node_edges[v];
  const int deg = static_cast<int>(incident.size());
  if (deg < 2) return Infeasible(kOverlap);
  int pick = static_cast<int>(rng.UniformInt(uint64_t(deg - 1)));
  std::pair<int, int> chosen{-1, -1};
  for (const auto& entry : incident) {
    if (entry == std::make_pair(tip.edge, tip_endpoint)) continue;
    if (pick-- == 0) {
      chosen = entry;
      break;
    }
  }
  const int e = chosen.first;
  if (ContainsEdge(s.h, e) || problem_->frozen_edge[e]) return Infeasible(kOverlap);
  HyperEdge h = s.h;
  if (end == 1) {
    h.edges.push_back({e, chosen.second == 1});  // leaves v
  } else {
    h.edges.insert(h.edges.begin(), OrientedEdge{e, chosen.second == 0});  // enters v
  }
  std::array<double, 4> mse;
  FitErrorsAllDegrees(h.edges, problem_->moments, &mse);
  if (!SatisfiesConstraints({id}, {h})) return Infeasible(kOverlap);
  Proposal p;
  p.move = kOverlap;
  // Forward: 1/2 (extend) * 1/(2H) * 1/(deg - 1); reverse: 1/(2H).
  p.log_proposal_ratio = std::log(2.0 * (deg - 1));
  p.delta_energy = Apply({id}, {std::move(h)}, {mse});
  return p;
}

Proposal HypergraphModel::ProposeDuplicate(Rng& rng) {
  const int num_edges = static_cast<int>(problem_->graph->edges.size());
  const int e = static_cast<int>(rng.UniformInt(uint64_t(num_edges)));
  if (problem_->frozen_edge[e]) return Infeasible(kOverlap);
  HyperEdge h;
  h.edges = {{e, false}};
  std::array<double, 4> mse;
  FitErrorsAllDegrees(h.edges, problem_->moments, &mse);
  double log_q_degree = 0;
  h.degree = DrawDegree(mse, rng, &log_q_degree);
  if (!SatisfiesConstraints({}, {h})) return Infeasible(kOverlap);
  const int num = static_cast<int>(active_.size());
  Proposal p;
  p.move = kOverlap;
  // Forward: 1/2 * 1/E * q(d); reverse (delete it): 1/(H + 1).
  p.log_proposal_ratio = -std::log(double(num + 1)) + std::log(2.0 * num_edges) - log_q_degree;
  p.delta_energy = Apply({}, {std::move(h)}, {mse});
  return p;
}

Proposal HypergraphModel::ProposeDissociation(Rng& rng) {
  const int num = static_cast<int>(active_.size());
  if (num < 1) return Infeasible(kDissociate);
  const int id = active_[rng.UniformInt(uint64_t(num))];
  const int end = static_cast<int>(rng.UniformInt(uint64_t{2}));
  const Slot& s = slots_[id];
  if (TouchesFrozen(s.h)) return Infeasible(kDissociate);
  const OrientedEdge tip = end == 0 ? s.h.edges.front() : s.h.edges.back();
  if (coverage_[tip.edge] < 2) return Infeasible(kDissociate);
  if (s.h.edges.size() == 1) {
    // Its only edge is covered elsewhere: the hyperedge disappears. Either
    // end leads here, so forward is 1/H; reverse (ProposeDuplicate) is
    // 1/2 * 1/E * q(d).
    if (!SatisfiesConstraints({id}, {})) return Infeasible(kDissociate);
    const int num_edges = static_cast<int>(problem_->graph->edges.size());
    Proposal p;
    p.move = kDissociate;
    p.log_proposal_ratio = LogDegreeProbability(s.mse, s.h.degree) -
                           std::log(2.0 * num_edges) + std::log(double(num));
    p.delta_energy = Apply({id}, {}, {});
    return p;
  }
  HyperEdge h = s.h;
  if (end == 1) {
    h.edges.pop_back();
  } else {
    h.edges.erase(h.edges.begin());
  }
  int start, stop;
  ComputeEnds(h, &start, &stop);
  const int v = end == 0 ? start : stop;
  const int deg = static_cast<int>(problem_->node_edges[v].size());
  std::array<double, 4> mse;
  FitErrorsAllDegrees(h.edges, problem_->moments, &mse);
  if (!SatisfiesConstraints({id}, {h})) return Infeasible(kDissociate);
  Proposal p;
  p.move = kDissociate;
  // Forward: 1/(2H); reverse (extend): 1/2 * 1/(2H) * 1/(deg - 1).
  p.log_proposal_ratio = -std::log(2.0 * std::max(1, deg - 1));
  p.delta_energy = Apply({id}, {std::move(h)}, {mse});
  return p;
}

HypergraphModel::Snapshot HypergraphModel::Save() const {
  Snapshot out;
  out.reserve(active_.size());
  // Slot order, not active order: a snapshot is then a canonical function of
  // the state's history, whatever the swap-removals did.
  for (size_t id = 0; id < slots_.size(); ++id) {
    if (slots_[id].alive) out.push_back(slots_[id].h);
  }
  return out;
}

void HypergraphModel::Restore(const Snapshot& snapshot) {
  slots_.clear();
  free_slots_.clear();
  active_.clear();
  node_ends_.assign(problem_->graph->nodes.size(), {});
  coverage_.assign(problem_->graph->edges.size(), 0);
  energy_ = 0;
  for (const HyperEdge& h : snapshot) {
    std::array<double, 4> mse;
    FitErrorsAllDegrees(h.edges, problem_->moments, &mse);
    const int id = AddHyperedge(h, mse);
    energy_ += HyperedgeEnergy(slots_[id]);
  }
  undo_removed_.clear();
  undo_added_.clear();
}

double HypergraphModel::RecomputeEnergy() const {
  double e = 0;
  for (size_t id = 0; id < slots_.size(); ++id) {
    if (!slots_[id].alive) continue;
    std::array<double, 4> mse;
    FitErrorsAllDegrees(slots_[id].h.edges, problem_->moments, &mse);
    e += HyperedgeEnergy(mse, slots_[id].h.degree);
  }
  return e;
}

HypergraphModel::Terms HypergraphModel::EnergyTerms() const {
  Terms t;
  for (int id : active_) {
    const Slot& s = slots_[id];
    t.fidelity += s.mse[s.h.degree];
    t.simplicity += 1 + problem_->energy.mu * s.h.degree;
  }
  return t;
}

bool HypergraphModel::IsConsistent() const {
  const auto& edges = problem_->graph->edges;
  std::vector<int> coverage(edges.size(), 0);
  for (int id : active_) {
    const HyperEdge& h = slots_[id].h;
    if (h.edges.empty() || h.degree < 1 || h.degree > 3) return false;
    for (size_t i = 0; i < h.edges.size(); ++i) {
      ++coverage[h.edges[i].edge];
      for (size_t j = i + 1; j < h.edges.size(); ++j) {
        if (h.edges[i].edge == h.edges[j].edge) return false;
      }
      if (i > 0) {
        const OrientedEdge& a = h.edges[i - 1];
        const OrientedEdge& b = h.edges[i];
        const int a_end = a.reversed ? edges[a.edge].from : edges[a.edge].to;
        const int b_start = b.reversed ? edges[b.edge].to : edges[b.edge].from;
        if (a_end != b_start) return false;
      }
    }
  }
  for (size_t e = 0; e < edges.size(); ++e) {
    if (coverage[e] < 1 || coverage[e] != coverage_[e]) return false;
  }
  size_t ends = 0;
  for (const auto& list : node_ends_) ends += list.size();
  if (ends != 2 * active_.size()) return false;
  const double full = RecomputeEnergy();
  return std::fabs(full - energy_) <= 1e-9 * std::max(1.0, std::fabs(full));
}

}  // namespace parsimony::models::sketch
