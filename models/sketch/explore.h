// Stage 4's driver: the hypergraph chain run as parallel tempering, over the
// whole graph or split by region for a large scan.
//
// Split by region: each region (a tile's core) gets the edges whose middle
// pixel it holds and is explored as its own chain, with its own random
// stream (keyed by the region's index, so the result does not depend on
// which thread ran it). A curve that crosses a region border then ends at
// the border in both regions; the seam pass re-anneals, as one more chain,
// every hyperedge that touches a node shared by two regions, from a cooler
// start, so that the two halves can merge and the junctions on a border are
// resolved as if there were none. Everything else stays as its region left
// it. The total number of proposals is about that of one chain over the
// whole graph (the cooling rate follows each region's node count) plus the
// seam pass; what is gained is concurrency and cache-sized chains.
#ifndef PARSIMONY_MODELS_SKETCH_EXPLORE_H_
#define PARSIMONY_MODELS_SKETCH_EXPLORE_H_

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/sketch/graph.h"
#include "models/sketch/hypergraph.h"

namespace parsimony::models::sketch {

struct ExploreOptions {
  // Relaxation (4.2.2): T from initial_temperature, multiplied per proposal
  // by C = cooling_base^(1 / |V|), until final_temperature. 0 < base < 1.
  double initial_temperature = 1.0;
  double final_temperature = 1e-3;
  double cooling_base = 0.999;
  // Replicas of parallel tempering (1: the thesis' single chain); >= 1.
  int num_chains = 1;
  // Hottest replica's temperature as a multiple of the coldest's; >= 1.
  double hottest_ratio = 1.5;
  // The ladder adapts toward this swap acceptance between neighbours, in
  // (0, 1). High: close temperatures, so every replica anneals almost
  // fully and the best of K is kept; low: hot replicas that explore.
  double target_swap_acceptance = 0.7;
  // Proposals of each replica between replica exchanges; >= 1.
  int proposals_per_round = 10000;
  // Optional budgets (-1: none): total proposals; wall seconds of the
  // exploration, over which the temperature then falls from
  // initial_temperature to final_temperature (so a budgeted run still
  // anneals completely; its result depends on the machine's speed).
  int64_t max_proposals = -1;
  double max_seconds = -1;
  // Split by region (ExploreByRegion): the seam pass starts at this
  // fraction of initial_temperature, hot enough to undo a border's cuts,
  // cool enough to keep what the regions found around them. In (0, 1].
  double seam_start = 0.1;
  uint64_t seed = 1;
  uint64_t image_id = 0;

  Status Check() const;
};

struct Exploration {
  std::vector<HyperEdge> best_state;
  RunSummary summary;  // totals over every region and the seam pass
  int num_regions = 1;
  int seam_hyperedges = 0;  // hyperedges the seam pass started from
  double seam_seconds = 0;
};

// One chain (with options.num_chains replicas on `executor`) over the whole
// problem, from `initial`.
Exploration Explore(std::shared_ptr<const HypergraphProblem> problem,
                    const std::vector<HyperEdge>& initial, const ExploreOptions& options,
                    ParallelExecutor& executor, const TemperingCallback& callback = {});

// Split by `cores` (rectangles that partition the image; a region may hold
// no edge). Regions run concurrently on `executor`, each region's replicas
// one after the other; the callback is called under a lock, with the
// proposals summed over regions. `max_proposals` and `max_seconds` apply to
// each region and to the seam pass. The graph must have no frozen edges
// and no constraints (a user's constraints name one chain's segments).
Exploration ExploreByRegion(const TopoGraph& graph, const std::vector<cv::Rect>& cores,
                            const EnergyOptions& energy, double max_thickness_px,
                            const ExploreOptions& options, ParallelExecutor& executor,
                            const TemperingCallback& callback = {});

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_EXPLORE_H_
