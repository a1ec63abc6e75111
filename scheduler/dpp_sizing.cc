#include "scheduler/dpp_sizing.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "io/image_metrics.h"
#include "scheduler/dpp_command.h"
#include "scheduler/dpp_tiled.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

uint8_t ToByte(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(255 * v), 0L, 255L));
}

// StepsFor: s^2 <= kColourStepPerError * MSE.
constexpr double kColourStepPerError = 1.2;
// The colour steps ChooseColourStep tries.
constexpr int kColourSteps[] = {1, 2, 4, 6, 8, 12, 16, 20, 24, 32, 40};

// (point count, colour step) for each step from `least` up, the count the
// budget affords at the bytes a point of `points` coded with that step;
// by count.
std::vector<std::pair<int, int>> StepCandidates(const dpp::CompressedImage& points,
                                                bool gray, int64_t budget,
                                                int64_t fixed, const DppSteps& least) {
  const int n = static_cast<int>(points.points.size()) - 4;
  std::vector<std::pair<int, int>> candidates;
  for (const int step : kColourSteps) {
    if (step < least.colour) continue;
    DppSteps s = least;
    s.colour = step;
    const int64_t size =
        static_cast<int64_t>(io::EncodePointImage(ToPointImage(points, gray, s)).size());
    const double per_point =
        n > 0 ? std::max(0.5, double(size - fixed) / n) : kStartBytesPerPoint;
    candidates.emplace_back(PointsFor(0.985 * budget, fixed, per_point), step);
  }
  std::sort(candidates.begin(), candidates.end());
  return candidates;
}

}  // namespace

io::PointImage ToPointImage(const dpp::CompressedImage& points, bool gray, const DppSteps& steps) {
  io::PointImage out;
  out.width = points.width;
  out.height = points.height;
  out.colour_step = steps.colour;
  out.positions_per_px = steps.positions_per_px;
  const int colour_step = steps.colour;
  // The colours as the decoder will see them, so that what is measured here
  // (AddQuality) is what the file holds.
  const auto quantized = [colour_step](double c) {
    return io::ColourOfIndex(ToByte(c) / colour_step, colour_step);
  };
  for (size_t i = 0; i < points.points.size(); ++i) {
    const auto& c = points.colors[i];
    io::ColoredPoint p;
    p.x = points.points[i][0];
    p.y = points.points[i][1];
    p.r = quantized(gray ? c[0] : c[2]);
    p.g = quantized(gray ? c[0] : c[1]);
    p.b = quantized(c[0]);
    out.points.push_back(p);
  }
  return out;
}

cv::Mat EightBit(const cv::Mat& image) {
  if (image.depth() == CV_8U) return image;
  cv::Mat out;
  image.convertTo(out, CV_8U, image.depth() == CV_16U ? 1.0 / 257 : 255.0);
  return out;
}

namespace {

// The bytes a point of `points` takes in its file beyond the `fixed` ones.
double BytesPerPoint(const dpp::CompressedImage& points, bool gray, const DppSteps& steps,
                     int64_t fixed) {
  const int n = static_cast<int>(points.points.size()) - 4;
  const int64_t size =
      static_cast<int64_t>(io::EncodePointImage(ToPointImage(points, gray, steps)).size());
  return n > 0 ? std::max(0.5, double(size - fixed) / n) : kStartBytesPerPoint;
}

}  // namespace

cv::Mat DecodedAs(const dpp::CompressedImage& points, bool gray, const DppSteps& steps,
                  int channels) {
  return RenderFileAs(ToPointImage(points, gray, steps), channels);
}

double AutoPositionStep(const cv::Mat& image, int max_points) {
  if (max_points < 0) return 0.25;
  const double spacing = std::sqrt(double(image.total()) / std::max(1, max_points));
  return spacing >= 6 ? 0.5 : 0.25;
}

DppSteps StepsFor(const cv::Mat& image, const dpp::CompressedImage& points,
               const dpp::CompressionOptions& model, bool sized, int colour_step,
               double error_scale) {
  DppSteps steps;
  steps.positions_per_px = static_cast<int>(std::lround(1 / model.position_step_px));
  if (colour_step > 0) {
    steps.colour = colour_step;
  } else if (sized) {
    const cv::Mat reference = EightBit(image);
    const cv::Mat decoded = dpp::RenderPoints(points, image.channels(), 1.0);
    const double mse = error_scale * cv::norm(reference, decoded, cv::NORM_L2SQR) /
                       (static_cast<double>(image.total()) * image.channels());
    while (steps.colour < 16 && 4.0 * steps.colour * steps.colour <= kColourStepPerError * mse) {
      steps.colour *= 2;
    }
  }
  return steps;
}

