// Stage 4 of the clipart model: the Monte Carlo Tree Search of thesis 5.2 on
// engine/tree_search.h. A node is a partial decomposition (the layers of the
// regions visited so far); its energy is eq. 5.2 restricted to those regions
// with N = their number. Children come from the X-junction generator when a
// junction is partly visited (at most one new semi-transparent layer across
// two known ones, eq. 5.6-5.8) and otherwise from the single-region
// generator (the new region joins any subset of its neighbours' layers, or
// starts a new layer; stacks are enumerated by what is visible, so
// configurations with the same visible layers appear once).
#ifndef PARSIMONY_MODELS_CLIPART_SEARCH_H_
#define PARSIMONY_MODELS_CLIPART_SEARCH_H_

#include <algorithm>
#include <cstdint>
#include <functional>
#include <vector>

#include "engine/executor.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "models/clipart/layer.h"
#include "models/clipart/segmentation.h"

namespace parsimony::models::clipart {

struct SearchOptions {
  // Thread-safe; true ends every root's tree search with its best so far
  // (TreeSearchOptions::should_stop). Empty: never.
  std::function<bool()> should_stop;
  // Eq. 5.2 weight of simplicity against fidelity. Range: [0, 1]. The
  // thesis uses 0.1 for clean cliparts and 0.5 for photographs.
  double lambda = 0.1;
  // U_fidelity is the mean |I - I_n|² (RGB in [0, 1]) times this. The
  // thesis leaves the colour scale open; 255 gives what it describes: at
  // lambda 0.1 every visibly mis-coloured region of a clipart keeps a layer
  // of its own (a region of 0.5 % of the image, 10 levels off, is worth a
  // layer among 30 regions), at 0.5 a photograph's small details merge.
  double fidelity_scale = 255;
  // Eq. 5.4 weight of an opaque layer (a semi-transparent one weighs 1).
  // Range: [1, 10].
  double beta = 1.2;
  // Selection keeps the k lowest-energy children (5.2.1). Range: >= 1.
  int k_best = 2;
  // Temperature of the selection probabilities exp(-U / T). Range: > 0.
  // The thesis' T = 1 is near uniform at this energy scale (siblings differ
  // by ~0.05): the search then widens every level and rarely completes a
  // leaf (one emoji: 22,265 nodes, 75 s); 0.1 descends (3,321 nodes, 9 s,
  // SSIM 0.980 against 0.978, and better on the generated cliparts).
  double selection_temperature = 0.1;
  // Use the X-junction generator and X-junction roots (5.2.2, 5.2.5).
  bool use_xjunctions = true;
  // Refit every layer at every node instead of re-using the parent's
  // (the ablation of Table 5.2; slow).
  bool refit_all = false;
  // Stop after this many leaves per region, over all roots (thesis: 4).
  double leaves_per_region = 4;
  // Children above this multiple of the best sibling's energy are dropped.
  double prune_ratio = 10;
  // Roots searched: the X-junction interpretations of lowest energy. >= 1.
  int max_roots = 4;
  // Levenberg–Marquardt iterations of a semi-transparent layer's fit.
  int lm_iterations = 12;
  // Regions the user marked as a single opaque layer (`--opaque x,y`).
  std::vector<int> opaque_regions;
  uint64_t seed = 0;

  Status Check() const;
};

// A complete or partial decomposition: layers, their global order, and the
// visible stack of every visited region (bottom opaque layer first).
struct Decomposition {
  std::vector<LayerParams> layers;
  std::vector<int> order;                // layer indices, bottom to top
  std::vector<std::vector<int>> stacks;  // per region; empty: not visited
  std::vector<double> error;             // per region: mean |I - I_n|²
  int visited = 0;

  bool Visited(int r) const { return !stacks[r].empty(); }
  // Index of `layer` in `order`.
  int Position(int layer) const {
    return static_cast<int>(std::find(order.begin(), order.end(), layer) - order.begin());
  }
  // The layers of `stack`, for Composite and StackError.
  std::vector<const LayerParams*> Layers(const std::vector<int>& stack) const {
    std::vector<const LayerParams*> out;
    out.reserve(stack.size());
    for (int l : stack) out.push_back(&layers[l]);
    return out;
  }
};

struct EnergyTerms {
  double total = 0, fidelity = 0, simplicity = 0;
};

// Eq. 5.2 over the visited regions, weighted by their areas.
EnergyTerms Energy(const Decomposition& d, const Segmentation& seg, const SearchOptions& o);

// Eq. 5.4's weight of a layer: beta when opaque, 1 otherwise.
inline double LayerWeight(const LayerParams& l, const SearchOptions& o) {
  return l.opaque ? o.beta : 1.0;
}

// Operations on a decomposition that the search and the polish share.
bool InStack(const std::vector<int>& stack, int layer);
// A stack is drawable when its bottom layer is opaque and everything above
// it is semi-transparent and above it in the global order.
bool Drawable(const Decomposition& d, const std::vector<int>& stack);
// Puts the layers above a stack's base in the global order (bottom first).
void SortAbove(const Decomposition& d, std::vector<int>& stack);
// Region errors (eq. 5.3 per region) from the search or the refit samples,
// for every visited region whose stack holds one of `layers` (all when
// empty): the others' stacks did not change.
void UpdateErrors(Decomposition& d, const Segmentation& seg, bool refit_samples,
                  const std::vector<int>& layers = {});
// Removes layer `id` (in no stack any more), renumbering the rest.
void RemoveLayer(Decomposition& d, int id);
// Removes the layers no stack shows.
void DropUnused(Decomposition& d);
// Each region's search (or refit) samples and its pixels, as RefitLayers
// takes them.
struct RegionSamples {
  std::vector<const std::vector<Sample>*> samples;
  std::vector<double> areas;
};
RegionSamples SamplesOf(const Segmentation& seg, bool refit_samples);

struct SearchResult {
  Decomposition best;
  EnergyTerms terms;
  int roots = 0;
  int64_t nodes = 0;   // nodes created, over all roots
  int64_t leaves = 0;
  int64_t expansions = 0;
  bool found = false;
  RunSummary summary;
  // Best energy of the tree search against leaves: the roots' trees one
  // after the other (in root order, so the same for any thread count).
  std::vector<std::pair<int64_t, double>> trace;
  // Seconds of the tree search, the merge of touching layers, and the final
  // joint refit.
  double tree_seconds = 0, merge_seconds = 0, refit_seconds = 0;
};

// Runs the search from every root concurrently on `executor` (each root a
// tree of its own with its own random stream, so the result does not
// depend on the thread count), keeps the best leaf, and refits all its
// layers jointly on the refit samples.
StatusOr<SearchResult> SearchLayers(const Segmentation& seg, const SearchOptions& options,
                                    ParallelExecutor& executor);

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_SEARCH_H_
