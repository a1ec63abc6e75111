#include "engine/chain.h"

#include <numeric>

namespace parsimony {

int64_t MoveStats::TotalProposed() const {
  return std::accumulate(proposed.begin(), proposed.end(), int64_t{0});
}

int64_t MoveStats::TotalAccepted() const {
  return std::accumulate(accepted.begin(), accepted.end(), int64_t{0});
}

}  // namespace parsimony
