#include "models/sketch/sketch.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <set>
#include <sstream>

#include <glog/logging.h>

#include "models/sketch/graph.h"
#include "models/sketch/prune.h"

namespace parsimony::models::sketch {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Edges on the shortest path (in edge count) from segment a to segment b,
// both included, ordered and oriented as one hyperedge; empty if none.
std::vector<OrientedEdge> PathBetween(const TopoGraph& graph, int a, int b) {
  if (a == b) return {{a, false}};
  const int n = static_cast<int>(graph.nodes.size());
  // BFS over nodes starting from both ends of a, never reusing a.
  std::vector<int> parent_edge(n, -1), parent_node(n, -1), dist(n, -1);
  std::deque<int> queue;
  for (int v : {graph.edges[a].from, graph.edges[a].to}) {
    if (dist[v] < 0) {
      dist[v] = 0;
      queue.push_back(v);
    }
  }
  std::vector<std::vector<std::pair<int, int>>> adj(n);
  for (int e = 0; e < static_cast<int>(graph.edges.size()); ++e) {
    adj[graph.edges[e].from].push_back({e, graph.edges[e].to});
    adj[graph.edges[e].to].push_back({e, graph.edges[e].from});
  }
  int reached = -1;
  while (!queue.empty() && reached < 0) {
    const int v = queue.front();
    queue.pop_front();
    for (const auto& [e, w] : adj[v]) {
      if (e == a) continue;
      if (e == b) {
        reached = v;
        break;
      }
      if (dist[w] < 0) {
        dist[w] = dist[v] + 1;
        parent_edge[w] = e;
        parent_node[w] = v;
        queue.push_back(w);
      }
    }
  }
  if (reached < 0) return {};
  // Walk back from `reached` to an end of a.
  std::vector<int> middle;
  int v = reached;
  while (parent_edge[v] >= 0) {
    middle.push_back(parent_edge[v]);
    v = parent_node[v];
  }
  std::reverse(middle.begin(), middle.end());
  std::vector<OrientedEdge> path;
  // a enters node v.
  path.push_back({a, graph.edges[a].to != v});
  int at = v;
  for (int e : middle) {
    const bool forward = graph.edges[e].from == at;
    path.push_back({e, !forward});
    at = forward ? graph.edges[e].to : graph.edges[e].from;
  }
  path.push_back({b, graph.edges[b].from != at});
  return path;
}

Status CheckSegment(int id, int num_edges, const char* kind) {
  if (id < 0 || id >= num_edges) {
    std::ostringstream err;
    err << "constraint " << kind << " names segment " << id << ", but the drawing has "
        << num_edges << " initial segments (0.." << num_edges - 1
        << "); dump them with --dump-initial";
    return InvalidArgument(err.str());
  }
  return Status::Ok();
}

// Dots the energy keeps (DotEnergyOf) become curves of degree 1 along
// their longest extent (of length 0 for a round one: drawn with a round
// cap, a disc) as wide as their ink; each adds its term to the energy
// either way.
// A ring (InkDot::ring_radius: a small loop binarization filled) may
// instead become a closed loop of two cubic half circles, when that costs
// less than the dot: 2 λ (1 + 3 µ) against the dot's λ (1 + µ) plus
// (1 − λ) R², its ink left R from the dot's centre. At the defaults rings
// of radius 1.7 px and up are loops; λ decides, not a size.
void AddDots(const std::vector<InkDot>& dots, const EnergyOptions& energy,
             std::vector<FinalCurve>* curves, SketchResult* result) {
  for (const InkDot& dot : dots) {
    const DotEnergy e = DotEnergyOf(dot.area_px, energy);
    const double r = dot.ring_radius;
    const double as_loop = 2 * energy.lambda * (1 + 3 * energy.mu);
    const bool loop = r > 0 && as_loop < e.keep + (1 - energy.lambda) * r * r;
    const double keep = loop ? as_loop : e.keep;
    result->energy += std::min(keep, e.drop);
    if (!(keep < e.drop)) {
      result->terms.fidelity += dot.area_px / M_PI;
      continue;
    }
    if (loop) {
      result->terms.simplicity += 2 * (1 + 3 * energy.mu);
      // Half circles: control points 4/3 r off the ends (radial error under
      // 2 % of r).
      const Vec2 u = dot.axis, v(-dot.axis.y(), dot.axis.x());
      const double k = 4.0 / 3 * r;
      for (const double side : {1.0, -1.0}) {
        FinalCurve c;
        const Vec2 a = dot.centre + side * r * u, b = dot.centre - side * r * u;
        c.curve = Bezier({a, a + side * k * v, b + side * k * v, b});
        curves->push_back(std::move(c));
      }
      ++result->num_dots;
      ++result->num_rings;
      continue;
    }
    result->terms.simplicity += 1 + energy.mu;
    FinalCurve c;
    const Vec2 half = dot.half_length * dot.axis;
    c.curve = Bezier({dot.centre - half, dot.centre + half});
    c.free_start = c.free_end = true;
    // Drawn with round caps, a segment of length 2h and width W covers
    // 2hW + πW²/4: the width that covers the dot's ink.
    const double h = dot.half_length;
    c.width_px = std::max(1.0, (-2 * h + std::sqrt(4 * h * h + M_PI * dot.area_px)) / (M_PI / 2));
    curves->push_back(std::move(c));
    ++result->num_dots;
  }
}

}  // namespace

