#include "scheduler/dpp_lines_tiled.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <tuple>

#include <opencv2/imgproc.hpp>

namespace parsimony::scheduler {

namespace dpp = models::dpp;

Status TiledLineOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(run.Check());
  PARSIMONY_RETURN_IF_ERROR(tiles.Check());
  if (!(join_px > 0)) {
    return InvalidArgument("TiledLineOptions.join_px = " + std::to_string(join_px) +
                           " must be > 0");
  }
  if (!(coarse_budget > 0 && coarse_budget <= 1)) {
    return InvalidArgument("TiledLineOptions.coarse_budget = " + std::to_string(coarse_budget) +
                           " must be in (0, 1]");
  }
  if (coarse_factor < 0 || coarse_factor > 64 || !(coarse_min_distance_px >= 0) ||
      !(coarse_min_length_px >= 0)) {
    return InvalidArgument("TiledLineOptions.coarse_factor = " + std::to_string(coarse_factor) +
                           " must be in [0, 64], the coarse distances >= 0");
  }
  return Status::Ok();
}

namespace {

// Liang–Barsky: the parameters [t0, t1] of segment pq inside `r`; false
// when it misses.
bool ClipSegment(const Vec2& p, const Vec2& q, const cv::Rect2d& r, double* t0, double* t1) {
  const Vec2 d = q - p;
  *t0 = 0;
  *t1 = 1;
  const double num[4] = {p.x() - r.x, r.x + r.width - p.x(), p.y() - r.y, r.y + r.height - p.y()};
  const double den[4] = {-d.x(), d.x(), -d.y(), d.y()};
  for (int k = 0; k < 4; ++k) {
    if (den[k] == 0) {
      if (num[k] < 0) return false;
      continue;
    }
    const double t = num[k] / den[k];  // den t <= num inside
    if (den[k] < 0) {
      *t0 = std::max(*t0, t);
    } else {
      *t1 = std::min(*t1, t);
    }
  }
  return *t0 <= *t1;
}

void AppendPoint(const Vec2& p, Polyline* l) {
  if (l->points.empty() || (l->points.back() - p).norm() > 1e-9) l->points.push_back(p);
}

}  // namespace

std::vector<Polyline> ClipPolyline(const Polyline& line, const cv::Rect2d& rect) {
  std::vector<Polyline> out;
  const std::vector<Vec2>& pts = line.points;
  if (pts.size() < 2) return out;
  const size_t segments = line.closed ? pts.size() : pts.size() - 1;
  Polyline current;
  bool open_at_start = false;  // the first piece begins at pts[0], inside
  auto flush = [&] {
    if (current.points.size() >= 2) out.push_back(current);
    current = Polyline();
  };
  for (size_t i = 0; i < segments; ++i) {
    const Vec2& p = pts[i];
    const Vec2& q = pts[(i + 1) % pts.size()];
    double t0, t1;
    if (!ClipSegment(p, q, rect, &t0, &t1)) {
      flush();
      continue;
    }
    if (t0 > 0) flush();  // enters here
    if (i == 0 && t0 == 0) open_at_start = true;
    AppendPoint(p + t0 * (q - p), &current);
    AppendPoint(p + t1 * (q - p), &current);
    if (t1 < 1) flush();  // leaves here
  }
  if (out.empty() && open_at_start && line.closed && current.points.size() >= pts.size()) {
    return {line};  // all inside
  }
  if (current.points.size() >= 2) {
    // A closed line that runs inside through pts[0]: its last piece and its
    // first are one.
    if (line.closed && open_at_start && !out.empty() &&
        (current.points.back() - out.front().points.front()).norm() < 1e-9) {
      current.points.pop_back();
      current.points.insert(current.points.end(), out.front().points.begin(),
                            out.front().points.end());
      out.front() = current;
    } else {
      out.push_back(current);
    }
  }
  return out;
}