StatusOr<ColourStepChoice> ChooseColourStep(const cv::Mat& image, bool gray, int64_t budget,
                                            int64_t fixed,
                                            const dpp::CompressionOptions& model,
                                            const dpp::CompressedImage& points,
                                            const DppSteps& least) {
  const std::vector<std::pair<int, int>> candidates =
      StepCandidates(points, gray, budget, fixed, least);
  std::vector<int> targets;
  for (const auto& [target, step] : candidates) targets.push_back(target);
  const io::SsimReference ssim_of(EightBit(image));
  ColourStepChoice best;
  double best_ssim = -2;
  size_t i = 0;
  PARSIMONY_RETURN_IF_ERROR(dpp::ResizePointSets(
      image, points, targets, model, [&](dpp::CompressedImage set) {
        DppSteps s = least;
        s.colour = candidates[i++].second;
        const double ssim = ssim_of.Score(DecodedAs(set, gray, s, image.channels()));
        // SSIM against the step rises to one peak and falls: the first
        // candidate below the best ends the search, before the larger
        // sets, which cost most (waiting for two below cost 0.5 s more
        // on a 4 KB clipart, for the same file).
        if (ssim <= best_ssim) return false;
        best_ssim = ssim;
        best.steps = s;
        best.points = std::move(set);
        return true;
      }));
  return best;
}

StatusOr<std::pair<DppSteps, int>> ChooseColourStepTiled(const cv::Mat& image, bool gray,
                                                      int64_t budget, int64_t fixed,
                                                      const dpp::CompressionOptions& model,
                                                      const dpp::CompressedImage& points,
                                                      const DppSteps& least,
                                                      const TileOptions& tiles,
                                                      ParallelExecutor& executor) {
  const std::vector<std::pair<int, int>> candidates =
      StepCandidates(points, gray, budget, fixed, least);
  std::vector<int> totals;
  for (const auto& [total, step] : candidates) totals.push_back(total);
  StatusOr<std::vector<double>> scores = ScoreResizedTiles(
      image, points, totals, tiles, model, executor,
      [&](const cv::Mat& tile) -> TileScore {
        auto reference = std::make_shared<io::SsimReference>(EightBit(tile));
        return [&, reference, channels = tile.channels()](const dpp::CompressedImage& set,
                                                          size_t i) {
          DppSteps s = least;
          s.colour = candidates[i].second;
          return reference->Score(DecodedAs(set, gray, s, channels));
        };
      });
  if (!scores.ok()) return scores.status();
  const size_t best = static_cast<size_t>(
      std::max_element(scores->begin(), scores->end()) - scores->begin());
  DppSteps s = least;
  s.colour = candidates[best].second;
  return std::pair<DppSteps, int>{s, candidates[best].first};
}

int64_t DefaultProposals(int points) {
  return std::max<int64_t>(90000, int64_t{60} * points);
}

int PointsFor(double bytes, int64_t fixed, double per_point) {
  return std::max(0, static_cast<int>((bytes - static_cast<double>(fixed)) / per_point));
}

io::PointImage CornersOnly(const cv::Mat& image) {
  io::PointImage p;
  p.width = image.cols;
  p.height = image.rows;
  for (const auto& [x, y] : {std::pair{0, 0}, {image.cols, 0}, {0, image.rows},
                             {image.cols, image.rows}}) {
    io::ColoredPoint c;
    c.x = x;
    c.y = y;
    p.points.push_back(c);
  }
  return p;
}

Status FitToBudget(const cv::Mat& image, bool gray, int64_t budget, int64_t fixed,
                   const dpp::CompressionOptions& model, const DppSteps& steps,
                   dpp::CompressedImage* points, io::PointImage* out, std::string* bytes,
                   int* resizes) {
  const int64_t goal = static_cast<int64_t>(std::ceil(0.97 * budget));
  // The largest file within the budget so far.
  dpp::CompressedImage best_points;
  io::PointImage best_out;
  std::string best_bytes;
  for (int step = 0; step < 16; ++step) {
    const int64_t size = static_cast<int64_t>(bytes->size());
    if (size <= budget && size >= goal) return Status::Ok();
    if (size <= budget && size > static_cast<int64_t>(best_bytes.size())) {
      best_points = *points;
      best_out = *out;
      best_bytes = *bytes;
    }
    const int n = static_cast<int>(points->points.size()) - 4;
    const double per_point = n > 0 ? std::max(0.5, double(size - fixed) / n) : 3.5;
    int target = PointsFor(0.985 * budget, fixed, per_point);
    if (size > budget) target = std::min(target, n - 1);
    if (size < goal) target = std::max(target, n + 1);
    if (target < 0) break;
    StatusOr<dpp::CompressedImage> resized =
        dpp::ResizePointSet(image, *points, target, model);
    if (!resized.ok()) return resized.status();
    ++*resizes;
    const bool grew = resized->points.size() > points->points.size();
    if (size < goal && !grew) break;  // nothing left to add
    *points = std::move(resized).value();
    *out = ToPointImage(*points, gray, steps);
    *bytes = io::EncodePointImage(*out);
  }
  const int64_t size = static_cast<int64_t>(bytes->size());
  if ((size > budget || size < static_cast<int64_t>(best_bytes.size())) && !best_bytes.empty()) {
    *points = std::move(best_points);
    *out = std::move(best_out);
    *bytes = std::move(best_bytes);
  }
  if (static_cast<int64_t>(bytes->size()) > budget) {
    return Internal("could not fit the file in --bytes " + std::to_string(budget) + " (it has " +
                    std::to_string(bytes->size()) + " bytes); this is a bug, please report it");
  }
  return Status::Ok();
}

