// The clipart model (thesis chapter 5): a colour image to a stack of opaque
// and semi-transparent layers, each filled with a 2-stop linear gradient,
// so that recolouring one base layer recolours an object together with its
// highlights and shadows. Stages, each in its own file:
//   1-2. segmentation.h  smooth regions, eroded for fitting; adjacency;
//                        X-junctions (5.1, 5.2.2)
//   3.   layer.h         linear-gradient layers, compositing (eq. 5.1),
//                        their fits (closed form, Levenberg–Marquardt,
//                        X-junction opacity eq. 5.6-5.8)
//   4.   search.h        Monte Carlo Tree Search over layer assignments
//                        (5.2, energy eq. 5.2-5.4)
//        polish.h        local search from the tree's best leaf
//   5.   finalize.h      border pixels, layers extended under, potrace
//                        outlines (5.2.6)
// Images arrive as cv::Mat, results leave as engine geometry; no files, no
// threads of its own (independent roots run on the caller's executor).
#ifndef PARSIMONY_MODELS_CLIPART_CLIPART_H_
#define PARSIMONY_MODELS_CLIPART_CLIPART_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/geometry.h"
#include "engine/status.h"
#include "models/clipart/finalize.h"
#include "models/clipart/search.h"
#include "models/clipart/segmentation.h"

namespace parsimony::models::clipart {

struct ClipartOptions {
  SegmentationOptions segmentation;
  SearchOptions search;
  FinalizeOptions finalize;
  // Points (pixels) whose regions must be a single opaque layer; they also
  // seed the search when the image has no X-junction.
  std::vector<Vec2> opaque_points;
  uint64_t seed = 0;

  Status Check() const;
};

struct ClipartResult {
  int width = 0, height = 0;
  std::vector<ClipartLayer> layers;  // bottom to top
  EnergyTerms energy;
  int regions = 0, xjunctions = 0, roots = 0;
  int64_t nodes = 0, leaves = 0, expansions = 0;
  // Best energy against leaves during the tree search (SearchResult::trace).
  std::vector<std::pair<int64_t, double>> trace;
  cv::Mat labels;  // final segmentation (CV_32S)
  cv::Mat render;  // the layers rasterized (8-bit BGR), for reports
  RunSummary summary;
  double segment_seconds = 0, search_seconds = 0, finalize_seconds = 0;
  // Parts of search_seconds: the tree, the merge, the final refit.
  double tree_seconds = 0, merge_seconds = 0, refit_seconds = 0;
};

// `bgr`: 8-bit, 3 channels. `label_image`: empty for automatic
// segmentation, else one colour per region (see SegmentFromLabels).
StatusOr<ClipartResult> VectorizeClipart(const cv::Mat& bgr, const cv::Mat& label_image,
                                         const ClipartOptions& options,
                                         ParallelExecutor& executor);

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_CLIPART_H_
