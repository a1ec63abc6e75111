// `dpp lines` on images larger than a tile: the image is split
// (scheduler/tiles.h), every tile's network extracted concurrently as an
// independent model with its own random stream, each tile's lines clipped
// to its core, and the pieces that meet across a tile border joined into
// one polyline. A line crossing a border is seen by both tiles within the
// overlap, so its two clipped halves end within a pixel or two of each other
// on the border.
#ifndef PARSIMONY_SCHEDULER_DPP_LINES_TILED_H_
#define PARSIMONY_SCHEDULER_DPP_LINES_TILED_H_

#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/geometry.h"
#include "engine/status.h"
#include "engine/summary.h"
#include "engine/tempering.h"
#include "models/dpp/lines.h"
#include "scheduler/tiles.h"

namespace parsimony::scheduler {

struct TiledLineOptions {
  // `run.anneal.proposals` is the budget of each tile (a tile is a full
  // model run), not of the whole image.
  models::dpp::LineRunOptions run;
  TileOptions tiles;
  // Two line ends near a tile border closer than this (px) are joined; > 0.
  // The two tiles' lines cross a border within a pixel or two of each
  // other, but one may stop a few px short of it (at 4 px, 3 of 17
  // crossings of a generated vessel tree stayed apart at 4.2-5 px).
  double join_px = 6;
  // >= 2: further passes on the image shrunk by this factor (rounded down
  // to a power of two), ..., 4, 2 find lines wider than the band (a leaf's
  // midrib, 13-17 px against --band 3); their lines are added where they
  // run farther than `coarse_min_distance_px` from every line found
  // before, over at least `coarse_min_length_px`. 0 or 1: one pass.
  int coarse_factor = 0;
  double coarse_min_distance_px = 5;
  double coarse_min_length_px = 30;
  // Each coarse pass's tiles run this fraction of `run.anneal.proposals`
  // (at least 1000). They look for a few wide lines, not for every thin
  // one. Range: (0, 1].
  double coarse_budget = 0.5;
  // Asked between rounds from the tiles' threads (so it must be
  // thread-safe); true stops every tile's run with its best state so far.
  std::function<bool()> should_stop;

  Status Check() const;
};

struct TiledLineNetwork {
  models::dpp::LineNetwork network;
  int num_tiles = 1;
  int num_joins = 0;  // line ends joined across tile borders
  int num_coarse_lines = 0;  // lines added by the coarse passes
};

// The line network of `image`; `executor` runs the tiles (each tile's
// chains serially on its thread), so the result is the same for any thread
// count. An image of one tile is ExtractLineNetwork on `executor` with
// `callback` (which then also decides when to stop) and `summary`.
StatusOr<TiledLineNetwork> ExtractLinesTiled(const cv::Mat& image, const TiledLineOptions& options,
                                             ParallelExecutor& executor,
                                             const TemperingCallback& callback = {},
                                             RunSummary* summary = nullptr);

// The parts of `candidates` farther than `min_distance_px` from every line
// of `found` (within an image of `size`), each at least `min_length_px`
// long; a part whose end stops within 2·min_distance_px + 1 of a line of
// `found` is carried on to that line's nearest pixel.
std::vector<Polyline> LinesAwayFrom(const std::vector<Polyline>& candidates,
                                    const std::vector<Polyline>& found, cv::Size size,
                                    double min_distance_px, double min_length_px);

// The parts of `line` inside `rect` (x in [x0, x1], y in [y0, y1]), each
// an open polyline; a closed line is opened where it leaves the rectangle.
std::vector<Polyline> ClipPolyline(const Polyline& line, const cv::Rect2d& rect);

// Joins the open polylines of `lines` whose ends lie within `join_px` of
// each other, end to end, pairing closest ends first; only ends for which
// `joinable` is true take part, and an end joins at most one other. Lines
// whose two ends join each other become closed.
std::vector<Polyline> JoinEnds(std::vector<Polyline> lines, double join_px,
                               const std::function<bool(const Vec2&)>& joinable, int* num_joins);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_LINES_TILED_H_
