// User constraints on a curve network, read from JSON (format:
// docs/sketch.md). Segment ids are those written by `--dump-initial`.
//
//   {"merge": [[3, 17], [4, 5]],   // each pair ends up in one curve
//    "split": [[8, 9]],            // each pair ends up in different curves
//    "freeze": [12, 13]}           // these segments are not perturbed
#ifndef PARSIMONY_IO_CONSTRAINTS_H_
#define PARSIMONY_IO_CONSTRAINTS_H_

#include <string>
#include <utility>
#include <vector>

#include "engine/status.h"

namespace parsimony::io {

struct CurveConstraints {
  std::vector<std::pair<int, int>> merge;
  std::vector<std::pair<int, int>> split;
  std::vector<int> freeze;
};

// Errors name the file and the offending key or element, one line each.
StatusOr<CurveConstraints> ReadCurveConstraints(const std::string& path);
StatusOr<CurveConstraints> ParseCurveConstraints(const std::string& text,
                                                 const std::string& name_for_messages);

}  // namespace parsimony::io

#endif  // PARSIMONY_IO_CONSTRAINTS_H_
