#include "engine/tree_search.h"

#include <sstream>

namespace parsimony {

Status TreeSearchOptions::Check() const {
  std::ostringstream err;
  if (k_best < 1) {
    err << "TreeSearchOptions.k_best = " << k_best << " must be >= 1";
  } else if (max_leaves < 1) {
    err << "TreeSearchOptions.max_leaves = " << max_leaves << " must be >= 1";
  } else if (max_expansions < 1) {
    err << "TreeSearchOptions.max_expansions = " << max_expansions
        << " must be >= 1";
  } else if (!(temperature > 0)) {
    err << "TreeSearchOptions.temperature = " << temperature << " must be > 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

}  // namespace parsimony
