#include "models/sketch/explore.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <sstream>

namespace parsimony::models::sketch {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The seam pass's stream, apart from every region's (regions are 1..n).
constexpr uint64_t kSeamTileId = 0x5345414d;  // "SEAM"

TemperingOptions TemperingFor(const ExploreOptions& o, int num_nodes, double start,
                              uint64_t tile_id) {
  TemperingOptions pt;
  pt.num_replicas = o.num_chains;
  pt.min_temperature = start;
  pt.max_temperature = start * (o.num_chains > 1 ? o.hottest_ratio : 1.0);
  pt.proposals_per_round = o.proposals_per_round;
  // Energies here are sums over hundreds of curves, so a fixed ladder is
  // either too wide (no swap is ever accepted) or wasted: adapt it.
  pt.adapt_ladder = o.num_chains > 1;
  pt.adaptation_halflife_rounds = 50;
  pt.target_swap_acceptance = o.target_swap_acceptance;
  pt.cooling.schedule = CoolingOptions::Schedule::kGeometric;
  pt.cooling.rate = std::pow(o.cooling_base, 1.0 / std::max(1, num_nodes));
  pt.cooling.final_temperature = std::min(o.final_temperature, 0.5 * start);
  pt.stop.max_proposals = o.max_proposals;
  pt.stop.max_wall_seconds = o.max_seconds;
  pt.cool_by_wall_time = o.max_seconds > 0;
  pt.seed = o.seed;
  pt.image_id = o.image_id;
  pt.tile_id = tile_id;
  return pt;
}

Exploration Run(std::shared_ptr<const HypergraphProblem> problem,
                const std::vector<HyperEdge>& initial, const ExploreOptions& options,
                double start, uint64_t tile_id, ParallelExecutor& executor,
                const TemperingCallback& callback) {
  const TemperingOptions pt = TemperingFor(
      options, static_cast<int>(problem->graph->nodes.size()), start, tile_id);
  std::vector<HypergraphModel> replicas(options.num_chains, HypergraphModel(problem, initial));
  auto run = RunTempering(replicas, pt, executor, callback);
  Exploration out;
  out.best_state = std::move(run.best_state);
  out.summary = std::move(run.summary);
  return out;
}

// The graph of some of `graph`'s edges (their ids in `edges`), nodes
// numbered in order of first use; hyperedges map back through `edges`.
TopoGraph SubGraph(const TopoGraph& graph, const std::vector<int>& edges) {
  TopoGraph sub;
  std::map<int, int> node_of;
  auto node = [&](int v) {
    auto [it, added] = node_of.emplace(v, static_cast<int>(sub.nodes.size()));
    if (added) {
      TopoGraph::Node n = graph.nodes[v];
      n.degree = 0;
      sub.nodes.push_back(n);
    }
    return it->second;
  };
  for (int e : edges) {
    TopoGraph::Edge edge = graph.edges[e];
    edge.from = node(edge.from);
    edge.to = node(edge.to);
    sub.nodes[edge.from].degree++;
    sub.nodes[edge.to].degree++;
    sub.edges.push_back(std::move(edge));
  }
  return sub;
}

std::vector<HyperEdge> ToGlobal(std::vector<HyperEdge> state, const std::vector<int>& edges) {
  for (HyperEdge& h : state) {
    for (OrientedEdge& e : h.edges) e.edge = edges[e.edge];
  }
  return state;
}

// Totals over the chains of a split exploration. Replica r's acceptance is
// the proposal-weighted mean of every chain's replica r (kept as sums in
// `weights` until FinishSummary).
// One chain over some of `graph`'s edges (`edges`, global ids) from
// `initial` (in the subgraph's ids), its best state in global ids.
Exploration RunOnEdges(const TopoGraph& graph, const std::vector<int>& edges,
                       const std::vector<HyperEdge>& initial, const EnergyOptions& energy,
                       double max_thickness_px, const ExploreOptions& options, double start,
                       uint64_t tile_id, ParallelExecutor& executor,
                       const TemperingCallback& callback) {
  const TopoGraph sub = SubGraph(graph, edges);
  auto problem = MakeProblem(sub, energy, {}, max_thickness_px);
  Exploration out = Run(problem, initial, options, start, tile_id, executor, callback);
  out.best_state = ToGlobal(std::move(out.best_state), edges);
  return out;
}

void AddSummary(const RunSummary& part, RunSummary* total, std::vector<double>* weights) {
  const size_t k = part.replica_acceptance.size();
  if (total->replica_acceptance.size() < k) {
    total->replica_acceptance.resize(k, 0.0);
    weights->resize(k, 0.0);
  }
  for (size_t r = 0; r < k; ++r) {
    const double w = static_cast<double>(part.proposals) / k;
    total->replica_acceptance[r] += w * part.replica_acceptance[r];
    (*weights)[r] += w;
  }
  total->final_temperature = total->proposals == 0
                                 ? part.final_temperature
                                 : std::max(total->final_temperature, part.final_temperature);
  total->proposals += part.proposals;
  total->accepted += part.accepted;
  total->rounds += part.rounds;
  total->round_trips += part.round_trips;
  if (total->move_proposed.size() < part.move_proposed.size()) {
    total->move_proposed.resize(part.move_proposed.size(), 0);
    total->move_accepted.resize(part.move_accepted.size(), 0);
  }
  for (size_t m = 0; m < part.move_proposed.size(); ++m) {
    total->move_proposed[m] += part.move_proposed[m];
    total->move_accepted[m] += part.move_accepted[m];
  }
  // A stop anywhere (a budget, the user) is the run's termination.
  if (part.termination != Termination::kConverged) {
    total->termination = part.termination;
    total->message = part.message;
  }
}

void FinishSummary(const std::vector<double>& weights, RunSummary* total) {
  for (size_t r = 0; r < weights.size(); ++r) {
    if (weights[r] > 0) total->replica_acceptance[r] /= weights[r];
  }
  if (total->termination == Termination::kConverged) {
    total->message = "every region and the seam pass reached the final temperature";
  }
}

}  // namespace

