// Stage 5 of the clipart model (thesis 5.2.6): the border pixels left out
// of fitting go to the neighbouring region whose layers explain them best;
// an opaque layer that surrounds others extends under them (so moving or
// recolouring the inner shape reveals the outer one, not a hole); each
// layer's domain is traced with libpotrace into smooth closed paths, and
// its gradient is given the end points that span its domain.
#ifndef PARSIMONY_MODELS_CLIPART_FINALIZE_H_
#define PARSIMONY_MODELS_CLIPART_FINALIZE_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"
#include "engine/status.h"
#include "models/clipart/search.h"
#include "models/clipart/segmentation.h"

namespace parsimony::models::clipart {

struct FinalizeOptions {
  // Extend opaque layers under the shapes they surround.
  bool extend_under = true;
  // An opaque layer reaches this far under the opaque layers drawn above
  // it, so that abutting shapes leave no seam. Range: [0, 8].
  int tuck_under_px = 1;
  // Border pixels look for a better region this far away (the erosion of
  // the segmentation). Range: [0, 16].
  int border_radius_px = 3;
  // potrace: speckles of at most this many pixels are dropped (>= 0), the
  // corner threshold (0: polygons, 1.334: no corners; range [0, 1.334]),
  // and the curve optimization tolerance (>= 0).
  int turd_size_px = 2;
  double alpha_max = 1.0;
  double opt_tolerance = 0.2;

  Status Check() const;
};

// One output layer, bottom first in the list.
struct ClipartLayer {
  Layer shape;          // outline (even-odd) and 2-stop gradient
  bool opaque = true;
  double min_opacity = 1, max_opacity = 1;  // over its domain
  int regions = 0;      // regions of the segmentation it covers
  int64_t area_px = 0;  // pixels of its domain
  cv::Mat mask;         // 8-bit, 255 on its domain
};

struct Finalized {
  std::vector<ClipartLayer> layers;
  cv::Mat labels;  // the segmentation with every border pixel assigned
  cv::Mat render;  // 8-bit BGR raster of the layers over their domains
};

StatusOr<Finalized> FinalizeLayers(const cv::Mat& bgr, const Segmentation& seg,
                                   const Decomposition& d, const FinalizeOptions& options);

// The closed outlines of the 255 pixels of an 8-bit mask, traced by
// libpotrace (pixel (x, y) is the square [x, x+1] x [y, y+1]).
StatusOr<std::vector<BezierPath>> TraceMask(const cv::Mat& mask, const FinalizeOptions& options);

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_FINALIZE_H_