cv::Mat RenderFile(const io::PointImage& file, double scale) {
  bool gray = true;
  const dpp::CompressedImage points = FromPointImage(file, &gray);
  // Gray points render to one channel (FromPointImage keeps one); a colour
  // layer over them comes back in colour (AddResidual).
  return io::AddResidual(dpp::RenderPoints(points, gray ? 1 : 3, scale), file.residual);
}

cv::Mat RenderFileAs(const io::PointImage& file, int channels) {
  cv::Mat out = RenderFile(file, 1.0);
  // Points that are all gray decode to one channel (FromPointImage), as
  // `dpp decompress` renders them; a colour image of gray content (a black
  // and white emoji) is compared in colour. Rendered straight into three
  // channels they came out blue (SSIM 0.31 for 0.96).
  if (out.channels() == 1 && channels == 3) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  return out;
}

io::ResidualLayer FitResidual(const cv::Mat& image, const cv::Mat& base, int64_t room) {
  // The layer's length field.
  room -= 4;
  const io::ResidualTransform transform = io::TransformResidual(image, base);
  const auto layer_at = [&](int code) {
    return io::QuantizeResidual(transform, code,
                                std::min(io::kMaxResidualCode, code + kChromaCodeOffset));
  };
  const auto size_of = [](const io::ResidualLayer& layer) {
    return static_cast<int64_t>(io::internal::EncodeResidual(layer).size());
  };
  io::ResidualLayer coarsest = layer_at(io::kMaxResidualCode);
  if (size_of(coarsest) > room) return {};
  // Bytes fall as the step grows (not strictly: a few bytes either way at
  // neighbouring steps), so a bisection finds the finest that fits.
  int lo = 0, hi = io::kMaxResidualCode;  // hi fits
  io::ResidualLayer best = std::move(coarsest);
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    io::ResidualLayer layer = layer_at(mid);
    if (size_of(layer) <= room) {
      hi = mid;
      best = std::move(layer);
    } else {
      lo = mid + 1;
    }
  }
  return best;
}

StatusOr<PointShareChoice> ChoosePointShare(const cv::Mat& image, bool gray, int64_t budget,
                                            int64_t fixed, const dpp::CompressionOptions& model,
                                            const dpp::CompressedImage& annealed,
                                            const DppSteps& steps) {
  const cv::Mat reference = EightBit(image);
  const io::SsimReference ssim_of(reference);
  PointShareChoice choice;
  choice.points_ssim = ssim_of.Score(DecodedAs(annealed, gray, steps, reference.channels()));
  const double per_point = BytesPerPoint(annealed, gray, steps, fixed);
  std::vector<int> targets;
  for (const double share : kPointShares) {
    targets.push_back(PointsFor(0.985 * share * budget, fixed, per_point));
  }
  size_t i = 0;
  double best_ssim = -2, best_share = 1;
  dpp::CompressedImage best_set;
  PARSIMONY_RETURN_IF_ERROR(
      dpp::ResizePointSets(image, annealed, targets, model, [&](dpp::CompressedImage set) {
        const double share = kPointShares[i++];
        const int64_t bytes =
            static_cast<int64_t>(io::EncodePointImage(ToPointImage(set, gray, steps)).size());
        const cv::Mat base = DecodedAs(set, gray, steps, reference.channels());
        const io::ResidualLayer layer = FitResidual(reference, base, budget - bytes);
        const double ssim = ssim_of.Score(io::AddResidual(base, layer));
        if (ssim > best_ssim) {
          best_ssim = ssim;
          best_share = share;
          best_set = std::move(set);
        }
        return true;
      }));
  choice.layer_ssim = best_ssim;
  choice.layer_share = best_share;
  if (best_ssim > choice.points_ssim + kResidualMargin) {
    choice.share = best_share;
    choice.start = std::move(best_set);
  }
  return choice;
}