std::vector<Polyline> JoinEnds(std::vector<Polyline> lines, double join_px,
                               const std::function<bool(const Vec2&)>& joinable, int* num_joins) {
  // End 2i is the front of line i, 2i + 1 its back.
  auto end_point = [&](int e) -> const Vec2& {
    const Polyline& l = lines[e / 2];
    return e % 2 == 0 ? l.points.front() : l.points.back();
  };
  std::vector<int> ends;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].closed || lines[i].points.size() < 2) continue;
    for (int k = 0; k < 2; ++k) {
      if (joinable(end_point(2 * static_cast<int>(i) + k))) ends.push_back(2 * i + k);
    }
  }
  // Candidate pairs by distance, closest first; the end index breaks ties
  // so that the result does not depend on the sort's implementation.
  std::vector<std::tuple<double, int, int>> pairs;
  std::sort(ends.begin(), ends.end(),
            [&](int a, int b) { return end_point(a).x() < end_point(b).x(); });
  for (size_t a = 0; a < ends.size(); ++a) {
    for (size_t b = a + 1; b < ends.size(); ++b) {
      const Vec2 pa = end_point(ends[a]), pb = end_point(ends[b]);
      if (pb.x() - pa.x() > join_px) break;
      if (ends[a] / 2 == ends[b] / 2 && lines[ends[a] / 2].points.size() < 3) continue;
      const double d = (pa - pb).norm();
      if (d <= join_px) {
        pairs.emplace_back(d, std::min(ends[a], ends[b]), std::max(ends[a], ends[b]));
      }
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> link(2 * lines.size(), -1);
  int joins = 0;
  for (const auto& [d, a, b] : pairs) {
    if (link[a] >= 0 || link[b] >= 0) continue;
    link[a] = b;
    link[b] = a;
    ++joins;
  }
  if (num_joins) *num_joins = joins;

  std::vector<Polyline> out;
  std::vector<bool> used(lines.size(), false);
  // Walks from end `start` of its line through the links; true when it came
  // back to where it began (a cycle).
  auto walk = [&](int start) {
    Polyline chain;
    int e = start;
    while (true) {
      const int i = e / 2;
      used[i] = true;
      const std::vector<Vec2>& p = lines[i].points;
      if (e % 2 == 0) {
        for (const Vec2& v : p) AppendPoint(v, &chain);
      } else {
        for (auto it = p.rbegin(); it != p.rend(); ++it) AppendPoint(*it, &chain);
      }
      const int next = link[e ^ 1];
      if (next < 0) break;
      if (next == start) {
        chain.closed = true;
        break;
      }
      e = next;
    }
    if (chain.closed && chain.points.size() > 1 &&
        (chain.points.front() - chain.points.back()).norm() < 1e-9) {
      chain.points.pop_back();
    }
    out.push_back(chain);
  };
  for (size_t i = 0; i < lines.size(); ++i) {
    if (used[i]) continue;
    if (lines[i].closed || lines[i].points.size() < 2) {
      used[i] = true;
      out.push_back(lines[i]);
    } else if (link[2 * i] < 0) {
      walk(2 * static_cast<int>(i));
    } else if (link[2 * i + 1] < 0) {
      walk(2 * static_cast<int>(i) + 1);
    }
  }
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!used[i]) walk(2 * static_cast<int>(i));  // cycles
  }
  return out;
}