Status ExploreOptions::Check() const {
  std::ostringstream err;
  if (!(initial_temperature > 0)) {
    err << "SketchOptions.initial_temperature = " << initial_temperature << " must be > 0";
  } else if (!(final_temperature > 0 && final_temperature < initial_temperature)) {
    err << "SketchOptions.final_temperature = " << final_temperature
        << " must be in (0, initial_temperature)";
  } else if (!(cooling_base > 0 && cooling_base < 1)) {
    err << "SketchOptions.cooling_base = " << cooling_base << " must be in (0, 1)";
  } else if (num_chains < 1) {
    err << "SketchOptions.num_chains = " << num_chains << " must be >= 1";
  } else if (!(hottest_ratio >= 1)) {
    err << "SketchOptions.hottest_ratio = " << hottest_ratio << " must be >= 1";
  } else if (!(target_swap_acceptance > 0 && target_swap_acceptance < 1)) {
    err << "SketchOptions.target_swap_acceptance = " << target_swap_acceptance
        << " must be in (0, 1)";
  } else if (proposals_per_round < 1) {
    err << "SketchOptions.proposals_per_round = " << proposals_per_round << " must be >= 1";
  } else if (max_proposals < -1) {
    err << "SketchOptions.max_proposals = " << max_proposals << " must be -1 or >= 0";
  } else if (!(max_seconds == -1 || max_seconds > 0)) {
    err << "SketchOptions.max_seconds = " << max_seconds << " must be -1 (none) or > 0";
  } else if (!(seam_start > 0 && seam_start <= 1)) {
    err << "SketchOptions.seam_start = " << seam_start << " must be in (0, 1]";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

Exploration Explore(std::shared_ptr<const HypergraphProblem> problem,
                    const std::vector<HyperEdge>& initial, const ExploreOptions& options,
                    ParallelExecutor& executor, const TemperingCallback& callback) {
  return Run(std::move(problem), initial, options, options.initial_temperature, 0, executor,
             callback);
}

Exploration ExploreByRegion(const TopoGraph& graph, const std::vector<cv::Rect>& cores,
                            const EnergyOptions& energy, double max_thickness_px,
                            const ExploreOptions& options, ParallelExecutor& executor,
                            const TemperingCallback& callback) {
  const auto start = std::chrono::steady_clock::now();
  const int num_edges = static_cast<int>(graph.edges.size());
  const int num_regions = static_cast<int>(cores.size());
  std::vector<int> region_of(num_edges, 0);
  std::vector<std::vector<int>> region_edges(std::max(1, num_regions));
  for (int e = 0; e < num_edges; ++e) {
    const auto& pts = graph.edges[e].pixels.points;
    const Vec2& mid = pts[pts.size() / 2];
    const cv::Point p(static_cast<int>(std::floor(mid.x())), static_cast<int>(std::floor(mid.y())));
    int r = 0;
    while (r + 1 < num_regions && !cores[r].contains(p)) ++r;
    region_of[e] = r;
    region_edges[r].push_back(e);
  }

  std::mutex callback_mutex;
  // One slot per region, then one per seam group.
  std::vector<int64_t> region_proposals(2 * region_edges.size(), 0);
  int64_t total_proposals = 0;
  auto region_callback = [&](int r) -> TemperingCallback {
    if (!callback) return {};
    return [&, r](const TemperingProgress& p) {
      std::lock_guard<std::mutex> lock(callback_mutex);
      total_proposals += p.proposals - region_proposals[r];
      region_proposals[r] = p.proposals;
      TemperingProgress all = p;
      all.proposals = total_proposals;
      return callback(all);
    };
  };

  std::vector<Exploration> parts(region_edges.size());
  executor.ParallelFor(static_cast<int>(region_edges.size()), [&](int r) {
    if (region_edges[r].empty()) return;
    std::vector<HyperEdge> initial;
    for (int e = 0; e < static_cast<int>(region_edges[r].size()); ++e) {
      initial.push_back({{{e, false}}, 3});
    }
    SerialExecutor serial;
    parts[r] = RunOnEdges(graph, region_edges[r], initial, energy, max_thickness_px, options,
                          options.initial_temperature, static_cast<uint64_t>(r) + 1, serial,
                          region_callback(r));
  });

  Exploration out;
  out.num_regions = num_regions;
  out.summary.termination = Termination::kConverged;
  std::vector<double> weights;
  std::vector<HyperEdge> state;
  for (Exploration& part : parts) {
    if (part.best_state.empty()) continue;
    AddSummary(part.summary, &out.summary, &weights);
    state.insert(state.end(), part.best_state.begin(), part.best_state.end());
  }
  if (num_regions <= 1) {
    FinishSummary(weights, &out.summary);
    out.summary.wall_seconds = Seconds(start);
    out.best_state = std::move(state);
    return out;
  }

  // Nodes where edges of two regions meet, and the hyperedges through them.
  const int num_nodes = static_cast<int>(graph.nodes.size());
  std::vector<int> node_region(num_nodes, -1);
  std::vector<bool> seam_node(num_nodes, false);
  for (int e = 0; e < num_edges; ++e) {
    for (int v : {graph.edges[e].from, graph.edges[e].to}) {
      if (node_region[v] == -1) node_region[v] = region_of[e];
      else if (node_region[v] != region_of[e]) seam_node[v] = true;
    }
  }
  // A border's cut also shapes the hyperedges next to the cut ones (a
  // piece's end fitted alone splits differently): the pass takes the
  // hyperedges within kRings hyperedges of a seam node.
  auto touches = [&](const HyperEdge& h, const std::vector<bool>& nodes) {
    for (const OrientedEdge& oe : h.edges) {
      const auto& edge = graph.edges[oe.edge];
      if (nodes[edge.from] || nodes[edge.to]) return true;
    }
    return false;
  };
  std::vector<bool> in_seam(state.size(), false);
  // One ring: on a generated 2 MP drawing in 2 x 2 tiles, the seed's
  // hyperedges alone left 229 curves (energy 252.5, untiled 220 and 247.3),
  // one ring 219 (247.9), two 221 (247.6) at 1.6x the pass's proposals.
  constexpr int kRings = 1;
  for (int ring = 0; ring <= kRings; ++ring) {
    std::vector<bool> nodes = seam_node;
    if (ring > 0) {
      for (size_t i = 0; i < state.size(); ++i) {
        if (!in_seam[i]) continue;
        for (const OrientedEdge& oe : state[i].edges) {
          nodes[graph.edges[oe.edge].from] = nodes[graph.edges[oe.edge].to] = true;
        }
      }
    }
    for (size_t i = 0; i < state.size(); ++i) in_seam[i] = in_seam[i] || touches(state[i], nodes);
  }
  // The seam hyperedges fall into components (sharing no node), which are
  // independent chains: bundled into as many groups as there are regions,
  // largest first onto the lightest group (so the grouping depends on the
  // drawing only), they run concurrently. One chain for all of them took
  // 40 % of a 2 MP drawing's exploration in 2 x 2 tiles.
  std::vector<int> parent(num_nodes);
  for (int v = 0; v < num_nodes; ++v) parent[v] = v;
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  std::vector<size_t> seam_ids;
  for (size_t i = 0; i < state.size(); ++i) {
    if (!in_seam[i]) continue;
    seam_ids.push_back(i);
    const int root = find(graph.edges[state[i].edges[0].edge].from);
    for (const OrientedEdge& oe : state[i].edges) {
      for (int v : {graph.edges[oe.edge].from, graph.edges[oe.edge].to}) parent[find(v)] = root;
    }
  }
  std::map<int, std::vector<size_t>> components;  // by root node: the drawing's order
  for (size_t i : seam_ids) {
    components[find(graph.edges[state[i].edges[0].edge].from)].push_back(i);
  }
  std::vector<std::vector<size_t>> by_size;
  for (auto& [root, members] : components) by_size.push_back(std::move(members));
  std::stable_sort(by_size.begin(), by_size.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  const int num_groups = std::min<int>(num_regions, static_cast<int>(by_size.size()));
  std::vector<std::vector<HyperEdge>> groups(num_groups);
  for (auto& members : by_size) {
    auto lightest = std::min_element(groups.begin(), groups.end(),
                                     [](const auto& a, const auto& b) { return a.size() < b.size(); });
    for (size_t i : members) lightest->push_back(state[i]);
  }
  out.seam_hyperedges = static_cast<int>(seam_ids.size());
  std::vector<HyperEdge> kept;
  for (size_t i = 0; i < state.size(); ++i) {
    if (!in_seam[i]) kept.push_back(std::move(state[i]));
  }
  std::vector<Exploration> passes(num_groups);
  const auto seam_start = std::chrono::steady_clock::now();
  executor.ParallelFor(num_groups, [&](int g) {
    std::vector<HyperEdge>& seam = groups[g];
    std::vector<int> edges;
    std::map<int, int> local;
    for (HyperEdge& h : seam) {
      for (OrientedEdge& oe : h.edges) {
        auto [it, added] = local.emplace(oe.edge, static_cast<int>(edges.size()));
        if (added) edges.push_back(oe.edge);
        oe.edge = it->second;
      }
    }
    SerialExecutor serial;
    passes[g] = RunOnEdges(graph, edges, seam, energy, max_thickness_px, options,
                           options.seam_start * options.initial_temperature, kSeamTileId + g,
                           serial, region_callback(num_regions + g));
  });
  out.seam_seconds = Seconds(seam_start);
  for (Exploration& pass : passes) {
    AddSummary(pass.summary, &out.summary, &weights);
    for (HyperEdge& h : pass.best_state) kept.push_back(std::move(h));
  }
  FinishSummary(weights, &out.summary);
  out.summary.wall_seconds = Seconds(start);
  out.best_state = std::move(kept);
  return out;
}

}  // namespace parsimony::models::sketch