Status SketchOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(skeleton.Check());
  PARSIMONY_RETURN_IF_ERROR(energy.Check());
  PARSIMONY_RETURN_IF_ERROR(finalize.Check());
  PARSIMONY_RETURN_IF_ERROR(prune.Check());
  PARSIMONY_RETURN_IF_ERROR(ExploreOptions::Check());
  std::ostringstream err;
  if (!(split.max_rms_px > 0)) {
    err << "SplitOptions.max_rms_px = " << split.max_rms_px << " must be > 0";
  } else if (split.min_pixels < 3) {
    err << "SplitOptions.min_pixels = " << split.min_pixels << " must be >= 3";
  } else if (!(split.corner_angle_deg >= 0 && split.corner_angle_deg < 180)) {
    err << "SplitOptions.corner_angle_deg = " << split.corner_angle_deg
        << " must be in [0, 180) (0: no corner splits)";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

StatusOr<SketchResult> VectorizeSketch(const cv::Mat& gray, const SketchOptions& options,
                                       const SketchConstraints& constraints,
                                       ParallelExecutor& executor,
                                       const TemperingCallback& callback) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  if (gray.empty() || gray.type() != CV_8UC1) {
    return InvalidArgument("the sketch model needs a non-empty 8-bit gray image");
  }
  // Stage 1: skeleton.
  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<Skeleton> skeleton = ExtractSkeleton(gray, options.skeleton);
  if (!skeleton.ok()) return skeleton.status();
  const double skeleton_seconds = Seconds(t0);
  StatusOr<SketchResult> result =
      VectorizeSkeleton(gray, *skeleton, options, constraints, {}, executor, callback);
  if (result.ok()) result->skeleton_seconds = skeleton_seconds;
  return result;
}