namespace {

StatusOr<TiledLineNetwork> ExtractAtOneScale(const cv::Mat& image, const TiledLineOptions& options,
                                             ParallelExecutor& executor,
                                             const TemperingCallback& callback,
                                             RunSummary* summary) {
  const std::vector<Tile> tiles = SplitIntoTiles(image.cols, image.rows, options.tiles);
  const TemperingCallback go_on = [&](const TemperingProgress&) {
    return !(options.should_stop && options.should_stop());
  };
  TiledLineNetwork out;
  out.num_tiles = static_cast<int>(tiles.size());
  if (tiles.size() == 1) {
    const TemperingCallback single = [&](const TemperingProgress& p) {
      return go_on(p) && (!callback || callback(p));
    };
    StatusOr<dpp::LineNetwork> n =
        dpp::ExtractLineNetwork(image, options.run, executor, single, summary);
    if (!n.ok()) return n.status();
    out.network = std::move(n).value();
    return out;
  }
  // Decided once on the whole image: a tile all background or all leaf
  // would decide otherwise than its neighbours.
  const dpp::LinePolarity polarity = dpp::ResolvePolarity(options.run.model.polarity, image);
  SerialExecutor serial;
  StatusOr<std::vector<dpp::LineNetwork>> parts = RunTiles<dpp::LineNetwork>(
      tiles, executor, [&](const Tile& t) -> StatusOr<dpp::LineNetwork> {
        dpp::LineRunOptions o = options.run;
        o.model.polarity = polarity;
        o.anneal.image_id = TileImageId(options.run.anneal.image_id, 0, t.index);
        return dpp::ExtractLineNetwork(image(t.padded), o, serial, go_on);
      });
  if (!parts.ok()) return parts.status();

  std::vector<Polyline> pieces;
  for (const Tile& t : tiles) {
    const dpp::LineNetwork& part = (*parts)[t.index];
    out.network.num_points += part.num_points;
    out.network.num_dropped_edges += part.num_dropped_edges;
    const Vec2 offset(t.padded.x, t.padded.y);
    for (Polyline l : part.lines) {
      for (Vec2& p : l.points) p += offset;
      for (Polyline& c : ClipPolyline(l, cv::Rect2d(t.core))) pieces.push_back(std::move(c));
    }
  }
  // The borders between tiles (not the image's own).
  std::vector<int> xs, ys;
  for (const Tile& t : tiles) {
    if (t.core.x > 0) xs.push_back(t.core.x);
    if (t.core.y > 0) ys.push_back(t.core.y);
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  const double reach = options.join_px;
  auto near_border = [&](const Vec2& p) {
    for (int x : xs) {
      if (std::abs(p.x() - x) <= reach) return true;
    }
    for (int y : ys) {
      if (std::abs(p.y() - y) <= reach) return true;
    }
    return false;
  };
  out.network.lines = JoinEnds(std::move(pieces), options.join_px, near_border, &out.num_joins);
  for (const Polyline& l : out.network.lines) {
    const int n = static_cast<int>(l.points.size());
    out.network.num_active_edges += l.closed ? n : std::max(0, n - 1);
  }
  return out;
}

}  // namespace

std::vector<Polyline> LinesAwayFrom(const std::vector<Polyline>& candidates,
                                    const std::vector<Polyline>& found, cv::Size size,
                                    double min_distance_px, double min_length_px) {
  cv::Mat mask(size, CV_8U, cv::Scalar(255));
  for (const Polyline& l : found) {
    std::vector<cv::Point> pts;
    for (const Vec2& p : l.points) pts.emplace_back(cvFloor(p.x()), cvFloor(p.y()));
    cv::polylines(mask, pts, l.closed, cv::Scalar(0), 1, cv::LINE_8);
  }
  cv::Mat distance, labels;
  cv::distanceTransform(mask, distance, labels, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  // The found pixel each label stands for.
  std::vector<cv::Point> labelled(1);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      if (mask.at<uint8_t>(y, x) != 0) continue;
      const int label = labels.at<int>(y, x);
      if (label >= static_cast<int>(labelled.size())) labelled.resize(label + 1);
      labelled[label] = cv::Point(x, y);
    }
  }
  auto pixel = [&](const Vec2& p) {
    // Pixel (i, j) covers [i, i + 1) x [j, j + 1) (engine/geometry.h).
    return cv::Point(std::clamp(cvFloor(p.x()), 0, size.width - 1),
                     std::clamp(cvFloor(p.y()), 0, size.height - 1));
  };
  auto far = [&](const Vec2& p) { return distance.at<float>(pixel(p)) > min_distance_px; };
  // A run that stops because it came near a found line is carried on to
  // that line, so that a wide line meets the network where a finer line
  // joins it instead of stopping a few px short.
  const double reach = 2 * min_distance_px + 1;
  auto attach = [&](const Vec2& end) -> std::optional<Vec2> {
    if (found.empty()) return std::nullopt;
    const cv::Point at = pixel(end);
    if (distance.at<float>(at) > reach) return std::nullopt;
    const cv::Point q = labelled[labels.at<int>(at)];
    return Vec2(q.x + 0.5, q.y + 0.5);
  };
  std::vector<Polyline> out;
  Polyline run;
  double run_length = 0;
  auto flush = [&] {
    if (run.points.size() >= 2 && run_length >= min_length_px) {
      if (auto q = attach(run.points.front())) run.points.insert(run.points.begin(), *q);
      if (auto q = attach(run.points.back())) run.points.push_back(*q);
      out.push_back(run);
    }
    run.points.clear();
    run_length = 0;
  };
  for (const Polyline& l : candidates) {
    const size_t n = l.points.size();
    for (size_t i = 0; i + 1 < n + (l.closed ? 1 : 0); ++i) {
      const Vec2 a = l.points[i], b = l.points[(i + 1) % n];
      const double length = (b - a).norm();
      const int steps = std::max(1, static_cast<int>(std::ceil(length)));
      // Samples every pixel; a run keeps the candidate's own vertices and
      // the samples where it starts and stops.
      for (int k = i == 0 ? 0 : 1; k <= steps; ++k) {
        const Vec2 p = a + (b - a) * (double(k) / steps);
        if (!far(p)) {
          flush();
          continue;
        }
        if (!run.points.empty()) run_length += (p - run.points.back()).norm();
        if (run.points.empty() || k == steps || !far(a + (b - a) * (double(k + 1) / steps))) {
          run.points.push_back(p);
        }
      }
    }
    flush();
  }
  return out;
}

