// The sketch model (thesis chapter 4): a line drawing, clean or sketchy, thin
// or thick, to a compact network of Bézier curves of degree 1-3 with precise
// junctions. Stages, each in its own file and tested on its own:
//   1. skeleton.h   skeleton and line thickness (4.1.1)
//   2. graph.h      topological graph
//   3. fit.h        least-squares Bézier fits, recursive splitting (eq. 4.1)
//   4. hypergraph.h hypergraph exploration by Metropolis–Hastings (4.1.2-4.2),
//                   run as parallel tempering by engine/tempering.h
//   5. finalize.h   shared end points, T-junctions, tangents (4.2.3)
//   6. user constraints: merge, split, freeze (4.2.4)
// Images arrive as cv::Mat, results leave as engine geometry; no files, no
// threads of its own (the caller passes an executor).
#ifndef PARSIMONY_MODELS_SKETCH_SKETCH_H_
#define PARSIMONY_MODELS_SKETCH_SKETCH_H_

#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/geometry.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/sketch/explore.h"
#include "models/sketch/finalize.h"
#include "models/sketch/fit.h"
#include "models/sketch/hypergraph.h"
#include "models/sketch/prune.h"
#include "models/sketch/skeleton.h"

namespace parsimony::models::sketch {

// The exploration's options (explore.h) and those of the other stages.
struct SketchOptions : ExploreOptions {
  SkeletonOptions skeleton;
  PruneOptions prune;
  SplitOptions split;
  EnergyOptions energy;
  FinalizeOptions finalize;

  Status Check() const;
};

// Constraints as the user gives them: pairs and lists of initial segment
// ids (those --dump-initial shows).
struct SketchConstraints {
  std::vector<std::pair<int, int>> merge;
  std::vector<std::pair<int, int>> split;
  std::vector<int> freeze;
  bool empty() const { return merge.empty() && split.empty() && freeze.empty(); }
};

struct SketchResult {
  int width = 0, height = 0;
  std::vector<FinalCurve> curves;
  // The initial segments (cubic fits of the split graph's edges), by id.
  std::vector<Bezier> initial_segments;
  // The graph nodes (from, to) each initial segment joins.
  std::vector<std::pair<int, int>> segment_nodes;
  // Median estimated line thickness (px): the default stroke width.
  double median_thickness_px = 1;
  int num_nodes = 0;
  int num_edges = 0;
  int num_hyperedges = 0;
  int num_dots = 0;  // of `curves`: dots kept (skeleton.h, InkDot)
  int num_rings = 0;  // of those, rings kept as loops of two curves
  double energy = 0;
  HypergraphModel::Terms terms;
  RunSummary summary;
  std::vector<std::string> warnings;
  // The exploration's regions (1: one chain) and the hyperedges its seam
  // pass started from.
  int num_regions = 1;
  int seam_hyperedges = 0;
  double seam_seconds = 0;  // of explore_seconds
  double skeleton_seconds = 0, graph_seconds = 0, explore_seconds = 0,
         finalize_seconds = 0;
};

// Vectorizes `gray` (CV_8UC1, ink dark). A page without ink gives an empty
// result with a warning. `callback` sees the exploration's progress and may
// stop it (the best state so far is finalized).
StatusOr<SketchResult> VectorizeSketch(const cv::Mat& gray, const SketchOptions& options,
                                       const SketchConstraints& constraints,
                                       ParallelExecutor& executor,
                                       const TemperingCallback& callback = {});

// Stages 2-5 from a skeleton made elsewhere (a large scan's, in tiles:
// scheduler/sketch_tiled.h); `skeleton` needs its ink, skeleton and
// thickness (not its regions). With two or more `regions` (rectangles that
// partition the image) the exploration is split by region (explore.h);
// user constraints are then refused.
StatusOr<SketchResult> VectorizeSkeleton(const cv::Mat& gray, const Skeleton& skeleton,
                                         const SketchOptions& options,
                                         const SketchConstraints& constraints,
                                         const std::vector<cv::Rect>& regions,
                                         ParallelExecutor& executor,
                                         const TemperingCallback& callback = {});

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_SKETCH_H_