StatusOr<SketchResult> VectorizeSkeleton(const cv::Mat& gray, const Skeleton& skeleton,
                                         const SketchOptions& options,
                                         const SketchConstraints& constraints,
                                         const std::vector<cv::Rect>& regions,
                                         ParallelExecutor& executor,
                                         const TemperingCallback& callback) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  if (gray.empty() || gray.type() != CV_8UC1) {
    return InvalidArgument("the sketch model needs a non-empty 8-bit gray image");
  }
  if (regions.size() > 1 && !constraints.empty()) {
    return InvalidArgument(
        "constraints name the segments of one exploration, not of one split by region (tiles): "
        "raise --tile above the image's size to use them");
  }
  SketchResult result;
  result.width = gray.cols;
  result.height = gray.rows;

  // Stage 2 and 3: graph, recursive splitting, initial fits.
  auto t0 = std::chrono::steady_clock::now();
  TopoGraph graph = BuildGraph(skeleton.skeleton, skeleton.thickness);
  PruneSpurs(options.prune, &graph);
  RefineChainsToInk(gray, &graph);
  std::vector<double> thickness;
  for (const auto& e : graph.edges) {
    thickness.insert(thickness.end(), e.pixels.thickness.begin(), e.pixels.thickness.end());
  }
  if (graph.edges.empty()) {
    AddDots(skeleton.dots, options.energy, &result.curves, &result);
    if (result.curves.empty()) {
      result.warnings.push_back("the drawing has no lines (blank page?): the output is empty");
    }
    result.summary.termination = Termination::kConverged;
    result.summary.message = "nothing to vectorize";
    return result;
  }
  const double max_thickness = *std::max_element(thickness.begin(), thickness.end());
  std::nth_element(thickness.begin(), thickness.begin() + thickness.size() / 2, thickness.end());
  result.median_thickness_px = std::max(1.0, thickness[thickness.size() / 2]);
  SplitAtCorners(options.split, &graph);
  SplitEdges(options.split, max_thickness, &graph);
  result.num_nodes = static_cast<int>(graph.nodes.size());
  result.num_edges = static_cast<int>(graph.edges.size());
  const int num_edges = result.num_edges;

  // Stage 6: constraints, in segment ids.
  Constraints c;
  for (const auto& [a, b] : constraints.merge) {
    PARSIMONY_RETURN_IF_ERROR(CheckSegment(a, num_edges, "merge"));
    PARSIMONY_RETURN_IF_ERROR(CheckSegment(b, num_edges, "merge"));
  }
  for (const auto& [a, b] : constraints.split) {
    PARSIMONY_RETURN_IF_ERROR(CheckSegment(a, num_edges, "split"));
    PARSIMONY_RETURN_IF_ERROR(CheckSegment(b, num_edges, "split"));
    c.split_pairs.push_back({a, b});
  }
  for (int f : constraints.freeze) {
    PARSIMONY_RETURN_IF_ERROR(CheckSegment(f, num_edges, "freeze"));
    c.frozen.push_back(f);
  }
  std::set<int> frozen(c.frozen.begin(), c.frozen.end());
  std::vector<HyperEdge> initial;
  std::vector<bool> in_group(num_edges, false);
  for (const auto& [a, b] : constraints.merge) {
    const std::vector<OrientedEdge> path = PathBetween(graph, a, b);
    if (path.empty()) {
      return InvalidArgument("merge constraint: segments " + std::to_string(a) + " and " +
                             std::to_string(b) + " are not connected in the drawing");
    }
    std::vector<int> group;
    for (const auto& e : path) {
      if (in_group[e.edge] || frozen.count(e.edge)) {
        return InvalidArgument("merge constraint " + std::to_string(a) + "-" +
                               std::to_string(b) + " overlaps another merge or a frozen segment");
      }
      group.push_back(e.edge);
    }
    for (int e : group) in_group[e] = true;
    c.merge_groups.push_back(group);
    initial.push_back({path, 3});
  }
  for (const auto& [a, b] : c.split_pairs) {
    for (const auto& g : c.merge_groups) {
      if (std::count(g.begin(), g.end(), a) && std::count(g.begin(), g.end(), b)) {
        return InvalidArgument("segments " + std::to_string(a) + " and " + std::to_string(b) +
                               " are asked both to merge and to split");
      }
    }
  }
  auto problem = MakeProblem(graph, options.energy, c, max_thickness);
  for (int e = 0; e < num_edges; ++e) {
    result.initial_segments.push_back(FitFromMoments({{e, false}}, problem->moments, 3).curve);
    result.segment_nodes.emplace_back(graph.edges[e].from, graph.edges[e].to);
    if (!in_group[e]) initial.push_back({{{e, false}}, 3});
  }
  result.graph_seconds = Seconds(t0);

  // Stage 4: exploration, as parallel tempering of the hypergraph chain.
  t0 = std::chrono::steady_clock::now();
  Exploration run =
      regions.size() > 1
          ? ExploreByRegion(graph, regions, options.energy, max_thickness, options, executor,
                            callback)
          : Explore(problem, initial, options, executor, callback);
  result.summary = run.summary;
  result.num_regions = run.num_regions;
  result.seam_hyperedges = run.seam_hyperedges;
  result.seam_seconds = run.seam_seconds;
  result.explore_seconds = Seconds(t0);
  if (regions.size() > 1) {
    result.summary.initial_energy = HypergraphModel(problem, initial).Energy();
  }

  HypergraphModel best(problem, run.best_state);
  result.energy = best.Energy();
  if (regions.size() > 1) result.summary.best_energy = result.energy;
  result.terms = best.EnergyTerms();
  result.num_hyperedges = best.num_hyperedges();

  // Stage 5: finalization.
  t0 = std::chrono::steady_clock::now();
  result.curves = FinalizeCurves(graph, run.best_state, problem->frozen_edge,
                                 result.initial_segments, max_thickness, options.finalize,
                                 skeleton.ink);
  if (options.finalize.ends_to_ink) FitFreeEndsToInk(gray, skeleton.ink, &result.curves);
  AddDots(skeleton.dots, options.energy, &result.curves, &result);
  result.finalize_seconds = Seconds(t0);
  return result;
}

}  // namespace parsimony::models::sketch
