// `dpp compress` on images larger than a tile: the image is split
// (scheduler/tiles.h), every tile compressed concurrently as an independent
// model with its own random stream and a share of the points in proportion
// to its need, the points of each tile's core kept, then a seam pass
// re-anneals a band along every tile border with the other points fixed.
// The result is one global point set: the .dpp decoder is unchanged.
#ifndef PARSIMONY_SCHEDULER_DPP_TILED_H_
#define PARSIMONY_SCHEDULER_DPP_TILED_H_

#include <functional>
#include <vector>

#include "engine/executor.h"
#include "engine/status.h"

#include "models/dpp/compression.h"
#include "scheduler/tiles.h"

namespace parsimony::scheduler {

struct TiledCompressionOptions {
  models::dpp::CompressRunOptions run;
  TileOptions tiles;
  // Points besides the corners, shared by the tiles in proportion to their
  // residual error after a coarse greedy fit; -1: each tile by α alone.
  int total_points = -1;
  // When set (a compression of the whole image, e.g. an earlier tiled run),
  // each tile starts from its crop of it, grown or shrunk to its share of
  // total_points, and anneals from `start_temperature` (when below the
  // run's refinement temperature): a rerun refines instead of starting over.
  const models::dpp::CompressedImage* start = nullptr;
  double start_temperature = 1e-6;
  // Half-width in px of the band re-annealed along each tile border.
  int seam_px = 32;
  // How far past its margin a band's crop may widen to hold the triangles of
  // its free points (ExtendToTriangles in dpp_tiled.cc): where points are
  // sparse, triangles reach across flat regions. Bounded for memory.
  int seam_reach_px = 256;
  // Proposals of a seam band's annealing per free point (at least 5000).
  // 100 left the leaf photo's border bands 0.017 SSIM below its inner
  // ones; 1000 brings them within 0.007 for 25 % more time.
  int seam_proposals_per_point = 1000;
  // Asked between rounds from the tiles' threads (so it must be
  // thread-safe); true stops every tile's run with its best state so far
  // (--time-limit). Empty: never.
  std::function<bool()> should_stop;
};

// Tiled compression of `image`; `executor` runs the tiles (each tile's
// chains run serially on its thread), so the result is the same for any
// thread count. Also used for a single tile (then it is CompressImage).
StatusOr<models::dpp::CompressedImage> CompressTiled(const cv::Mat& image,
                                                     const TiledCompressionOptions& options,
                                                     ParallelExecutor& executor);

// For rate control across tiles without the whole image's statistics: for
// each of `totals` (ascending point counts for the whole image), every
// tile's crop of `merged` grown or shrunk to its share of that count
// (models::dpp::ResizePointSets on the tile) and scored by
// `scorer(tile image)(resized crop, index into totals)`, one scorer a tile
// (what it prepares from the tile's pixels, it prepares once); returns each
// total's scores averaged over the tiles, weighted by their cores' areas.
// The same for any thread count.
using TileScore = std::function<double(const models::dpp::CompressedImage&, size_t)>;
// The same resized crops, each tile's evaluation kept: for each tile (in
// tile order), for each of `totals`, what `evaluator(tile image)` returned.
struct TileEvaluation {
  std::vector<std::vector<double>> values;
  double core_area = 0;
  double padded_area = 0;
};
using TileEvaluate =
    std::function<std::vector<double>(const models::dpp::CompressedImage&, size_t)>;
StatusOr<std::vector<TileEvaluation>> EvaluateResizedTiles(
    const cv::Mat& image, const models::dpp::CompressedImage& merged,
    const std::vector<int>& totals, const TileOptions& tiles,
    const models::dpp::CompressionOptions& model, ParallelExecutor& executor,
    const std::function<TileEvaluate(const cv::Mat&)>& evaluator);
StatusOr<std::vector<double>> ScoreResizedTiles(
    const cv::Mat& image, const models::dpp::CompressedImage& merged,
    const std::vector<int>& totals, const TileOptions& tiles,
    const models::dpp::CompressionOptions& model, ParallelExecutor& executor,
    const std::function<TileScore(const cv::Mat&)>& scorer);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_TILED_H_
