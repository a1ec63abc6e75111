// Stage 4b of the clipart model: what follows the tree search (search.h).
// The search commits to a region's layers when it first reaches it, from
// the few layers fitted by then; its best leaf was up to 9x the energy of
// the true layers on generated cliparts, and more leaves did not change it.
// A local search from that leaf (not in the thesis; docs/clipart.md)
// relabels regions among the layers, deletes layers whose regions are
// better off elsewhere, re-expresses opaque layers as semi-transparent ones
// over a neighbouring base, grows new layers over neighbouring regions,
// refits and merges, while U (eq. 5.2) falls.
#ifndef PARSIMONY_MODELS_CLIPART_POLISH_H_
#define PARSIMONY_MODELS_CLIPART_POLISH_H_

#include <vector>

#include "models/clipart/search.h"
#include "models/clipart/segmentation.h"

namespace parsimony::models::clipart {

// Greedy merges of two layers of the same kind, each kept when the merged
// layer (refitted on both domains) lowers U; only layers whose domains
// touch unless `any_pair`.
void MergeLayers(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                 bool any_pair = false);

// The local search above, on a complete decomposition. `opaque_only[r]`:
// region r must stay a single opaque layer (`--opaque`).
void PolishDecomposition(Decomposition& d, const Segmentation& seg, const SearchOptions& o,
                         const std::vector<bool>& opaque_only);

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_POLISH_H_
