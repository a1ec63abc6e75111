// Between stages 2 and 3 of the sketch model: removal of the short forks
// that sketchy strokes leave at their ends (two or three strokes that fan
// out where the pen lifted). Each such spur would otherwise cost the
// exploration a curve of its own, since every edge must be covered. A
// junction left with two edges is joined into one edge.
#ifndef PARSIMONY_MODELS_SKETCH_PRUNE_H_
#define PARSIMONY_MODELS_SKETCH_PRUNE_H_

#include "engine/status.h"
#include "models/sketch/graph.h"

namespace parsimony::models::sketch {

struct PruneOptions {
  // A dead-end edge at most this long (px) whose direction at the junction
  // is within max_angle_deg of another edge's there is a spur. 0 disables.
  double max_length_px = 30;
  double max_angle_deg = 30;

  Status Check() const;
};

// Returns the number of spurs removed.
int PruneSpurs(const PruneOptions& options, TopoGraph* graph);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_PRUNE_H_
