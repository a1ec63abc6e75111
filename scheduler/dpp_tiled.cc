#include "scheduler/dpp_tiled.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

dpp::CompressedImage Crop(const dpp::CompressedImage& global, const cv::Rect& rect) {
  dpp::CompressedImage out;
  out.width = rect.width;
  out.height = rect.height;
  const double w = rect.width, h = rect.height;
  out.points = {{0, 0}, {w, 0}, {0, h}, {w, h}};
  out.colors.assign(4, {0.5, 0.5, 0.5});
  // Crop corners take the colour of the nearest point: they touch only
  // triangles of the fixed margin, whose error is constant in the pass.
  std::vector<double> best(4, 1e300);
  for (size_t i = 0; i < global.points.size(); ++i) {
    const double x = global.points[i][0] - rect.x, y = global.points[i][1] - rect.y;
    for (int k = 0; k < 4; ++k) {
      const double d = std::hypot(x - out.points[k][0], y - out.points[k][1]);
      if (d < best[k]) {
        best[k] = d;
        out.colors[k] = global.colors[i];
      }
    }
    if (i < 4 || x <= 0 || y <= 0 || x >= w || y >= h) continue;
    out.points.push_back({x, y});
    out.colors.push_back(global.colors[i]);
  }
  return out;
}

bool Inside(const std::array<double, 2>& p, const cv::Rect2d& r) {
  return p[0] >= r.x && p[1] >= r.y && p[0] < r.br().x && p[1] < r.br().y;
}

// Widens each band's crop (`bands[i].padded`, `free[i]` relative to it) to
// the triangles of `merged` that have a vertex in its free region, by at most
// `reach` px a side: where points are few, a triangle can reach from one
// tile far across the flat region of the next, which no tile's model saw (a
// 1448 x 1448 leaf at 1.2 KB of points: a streak of leaf green over the
// white background, from the leaf in one tile to the image's corner in the
// other); a band that sees only its own width cannot tell that a birth in it
// would end the streak.
void ExtendToTriangles(const dpp::CompressedImage& merged, int reach, std::vector<Tile>* bands,
                       std::vector<cv::Rect2d>* free) {
  std::vector<cv::Rect2d> in_image;
  // x0, y0, x1, y1 of what each band's triangles cover.
  std::vector<std::array<double, 4>> reached;
  for (size_t i = 0; i < bands->size(); ++i) {
    const cv::Rect& p = (*bands)[i].padded;
    in_image.emplace_back((*free)[i].x + p.x, (*free)[i].y + p.y, (*free)[i].width,
                          (*free)[i].height);
    reached.push_back({double(p.x), double(p.y), double(p.br().x), double(p.br().y)});
  }
  for (const auto& tri : dpp::TriangulatePoints(merged)) {
    for (size_t i = 0; i < bands->size(); ++i) {
      if (!Inside(merged.points[tri[0]], in_image[i]) &&
          !Inside(merged.points[tri[1]], in_image[i]) &&
          !Inside(merged.points[tri[2]], in_image[i])) {
        continue;
      }
      for (const int v : tri) {
        auto& r = reached[i];
        r = {std::min(r[0], merged.points[v][0]), std::min(r[1], merged.points[v][1]),
             std::max(r[2], merged.points[v][0]), std::max(r[3], merged.points[v][1])};
      }
    }
  }
  const cv::Rect image_rect(0, 0, merged.width, merged.height);
  for (size_t i = 0; i < bands->size(); ++i) {
    Tile& b = (*bands)[i];
    const cv::Rect limit(b.padded.x - reach, b.padded.y - reach, b.padded.width + 2 * reach,
                         b.padded.height + 2 * reach);
    const auto& r = reached[i];
    const int x0 = static_cast<int>(std::floor(r[0])), y0 = static_cast<int>(std::floor(r[1]));
    const cv::Rect grown(x0, y0, static_cast<int>(std::ceil(r[2])) - x0,
                         static_cast<int>(std::ceil(r[3])) - y0);
    const cv::Rect padded = (b.padded | (grown & limit)) & image_rect;
    (*free)[i].x = in_image[i].x - padded.x;
    (*free)[i].y = in_image[i].y - padded.y;
    b.padded = b.core = padded;
  }
}

}  // namespace