StatusOr<PointShareChoice> ChoosePointShareTiled(const cv::Mat& image, bool gray,
                                                 int64_t budget, int64_t fixed,
                                                 const dpp::CompressionOptions& model,
                                                 const dpp::CompressedImage& annealed,
                                                 const DppSteps& steps, const TileOptions& tiles,
                                                 ParallelExecutor& executor) {
  const int n = static_cast<int>(annealed.points.size()) - 4;
  const double per_point = BytesPerPoint(annealed, gray, steps, fixed);
  // The first total is the set as it is (points only), then each share's,
  // with the bytes its layer may take (the length field off).
  std::vector<int> totals{std::max(0, n)};
  std::vector<double> room{0};
  for (const double share : kPointShares) {
    totals.push_back(PointsFor(0.985 * share * budget, fixed, per_point));
    room.push_back(budget - (fixed + totals.back() * per_point) - 4);
  }
  const double pixels = static_cast<double>(image.cols) * image.rows;
  // Each tile scores its layer at every step code of kTileCodes, coarsest
  // first, as (bytes, SSIM) pairs; the codes whose bytes exceed
  // kMaxRoomPerTile times the tile's part of the room are left out (+inf).
  // The one layer of the file has one step: its bytes go where the residual
  // is, so that a tile's part of them is not its part of the pixels (on the
  // 11 MP leaf at 64 KB, rooms by pixels chose points only, SSIM 0.954,
  // where a layer gives 0.970).
  constexpr int kTileCodes[] = {255, 224, 192, 160, 128, 96, 64, 32, 0};
  constexpr double kMaxRoomPerTile = 8;
  const double inf = std::numeric_limits<double>::infinity();
  StatusOr<std::vector<TileEvaluation>> per_tile = EvaluateResizedTiles(
      image, annealed, totals, tiles, model, executor,
      [&](const cv::Mat& tile) -> TileEvaluate {
        auto reference = std::make_shared<cv::Mat>(EightBit(tile));
        auto ssim_of = std::make_shared<io::SsimReference>(*reference);
        return [&, reference, ssim_of](const dpp::CompressedImage& set, size_t i) {
          const cv::Mat base = DecodedAs(set, gray, steps, reference->channels());
          if (i == 0) return std::vector<double>{ssim_of->Score(base)};
          const io::ResidualTransform transform = io::TransformResidual(*reference, base);
          const double cap = kMaxRoomPerTile * room[i] * reference->total() / pixels;
          std::vector<double> values;
          for (const int code : kTileCodes) {
            if (!values.empty() && values[values.size() - 2] > cap) {
              values.insert(values.end(), {inf, 0.0});
              continue;
            }
            const io::ResidualLayer layer = io::QuantizeResidual(
                transform, code, std::min(io::kMaxResidualCode, code + kChromaCodeOffset));
            values.push_back(static_cast<double>(io::internal::EncodeResidual(layer).size()));
            values.push_back(ssim_of->Score(io::AddResidual(base, layer)));
          }
          return values;
        };
      });
  if (!per_tile.ok()) return per_tile.status();
  double area = 0;
  for (const TileEvaluation& t : *per_tile) area += t.core_area;
  area = std::max(1.0, area);
  const auto mean_ssim = [&](size_t i, size_t k) {  // total i, code k
    double sum = 0;
    for (const TileEvaluation& t : *per_tile) sum += t.core_area * t.values[i][2 * k + 1];
    return sum / area;
  };
  const auto layer_bytes = [&](size_t i, size_t k) {  // the cores' part of the tiles' bytes
    double sum = 0;
    for (const TileEvaluation& t : *per_tile) {
      sum += t.values[i][2 * k] * t.core_area / std::max(1.0, t.padded_area);
    }
    return sum;
  };
  PointShareChoice choice;
  for (const TileEvaluation& t : *per_tile) choice.points_ssim += t.core_area * t.values[0][0];
  choice.points_ssim /= area;
  choice.layer_ssim = -2;
  for (size_t i = 1; i < totals.size(); ++i) {
    // The finest code that fits the room, and part of the way to the next
    // finer one by the bytes left (log bytes are about linear in the code).
    double ssim = -2;
    for (size_t k = 0; k < std::size(kTileCodes); ++k) {
      const double bytes = layer_bytes(i, k);
      if (bytes > room[i]) {
        if (k > 0 && std::isfinite(bytes)) {
          const double fitted = layer_bytes(i, k - 1);
          const double f = std::log(room[i] / fitted) / std::log(bytes / fitted);
          ssim = (1 - f) * mean_ssim(i, k - 1) + f * mean_ssim(i, k);
        }
        break;
      }
      ssim = mean_ssim(i, k);
    }
    if (ssim > choice.layer_ssim) {
      choice.layer_ssim = ssim;
      choice.layer_share = kPointShares[i - 1];
    }
  }
  if (choice.layer_ssim > choice.points_ssim + kResidualMargin) choice.share = choice.layer_share;
  return choice;
}

}  // namespace parsimony::scheduler
