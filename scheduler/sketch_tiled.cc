#include "scheduler/sketch_tiled.h"

#include <chrono>
#include <vector>

namespace parsimony::scheduler {

namespace sk = models::sketch;

Status TiledSketchOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(sketch.Check());
  return tiles.Check();
}

StatusOr<sk::SketchResult> VectorizeSketchTiled(const cv::Mat& gray,
                                                const TiledSketchOptions& options,
                                                const sk::SketchConstraints& constraints,
                                                ParallelExecutor& executor,
                                                const TemperingCallback& callback) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  if (gray.empty() || gray.type() != CV_8UC1) {
    return InvalidArgument("the sketch model needs a non-empty 8-bit gray image");
  }
  const std::vector<Tile> tiles = SplitIntoTiles(gray.cols, gray.rows, options.tiles);
  if (tiles.size() == 1) {
    return sk::VectorizeSketch(gray, options.sketch, constraints, executor, callback);
  }
  if (!constraints.empty()) {
    return InvalidArgument("--constraints work on drawings of one tile; this one is " +
                           std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                           ": raise --tile to at least " +
                           std::to_string(std::max(gray.cols, gray.rows)));
  }
  const auto t0 = std::chrono::steady_clock::now();
  sk::SkeletonOptions skeleton_options = options.sketch.skeleton;
  skeleton_options.threshold = sk::InkThreshold(gray, skeleton_options);

  sk::Skeleton page;
  page.ink = cv::Mat::zeros(gray.size(), CV_8UC1);
  page.skeleton = cv::Mat::zeros(gray.size(), CV_8UC1);
  page.thickness = cv::Mat::zeros(gray.size(), CV_32FC1);
  // Cores partition the page, so tiles write disjoint pixels; a tile keeps
  // the dots centred in its core (a line cut by the padding's edge leaves a
  // blob there, which lies in the overlap).
  StatusOr<std::vector<std::vector<sk::InkDot>>> dots = RunTiles<std::vector<sk::InkDot>>(
      tiles, executor, [&](const Tile& tile) -> StatusOr<std::vector<sk::InkDot>> {
        StatusOr<sk::Skeleton> s = sk::ExtractSkeleton(gray(tile.padded), skeleton_options);
        if (!s.ok()) return s.status();
        const cv::Rect core(tile.core.tl() - tile.padded.tl(), tile.core.size());
        s->ink(core).copyTo(page.ink(tile.core));
        s->skeleton(core).copyTo(page.skeleton(tile.core));
        s->thickness(core).copyTo(page.thickness(tile.core));
        std::vector<sk::InkDot> kept;
        const Vec2 offset(tile.padded.x, tile.padded.y);
        for (sk::InkDot dot : s->dots) {
          dot.centre += offset;
          const cv::Point p(static_cast<int>(dot.centre.x()), static_cast<int>(dot.centre.y()));
          if (tile.core.contains(p)) kept.push_back(dot);
        }
        return kept;
      });
  if (!dots.ok()) return dots.status();
  for (auto& tile_dots : *dots) page.dots.insert(page.dots.end(), tile_dots.begin(), tile_dots.end());
  const double skeleton_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<cv::Rect> cores;
  for (const Tile& t : tiles) cores.push_back(t.core);
  StatusOr<sk::SketchResult> result =
      sk::VectorizeSkeleton(gray, page, options.sketch, constraints, cores, executor, callback);
  if (result.ok()) result->skeleton_seconds = skeleton_seconds;
  return result;
}

}  // namespace parsimony::scheduler
