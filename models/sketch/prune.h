// Between stages 2 and 3 of the sketch model: removal of the short forks
// that sketchy strokes leave at their ends (two or three strokes that fan
// out where the pen lifted). Each such spur would otherwise cost the
// exploration a curve of its own, since every edge must be covered. A
// junction left with two edges is joined into one edge.
#ifndef PARSIMONY_MODELS_SKETCH_PRUNE_H_
#define PARSIMONY_MODELS_SKETCH_PRUNE_H_

#include <opencv2/core.hpp>

#include "engine/status.h"
#include "models/sketch/graph.h"

namespace parsimony::models::sketch {

struct PruneOptions {
  // A dead-end edge at most this long (px) whose direction at the junction
  // is within max_angle_deg of another dead-end edge's there, at least as
  // long, is a spur. 0 disables.
  double max_length_px = 30;
  double max_angle_deg = 30;
  // A dead-end edge shorter than this (px), or than twice its median line
  // thickness, is a stub whatever its direction: the hooks
  // that overlapping stroke ends leave. 0 disables.
  double max_stub_px = 6;

  Status Check() const;
};

// Returns the number of spurs removed.
int PruneSpurs(const PruneOptions& options, TopoGraph* graph);

// Moves each chain point, along the chain's normal only, to the centroid of
// the ink darkness (255 - gray) in a disc of radius thickness/2 + 1 around
// it. Skeleton pixels sit on integer positions and the region frontier
// breaks ties to one side, which biases curves by up to a pixel; the
// antialiased ink says where the line really is. Node positions and the
// points next to junctions (where the disc sees other branches) stay.
void RefineChainsToInk(const cv::Mat& gray, TopoGraph* graph);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_PRUNE_H_
