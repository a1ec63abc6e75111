// Tiles for images too large for one model run: a grid of cores that cover
// the image exactly once, each with a margin of context (the overlap) that
// its model sees but does not own, run concurrently on an executor. Any
// model can use it: a tile's result is keyed by the tile's index, never by
// the thread that computed it, so results do not depend on the thread count.
#ifndef PARSIMONY_SCHEDULER_TILES_H_
#define PARSIMONY_SCHEDULER_TILES_H_

#include <cstdint>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/status.h"

namespace parsimony::scheduler {

struct TileOptions {
  // Largest side of a tile's core in px; an image with both sides at most
  // this is one tile. Range: [64, 65535]. The default makes tiles of about
  // 1 MP.
  int tile_px = 1024;
  // Context around each core in px, clipped at the image border. Range:
  // [0, tile_px / 2].
  int overlap_px = 32;

  Status Check() const;
};

struct Tile {
  int index = 0;        // row-major: row * columns + column
  int row = 0, column = 0;
  cv::Rect core;        // the pixels this tile owns; the cores partition the image
  cv::Rect padded;      // core plus the overlap, clipped to the image
};

// The tiles of a width x height image: ceil(width / tile_px) columns and
// ceil(height / tile_px) rows of cores as equal as integers allow.
std::vector<Tile> SplitIntoTiles(int width, int height, const TileOptions& options);

// A random stream key per tile and pass, from the image's: tiles are keyed
// by index, never by the thread that runs them.
uint64_t TileImageId(uint64_t image_id, int pass, int index);

// Calls job(tile) for every tile on `executor` (concurrently when it has
// threads) and returns the results in tile order. The first failing tile's
// Status (in tile order) is returned instead when any fails.
template <typename Result>
StatusOr<std::vector<Result>> RunTiles(const std::vector<Tile>& tiles, ParallelExecutor& executor,
                                       const std::function<StatusOr<Result>(const Tile&)>& job) {
  std::vector<StatusOr<Result>> results(tiles.size(), Status(StatusCode::kInternal, "not run"));
  executor.ParallelFor(static_cast<int>(tiles.size()),
                       [&](int i) { results[i] = job(tiles[i]); });
  std::vector<Result> out;
  out.reserve(tiles.size());
  for (auto& r : results) {
    if (!r.ok()) return r.status();
    out.push_back(std::move(r).value());
  }
  return out;
}

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_TILES_H_
