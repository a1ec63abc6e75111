#include "scheduler/tiles.h"

#include <algorithm>
#include <string>

#include "engine/rng.h"

namespace parsimony::scheduler {

Status TileOptions::Check() const {
  if (tile_px < 64 || tile_px > 65535) {
    return InvalidArgument("TileOptions.tile_px = " + std::to_string(tile_px) +
                           " must be in [64, 65535]");
  }
  if (overlap_px < 0 || overlap_px > tile_px / 2) {
    return InvalidArgument("TileOptions.overlap_px = " + std::to_string(overlap_px) +
                           " must be in [0, tile_px / 2]");
  }
  return Status::Ok();
}

namespace {

// Cut points 0 = c_0 < ... < c_n = size of n parts as equal as integers allow.
std::vector<int> Cuts(int size, int parts) {
  std::vector<int> c(parts + 1);
  for (int i = 0; i <= parts; ++i) {
    c[i] = static_cast<int>(static_cast<int64_t>(size) * i / parts);
  }
  return c;
}

}  // namespace

std::vector<Tile> SplitIntoTiles(int width, int height, const TileOptions& options) {
  const int columns = std::max(1, (width + options.tile_px - 1) / options.tile_px);
  const int rows = std::max(1, (height + options.tile_px - 1) / options.tile_px);
  const std::vector<int> xs = Cuts(width, columns), ys = Cuts(height, rows);
  const cv::Rect image(0, 0, width, height);
  std::vector<Tile> tiles;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      Tile t;
      t.index = r * columns + c;
      t.row = r;
      t.column = c;
      t.core = cv::Rect(xs[c], ys[r], xs[c + 1] - xs[c], ys[r + 1] - ys[r]);
      const int m = options.overlap_px;
      t.padded = cv::Rect(t.core.x - m, t.core.y - m, t.core.width + 2 * m,
                          t.core.height + 2 * m) & image;
      tiles.push_back(t);
    }
  }
  return tiles;
}

uint64_t TileImageId(uint64_t image_id, int pass, int index) {
  return SplitMix64(image_id ^ SplitMix64((uint64_t(pass) << 32) | uint32_t(index)));
}

}  // namespace parsimony::scheduler
