// `parsimony sketch` on scans larger than a tile (an A3 page at 600 dpi is
// 64 MP): the pixel stages run in tiles (scheduler/tiles.h), concurrently,
// each tile's skeleton kept in its core and stitched into one page-sized
// skeleton; the graph is built once from it, so a line that crosses a tile
// border is one chain of pixels, not two halves to be joined. The
// exploration is then split by the same cores (models/sketch/explore.h) and
// a seam pass re-anneals the curves that meet on a border. What a tile needs
// in memory is its own pixels' intermediates; the page keeps its gray image,
// ink, skeleton and thickness.
#ifndef PARSIMONY_SCHEDULER_SKETCH_TILED_H_
#define PARSIMONY_SCHEDULER_SKETCH_TILED_H_

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/status.h"
#include "engine/tempering.h"
#include "models/sketch/sketch.h"
#include "scheduler/tiles.h"

namespace parsimony::scheduler {

struct TiledSketchOptions {
  models::sketch::SketchOptions sketch;
  // The default core is 2048 px (4 MP: drawings up to that size run as one
  // tile, as before tiles existed). The overlap holds the context a
  // skeleton near a core's border depends on, which is more than the
  // widest line: whether the paper on the two sides of a line is one region
  // (it closes around a line's end) changes how its junctions are
  // skeletonized. On a 9 px drawing in 450 px tiles, the tiled run's mean
  // distance to the true curves was 0.052 px above the untiled run's at a
  // 64 px overlap, 0.034-0.056 at 128 (two chain counts), 0.034 at 192 and
  // 0.012 at 200: a few regions decide it, case by case.
  TileOptions tiles{2048, 192};

  Status Check() const;
};

// Vectorizes `gray` (CV_8UC1) as VectorizeSketch does, in tiles when it is
// larger than one; the same result for any thread count. Constraints are
// only for one-tile drawings.
StatusOr<models::sketch::SketchResult> VectorizeSketchTiled(
    const cv::Mat& gray, const TiledSketchOptions& options,
    const models::sketch::SketchConstraints& constraints, ParallelExecutor& executor,
    const TemperingCallback& callback = {});

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_SKETCH_TILED_H_