StatusOr<TiledLineNetwork> ExtractLinesTiled(const cv::Mat& image, const TiledLineOptions& options,
                                             ParallelExecutor& executor,
                                             const TemperingCallback& callback,
                                             RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(dpp::CheckModelImage(image, "dpp lines", 8));
  StatusOr<TiledLineNetwork> fine = ExtractAtOneScale(image, options, executor, callback, summary);
  if (!fine.ok() || options.coarse_factor < 2) return fine;
  TiledLineNetwork out = std::move(fine).value();
  // Lines wider than the band: found at 1/F, ..., 1/4, 1/2 of the size,
  // where they are thin, and kept where the passes before found nothing
  // near. One factor is not enough: at 1/4 a 13 px stroke is placed within
  // ±4 px, at 1/2 a 17 px one is still wider than the band. Coarsest
  // first: the widest lines come whole from the pass that sees them thin,
  // and the finer passes fill in around them (finest first, the 1/2 pass
  // left pieces of a leaf's midrib that cut the 1/4 pass's line into
  // dashes).
  TiledLineOptions co = options;
  co.run.model.polarity = dpp::ResolvePolarity(options.run.model.polarity, image);
  int top = 2;
  while (top * 2 <= options.coarse_factor) top *= 2;
  for (int f = top, level = 1; f >= 2; f /= 2, ++level) {
    cv::Mat coarse;
    cv::resize(image, coarse, cv::Size(std::max(8, image.cols / f), std::max(8, image.rows / f)),
               0, 0, cv::INTER_AREA);
    co.run.anneal.image_id = TileImageId(options.run.anneal.image_id, level, 0);
    // The coarsest pass, which finds the widest lines whole, keeps the full
    // budget; the finer ones only fill in around it.
    co.run.anneal.proposals =
        f == top ? options.run.anneal.proposals
                 : std::max<int64_t>(1000, static_cast<int64_t>(options.coarse_budget *
                                                                options.run.anneal.proposals));
    StatusOr<TiledLineNetwork> wide = ExtractAtOneScale(coarse, co, executor, {}, nullptr);
    if (!wide.ok()) return wide.status();
    const double sx = double(image.cols) / coarse.cols, sy = double(image.rows) / coarse.rows;
    for (Polyline& l : wide->network.lines) {
      // Coarse pixel i covers [i, i + 1), fine pixels [i·s, (i + 1)·s).
      for (Vec2& p : l.points) p = Vec2(p.x() * sx, p.y() * sy);
    }
    const std::vector<Polyline> added =
        LinesAwayFrom(wide->network.lines, out.network.lines, image.size(),
                      options.coarse_min_distance_px, options.coarse_min_length_px);
    for (const Polyline& l : added) {
      out.network.num_active_edges += static_cast<int>(l.points.size()) - 1;
      out.network.lines.push_back(l);
    }
    out.num_coarse_lines += static_cast<int>(added.size());
  }
  return out;
}

}  // namespace parsimony::scheduler