StatusOr<dpp::CompressedImage> CompressTiled(const cv::Mat& image,
                                             const TiledCompressionOptions& options,
                                             ParallelExecutor& executor) {
  PARSIMONY_RETURN_IF_ERROR(options.tiles.Check());
  PARSIMONY_RETURN_IF_ERROR(options.run.Check());
  const std::vector<Tile> tiles = SplitIntoTiles(image.cols, image.rows, options.tiles);
  SerialExecutor serial;
  const TemperingCallback go_on = [&](const TemperingProgress&) {
    return !(options.should_stop && options.should_stop());
  };
  if (tiles.size() == 1) {
    dpp::CompressRunOptions o = options.run;
    if (options.total_points >= 0) o.model.max_points = options.total_points;
    return dpp::CompressImage(image, o, executor, go_on);
  }

  // Shares of the points: by each tile's residual error after a coarse fit,
  // scaled to its core (the padded crop is what the tile's model sees).
  std::vector<int> caps(tiles.size(), -1);
  if (options.total_points >= 0) {
    StatusOr<std::vector<double>> need = RunTiles<double>(
        tiles, executor, [&](const Tile& t) -> StatusOr<double> {
          const double e = dpp::ResidualError(image(t.padded), 32);
          return e * t.core.area() / t.padded.area();
        });
    if (!need.ok()) return need.status();
    double total = 0;
    for (double n : *need) total += n;
    for (size_t i = 0; i < tiles.size(); ++i) {
      const double share = total > 0 ? (*need)[i] / total : 1.0 / tiles.size();
      const double core_points = options.total_points * share;
      caps[i] = static_cast<int>(
          std::lround(core_points * tiles[i].padded.area() / tiles[i].core.area()));
    }
  }

  StatusOr<std::vector<dpp::CompressedImage>> parts = RunTiles<dpp::CompressedImage>(
      tiles, executor, [&](const Tile& t) -> StatusOr<dpp::CompressedImage> {
        dpp::CompressRunOptions o = options.run;
        o.model.max_points = caps[t.index];
        o.image_id = TileImageId(options.run.image_id, 0, t.index);
        if (caps[t.index] >= 0) {
          o.proposals = std::max<int64_t>(
              30000, options.run.proposals * caps[t.index] / std::max(1, options.total_points));
        }
        if (options.start != nullptr) {
          o.refine_initial_temperature =
              std::min(o.refine_initial_temperature, options.start_temperature);
          return dpp::CompressImageFrom(image(t.padded), Crop(*options.start, t.padded), o,
                                        serial, go_on);
        }
        return dpp::CompressImage(image(t.padded), o, serial, go_on);
      });
  if (!parts.ok()) return parts.status();

  // Merge: the image's corners (from the tiles that hold them), the
  // corners of the tiles' cores on the image's border, then every tile's
  // points that fall in its core. Each tile's model leaned on its own
  // corners: where few points cover a flat region, dropping them let one
  // triangle reach from an edge far into it (a 1448 x 1448 leaf at 1.2 KB
  // of points: streaks of leaf green across the white background from the
  // borders' midpoints).
  dpp::CompressedImage merged;
  merged.width = image.cols;
  merged.height = image.rows;
  const double w = image.cols, h = image.rows;
  merged.points = {{0, 0}, {w, 0}, {0, h}, {w, h}};
  merged.colors.assign(4, {0.5, 0.5, 0.5});
  // A core corner's colour: the mean of what the tiles around it gave
  // their nearest corner, or the point nearest to it (the padded tiles'
  // corners lie outside the core).
  std::map<std::pair<int, int>, std::pair<std::array<double, 3>, int>> core_corners;
  for (const Tile& t : tiles) {
    const dpp::CompressedImage& part = (*parts)[t.index];
    for (const auto& [cx, cy] : {std::pair{t.core.x, t.core.y}, {t.core.br().x, t.core.y},
                                 {t.core.x, t.core.br().y}, {t.core.br().x, t.core.br().y}}) {
      const bool on_left_or_right = cx == 0 || cx == image.cols;
      const bool on_top_or_bottom = cy == 0 || cy == image.rows;
      // Inside the image the seam bands cross at a core corner, and re-fit it.
      if (!on_left_or_right && !on_top_or_bottom) continue;
      const bool image_corner = on_left_or_right && on_top_or_bottom;
      size_t nearest = 0;
      double best = 1e300;
      for (size_t i = 0; i < part.points.size(); ++i) {
        const double d = std::hypot(part.points[i][0] + t.padded.x - cx,
                                    part.points[i][1] + t.padded.y - cy);
        if (d < best) {
          best = d;
          nearest = i;
        }
      }
      const std::array<double, 3>& c = part.colors[nearest];
      if (image_corner) {
        for (int k = 0; k < 4; ++k) {
          if (merged.points[k][0] == cx && merged.points[k][1] == cy) merged.colors[k] = c;
        }
        continue;
      }
      auto& [sum, count] = core_corners[{cx, cy}];
      for (int k = 0; k < 3; ++k) sum[k] += c[k];
      ++count;
    }
  }
  for (const auto& [at, colour] : core_corners) {
    const auto& [sum, count] = colour;
    merged.points.push_back({double(at.first), double(at.second)});
    merged.colors.push_back({sum[0] / count, sum[1] / count, sum[2] / count});
  }
  for (const Tile& t : tiles) {
    const dpp::CompressedImage& part = (*parts)[t.index];
    for (size_t i = 4; i < part.points.size(); ++i) {
      const double x = part.points[i][0] + t.padded.x, y = part.points[i][1] + t.padded.y;
      // A point on a core's corner is that corner, already merged.
      if (core_corners.count({static_cast<int>(x), static_cast<int>(y)}) != 0 &&
          x == std::floor(x) && y == std::floor(y)) {
        continue;
      }
      if (Inside({x, y}, cv::Rect2d(t.core))) {
        merged.points.push_back({x, y});
        merged.colors.push_back(part.colors[i]);
      }
    }
  }

  // Seams: vertical borders first, then horizontal ones (which cross them),
  // each pass's bands disjoint and run concurrently.
  int columns = 0, rows = 0;
  for (const Tile& t : tiles) {
    columns = std::max(columns, t.column + 1);
    rows = std::max(rows, t.row + 1);
  }
  const int band = options.seam_px, margin = options.seam_px;
  // Past a time limit the seams stay as the tiles left them: a visible
  // border beats a job that overruns its limit several times.
  const bool stopped = options.should_stop && options.should_stop();
  for (int pass = 1; pass <= 2 && !stopped; ++pass) {
    std::vector<Tile> bands;
    std::vector<cv::Rect2d> free;
    for (const Tile& t : tiles) {
      const bool vertical = pass == 1;
      if (vertical ? (t.row != 0 || t.column == 0) : (t.column != 0 || t.row == 0)) continue;
      const int cut = vertical ? t.core.x : t.core.y;
      Tile b;
      b.index = static_cast<int>(bands.size());
      const cv::Rect image_rect(0, 0, image.cols, image.rows);
      if (vertical) {
        b.padded = cv::Rect(cut - band - margin, 0, 2 * (band + margin), image.rows) & image_rect;
        free.emplace_back(cut - band - b.padded.x, 0, 2 * band, b.padded.height);
      } else {
        b.padded = cv::Rect(0, cut - band - margin, image.cols, 2 * (band + margin)) & image_rect;
        free.emplace_back(0, cut - band - b.padded.y, b.padded.width, 2 * band);
      }
      b.core = b.padded;
      bands.push_back(b);
    }
    if (bands.empty()) continue;
    // Each band weighs its error per pixel of its own width, as before it
    // was widened: the seam pass's trade-off stays the same wherever the
    // triangles are small.
    std::vector<double> band_pixels;
    for (const Tile& b : bands) band_pixels.push_back(b.padded.area());
    ExtendToTriangles(merged, options.seam_reach_px, &bands, &free);
    StatusOr<std::vector<dpp::CompressedImage>> refined = RunTiles<dpp::CompressedImage>(
        bands, executor, [&](const Tile& b) -> StatusOr<dpp::CompressedImage> {
          const dpp::CompressedImage crop = Crop(merged, b.padded);
          int free_points = 0;
          for (size_t i = 4; i < crop.points.size(); ++i) free_points += Inside(crop.points[i], free[b.index]);
          dpp::CompressRunOptions o = options.run;
          o.image_id = TileImageId(options.run.image_id, pass, b.index);
          o.model.fidelity_pixels = band_pixels[b.index];
          o.proposals = std::max<int64_t>(
              5000, int64_t{options.seam_proposals_per_point} * std::max(1, free_points));
          return dpp::RefineRegion(image(b.padded), crop, free[b.index], o, serial);
        });
    if (!refined.ok()) return refined.status();
    // Points of each band's free region replace the merged ones there.
    dpp::CompressedImage next;
    next.width = merged.width;
    next.height = merged.height;
    auto in_any_band = [&](const std::array<double, 2>& p) {
      for (const Tile& b : bands) {
        const cv::Rect2d f(free[b.index].x + b.padded.x, free[b.index].y + b.padded.y,
                           free[b.index].width, free[b.index].height);
        if (Inside(p, f)) return true;
      }
      return false;
    };
    for (size_t i = 0; i < merged.points.size(); ++i) {
      if (i >= 4 && in_any_band(merged.points[i])) continue;
      next.points.push_back(merged.points[i]);
      next.colors.push_back(merged.colors[i]);
    }
    for (const Tile& b : bands) {
      const dpp::CompressedImage& r = (*refined)[b.index];
      for (size_t i = 4; i < r.points.size(); ++i) {
        if (!Inside(r.points[i], free[b.index])) continue;
        next.points.push_back({r.points[i][0] + b.padded.x, r.points[i][1] + b.padded.y});
        next.colors.push_back(r.colors[i]);
      }
    }
    merged = std::move(next);
  }
  return merged;
}

StatusOr<std::vector<TileEvaluation>> EvaluateResizedTiles(
    const cv::Mat& image, const dpp::CompressedImage& merged, const std::vector<int>& totals,
    const TileOptions& tile_options, const dpp::CompressionOptions& model,
    ParallelExecutor& executor, const std::function<TileEvaluate(const cv::Mat&)>& evaluator) {
  PARSIMONY_RETURN_IF_ERROR(tile_options.Check());
  const std::vector<Tile> tiles = SplitIntoTiles(image.cols, image.rows, tile_options);
  const double n = std::max<double>(1, static_cast<double>(merged.points.size()) - 4);
  return RunTiles<TileEvaluation>(
      tiles, executor, [&](const Tile& t) -> StatusOr<TileEvaluation> {
        const dpp::CompressedImage crop = Crop(merged, t.padded);
        const double share = (static_cast<double>(crop.points.size()) - 4) / n;
        std::vector<int> targets;
        for (const int total : totals) {
          targets.push_back(std::max(0, static_cast<int>(std::lround(share * total))));
        }
        TileEvaluation out;
        out.core_area = t.core.area();
        out.padded_area = t.padded.area();
        const cv::Mat tile_image = image(t.padded);
        const TileEvaluate evaluate = evaluator(tile_image);
        PARSIMONY_RETURN_IF_ERROR(dpp::ResizePointSets(
            tile_image, crop, targets, model, [&](dpp::CompressedImage set) {
              out.values.push_back(evaluate(set, out.values.size()));
              return true;
            }));
        return out;
      });
}

StatusOr<std::vector<double>> ScoreResizedTiles(
    const cv::Mat& image, const dpp::CompressedImage& merged, const std::vector<int>& totals,
    const TileOptions& tile_options, const dpp::CompressionOptions& model,
    ParallelExecutor& executor,
    const std::function<TileScore(const cv::Mat&)>& scorer) {
  StatusOr<std::vector<TileEvaluation>> per_tile = EvaluateResizedTiles(
      image, merged, totals, tile_options, model, executor,
      [&](const cv::Mat& tile) -> TileEvaluate {
        return [score = scorer(tile)](const dpp::CompressedImage& set, size_t i) {
          return std::vector<double>{score(set, i)};
        };
      });
  if (!per_tile.ok()) return per_tile.status();
  std::vector<double> mean(totals.size(), 0.0);
  double area = 0;
  for (const TileEvaluation& t : *per_tile) {
    area += t.core_area;
    for (size_t i = 0; i < totals.size(); ++i) mean[i] += t.core_area * t.values[i][0];
  }
  for (double& m : mean) m /= std::max(1.0, area);
  return mean;
}

}  // namespace parsimony::scheduler
