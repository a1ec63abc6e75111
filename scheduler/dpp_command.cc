// `parsimony dpp compress`: images as colored Delaunay points
// (models/dpp/compression.h, thesis 6.3.4) in the .dpp format
// (io/dpp_format.h); `dpp decompress` is in dpp_decompress_command.cc.
#include "scheduler/dpp_command.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/dpp_format.h"
#include "io/image.h"
#include "io/image_metrics.h"
#include "models/dpp/compression.h"
#include "scheduler/dpp_sizing.h"
#include "scheduler/dpp_tiled.h"
#include "scheduler/parallel.h"
#include "scheduler/tiles.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

// What a user of a codec asks first: how close the decoded file (its
// quantized points, as `dpp decompress` renders them) is to the input.
void AddQuality(const cv::Mat& input, const io::PointImage& file, nlohmann::json* result) {
  const cv::Mat decoded = RenderFile(file, 1.0);
  cv::Mat reference = input;
  if (input.channels() != decoded.channels()) {
    cv::cvtColor(input, reference, decoded.channels() == 1 ? cv::COLOR_BGR2GRAY
                                                           : cv::COLOR_GRAY2BGR);
  }
  if (reference.size() != decoded.size() || reference.depth() != CV_8U) return;
  (*result)["ssim"] = io::Ssim(reference, decoded);
  (*result)["psnr_db"] = io::Psnr(reference, decoded);
}

// The layer's size and steps, and a brief that names it; nothing without one.
void AddResidualReport(const std::string& input, const io::PointImage& out, size_t bytes,
                       double point_share, const std::string& brief_tail,
                       nlohmann::json* result) {
  if (out.residual.empty()) return;
  const size_t residual = io::internal::EncodeResidual(out.residual).size();
  (*result)["residual"] = {{"bytes", residual},
                           {"point_share", point_share},
                           {"luma_step", io::ResidualStep(out.residual.luma_code)},
                           {"chroma_step", io::ResidualStep(out.residual.chroma_code)}};
  (*result)["brief"] = input + ": " + std::to_string(out.points.size()) + " points and a " +
                       std::to_string(residual) + "-byte residual layer, " +
                       std::to_string(bytes) + " bytes" + brief_tail;
}

// What ChoosePointShare saw.
nlohmann::json ShareChoiceReport(const PointShareChoice& share) {
  return {{"points_only_ssim", share.points_ssim},
          {"best_layer_ssim", share.layer_ssim},
          {"best_layer_point_share", share.layer_share},
          {"point_share", share.share}};
}

// "4096", "4K", "4k", "4KB", "1.5K", "2M": bytes (K = 1024, M = 1024²);
// 0 when the text is none of these.
int64_t ParseByteCount(const std::string& text) {
  size_t end = 0;
  while (end < text.size() && (std::isdigit(static_cast<unsigned char>(text[end])) || text[end] == '.')) {
    ++end;
  }
  if (end == 0 || end > 12) return 0;
  const double value = std::strtod(text.substr(0, end).c_str(), nullptr);
  std::string unit = text.substr(end);
  for (char& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  double scale = 0;
  if (unit.empty() || unit == "B") scale = 1;
  if (unit == "K" || unit == "KB" || unit == "KIB") scale = 1024;
  if (unit == "M" || unit == "MB" || unit == "MIB") scale = 1024.0 * 1024;
  if (scale == 0 || !(value > 0)) return 0;
  return static_cast<int64_t>(std::floor(value * scale));
}

// The largest --bytes: 2^24 points would need more, but nothing this codec
// is for does.
constexpr int64_t kMaxBytes = int64_t{64} << 20;

class DppCompressCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags_ = &flags;  // outlives every Run: it is the command line's parser
    flags.AddString("bytes", &bytes_text_,
                    "file size target, e.g. 4096, 4K or 1.5M (K = 1024 bytes): the file lands "
                    "in [0.9, 1] x this; α then defaults to 1e-5");
    flags.AddDouble("alpha", &options_.model.alpha,
                    "simplicity against fidelity: higher gives fewer points", Bounds::Open(0, 1),
                    "CompressionOptions.alpha");
    flags.AddDouble("poisson", &options_.model.poisson,
                    "Poisson parameter λ of the point prior |p|/λ", Bounds::OpenClosed(0, 1e9),
                    "CompressionOptions.poisson");
    flags.AddInt("proposals", &options_.proposals,
                 "proposals of the annealing (with --bytes the default is 60 per point, at "
                 "least 90000)",
                 Bounds::Closed(1000, 1e10), "CompressRunOptions.proposals");
    flags.AddInt("points", &points_, "at most this many points (a size target; α then defaults "
                 "to 1e-5)", Bounds::Closed(0, 1e7).Or(-1, "no cap"),
                 "CompressionOptions.max_points");
    flags.AddInt("colour-step", &colour_step_,
                 "colours are stored in steps of this many levels, 1 (exact) to 64; coarser "
                 "steps leave bytes for more points (default with --bytes or --points: from "
                 "the error the points leave, else 1)",
                 Bounds::Closed(1, io::kMaxColourStep).Or(0, "auto"), "PointImage.colour_step");
    flags.AddDouble("position-step", &position_step_,
                    "positions are stored on a grid of this many px: 0.25, 0.5 or 1; coarser "
                    "grids leave bytes for more points (default with --bytes or --points: 0.5 "
                    "where points lie 6 px apart or more, else 0.25)",
                    Bounds::Closed(0.25, 1).Or(0, "auto"), "CompressionOptions.position_step_px");
    flags.AddInt("chains", &options_.num_chains, "parallel tempering replicas",
                 Bounds::Closed(1, 256), "CompressRunOptions.num_chains");
    flags.AddDouble("point-share", &point_share_,
                    "with --bytes, the share of the file the points take; the rest holds a "
                    "residual layer of DCT blocks for texture (io/dpp_residual.h). 1 stores "
                    "points only, which `dpp decompress --svg` shows in full (default: chosen "
                    "by SSIM after half the annealing, for tiles after their first run; points "
                    "only with --colour-step)",
                    Bounds::OpenClosed(0, 1).Or(-1, "auto"));
    flags.AddInt("tile", &tiles_.tile_px,
                 "images wider or taller than this (px) are compressed in tiles of about this "
                 "side, concurrently, with seams re-annealed",
                 Bounds::Closed(64, 65535), "TileOptions.tile_px");
  }
  Status CheckOptions() const override {
    if (position_step_ != 0 && position_step_ != 0.25 && position_step_ != 0.5 &&
        position_step_ != 1) {
      std::ostringstream step;
      step << position_step_;
      return InvalidArgument("--position-step " + step.str() +
                             ": the .dpp format stores positions on a grid of 0.25, 0.5 or 1 px; "
                             "give one of these");
    }
    if (!bytes_text_.empty()) {
      const int64_t n = ParseByteCount(bytes_text_);
      if (n <= 0 || n > kMaxBytes) {
        return InvalidArgument("--bytes " + bytes_text_ +
                               ": expects a size like 4096, 4K or 1.5M, at most 64M");
      }
      if (points_ >= 0) {
        return InvalidArgument("--bytes and --points both size the file; give one of them");
      }
    }
    if (point_share_ > 0 && bytes_text_.empty()) {
      return InvalidArgument("--point-share splits a --bytes budget between points and a "
                             "residual layer; give --bytes too");
    }
    return options_.Check();
  }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    const bool gray = image->pixels.channels() == 1;
    const int64_t budget = bytes_text_.empty() ? 0 : ParseByteCount(bytes_text_);
    dpp::CompressRunOptions o = options_;
    if (points_ >= 0 || budget > 0) {
      if (!flags_->WasSet("alpha")) o.model.alpha = 1e-5;
    }
    if (points_ >= 0) o.model.max_points = points_;
    const bool sized = points_ >= 0 || budget > 0;
    const bool tiled = image->pixels.cols > tiles_.tile_px || image->pixels.rows > tiles_.tile_px;
    const int64_t smallest =
        budget > 0 ? static_cast<int64_t>(io::EncodePointImage(CornersOnly(image->pixels)).size())
                   : 0;
    if (budget > 0) {
      if (budget < smallest) {
        return InvalidArgument("--bytes " + bytes_text_ + ": a .dpp file of this image takes at "
                               "least " + std::to_string(smallest) + " bytes (header and the "
                               "four corners); give at least that");
      }
    }
    // The bytes of the points; a residual layer fills the rest of the budget.
    // Unless --point-share says, the points take it all until
    // ChoosePointShare (below) has seen them annealed.
    const auto share_of_budget = [&](double share) {
      return std::max(smallest, static_cast<int64_t>(std::floor(budget * share)));
    };
    int64_t point_budget = budget > 0 && point_share_ > 0 ? share_of_budget(point_share_) : budget;
    if (budget > 0) {
      // Tiles run at this count; a whole image places this many points
      // greedily to measure their bytes (below), the count it was tuned at.
      o.model.max_points = tiled ? PointsFor(0.985 * point_budget, smallest, kStartBytesPerPoint)
                                 : PointsFor(0.95 * point_budget, smallest, kGreedyBytesPerPoint);
      if (!flags_->WasSet("proposals")) {
        o.proposals = DefaultProposals(o.model.max_points);
      }
    }
    o.model.position_step_px = position_step_ > 0 ? position_step_
                               : sized ? AutoPositionStep(image->pixels, o.model.max_points)
                                       : 0.25;
    o.seed = ctx.seed;
    o.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    TemperingCallback callback = ctx.monitor->Callback("dpp compress: " + ctx.input);
    if (tiled) {
      ctx.progress->Update("dpp compress: " + ctx.input + " in tiles");
      return RunTiled(ctx, image->pixels, gray, budget, point_budget, smallest, sized, o,
                      executor);
    }
    // From the annealed points (ChooseColourStep).
    const bool choose_step = ChoosesColourStep(point_budget);
    int64_t second_proposals = 0;
    StatusOr<dpp::CompressedImage> points = [&]() -> StatusOr<dpp::CompressedImage> {
      if (point_budget <= 0) {
        return dpp::CompressImage(image->pixels, o, executor, callback, &summary);
      }
      // The point count from the bytes per point of the greedy start, so
      // that the chain anneals about the points the file will hold: grown
      // afterwards, points are placed greedily, not annealed (a start from
      // a fixed 3.5 bytes a point left 2 KB emoji a third short).
      StatusOr<dpp::CompressedImage> start =
          dpp::GreedyPoints(image->pixels, o.model.max_points, o.model);
      if (!start.ok()) return start.status();
      // The steps the result will likely take: an annealed set of this
      // size leaves about kAnnealedErrorPerGreedy of the greedy one's error.
      const DppSteps steps = StepsFor(image->pixels, *start, o.model, sized, colour_step_,
                                      kAnnealedErrorPerGreedy);
      const int n = static_cast<int>(start->points.size()) - 4;
      const int64_t size = static_cast<int64_t>(
          io::EncodePointImage(ToPointImage(*start, gray, steps)).size());
      const double per_point = n > 0 ? std::max(0.5, double(size - smallest) / n) : kStartBytesPerPoint;
      o.model.max_points =
          PointsFor(0.985 * point_budget, smallest, kAnnealedBytesPerGreedy * per_point);
      if (!flags_->WasSet("proposals")) {
        o.proposals = DefaultProposals(o.model.max_points);
      }
      if (choose_step) {
        // Each run takes at least the 1000 a run needs (a --proposals 1000
        // then runs 2000 in all).
        const int64_t first = std::max<int64_t>(1000, o.proposals / 2);
        second_proposals = std::max<int64_t>(1000, o.proposals - first);
        o.proposals = first;
      }
      return dpp::CompressImageFrom(image->pixels, *start, o, executor, callback, &summary);
    }();
    if (!points.ok()) return points.status();
    DppSteps steps = StepsFor(image->pixels, *points, o.model, sized, colour_step_);
    RunSummary second_summary;
    double point_share = point_share_ > 0 ? point_share_ : 1;
    // What ChoosePointShare saw, after the first half of the annealing.
    nlohmann::json share_choice;
    if (choose_step) {
      // The second half of the proposals anneals the set grown for the step
      // chosen: points added greedily after a single run stay where the
      // greedy pass put them (the 9 emoji AVIF fits at 1 KB: SSIM 0.9461
      // with one run, 0.9538 with a second at the same step).
      if (point_share_ < 0) {
        // Judged on the annealed points: annealing gains far more on
        // points alone than on a few points under a residual layer, so that
        // greedy sets mislead (emoji at 4 and 8 KB look better with a layer
        // before annealing and are worse after).
        StatusOr<PointShareChoice> share = ChoosePointShare(image->pixels, gray, budget, smallest,
                                                            o.model, *points, steps);
        if (!share.ok()) return share.status();
        point_share = share->share;
        share_choice = ShareChoiceReport(*share);
        if (share->share < 1) {
          point_budget = share_of_budget(share->share);
          points = std::move(share->start);
          steps = StepsFor(image->pixels, *points, o.model, sized, colour_step_);
        }
      }
      StatusOr<ColourStepChoice> choice =
          ChooseColourStep(image->pixels, gray, point_budget, smallest, o.model, *points, steps);
      if (!choice.ok()) return choice.status();
      steps = choice->steps;
      dpp::CompressRunOptions again = o;
      again.proposals = second_proposals;
      again.model.max_points = static_cast<int>(choice->points.points.size()) - 4;
      again.refine_initial_temperature =
          std::min(again.refine_initial_temperature, kSecondRunTemperature);
      points = dpp::CompressImageFrom(image->pixels, choice->points, again, executor, callback,
                                      &second_summary);
      if (!points.ok()) return points.status();
    }
    io::PointImage out = ToPointImage(*points, gray, steps);
    std::string bytes = io::EncodePointImage(out);
    int resizes = 0;
    if (budget > 0) {
      PARSIMONY_RETURN_IF_ERROR(FitToBudget(image->pixels, gray, point_budget, smallest, o.model,
                                            steps, &*points, &out, &bytes, &resizes));
      if (point_budget < budget) {
        const cv::Mat reference = EightBit(image->pixels);
        const cv::Mat base = DecodedAs(*points, gray, steps, reference.channels());
        out.residual = FitResidual(reference, base,
                                   budget - static_cast<int64_t>(bytes.size()));
        bytes = io::EncodePointImage(out);
      }
      if (static_cast<double>(bytes.size()) < 0.9 * budget) {
        std::fprintf(stderr,
                     "parsimony: warning: %s: %zu bytes of --bytes %lld: no further point lowers "
                     "the error, the image needs no more\n",
                     ctx.input.c_str(), bytes.size(), static_cast<long long>(budget));
      }
    }
    if (!ctx.output.empty()) PARSIMONY_RETURN_IF_ERROR(io::WritePointImage(ctx.output, out));
    const double pixels = static_cast<double>(out.width) * out.height;
    nlohmann::json result{
        {"brief", ctx.input + ": " + std::to_string(out.points.size()) + " points, " +
                      std::to_string(bytes.size()) + " bytes"},
        {"points", out.points.size()},
        {"bytes", bytes.size()},
        {"bits_per_pixel", 8.0 * bytes.size() / pixels},
        {"run", RunReport(summary)}};
    AddResidualReport(ctx.input, out, bytes.size(), point_share, "", &result);
    if (!share_choice.is_null()) result["point_share_choice"] = share_choice;
    if (choose_step) {
      result["colour_step"] = steps.colour;
      result["run_after_colour_step"] = RunReport(second_summary);
    }
    AddQuality(image->pixels, out, &result);
    if (budget > 0) {
      result["budget_bytes"] = budget;
      result["resizes"] = resizes;
    }
    return result;
  }

 private:
  // Tiles (scheduler/dpp_tiled.h). A byte budget is met by rerunning with
  // the total point count corrected from the measured size (at most three
  // runs): resizing the merged set would need the whole image's statistics
  // in memory, which is what tiles avoid. The points take `point_budget` of
  // it (all of it unless --point-share or the tiles' ChoosePointShareTiled
  // say less); a residual layer for the whole image fills the rest.
  StatusOr<nlohmann::json> RunTiled(const JobContext& ctx, const cv::Mat& image, bool gray,
                                    int64_t budget, int64_t point_budget, int64_t fixed,
                                    bool sized,
                                    const dpp::CompressRunOptions& o,
                                    ParallelExecutor& executor) const {
    TiledCompressionOptions t;
    t.run = o;
    JobMonitor* monitor = ctx.monitor;
    t.should_stop = [monitor] { return monitor->Expired(); };
    t.run.model.max_points = -1;
    t.tiles = tiles_;
    t.total_points = o.model.max_points;
    io::PointImage out;
    std::string bytes;
    DppSteps steps;
    // The size as a function of the count asked for is close to linear but
    // not proportional (closer points code in fewer bytes, and tiles drop
    // what lies outside their cores), so the next count is the secant
    // through the last two runs, the first correction a proportional one.
    // The run kept is the largest that fits.
    int runs = 0;
    int64_t last_asked = -1, last_size = -1;
    io::PointImage best_out;
    std::string best_bytes;
    dpp::CompressedImage first_run;  // what reruns start from (t.start)
    const bool choose_step = ChoosesColourStep(budget);
    nlohmann::json share_choice;
    for (; runs < 3; ++runs) {
      StatusOr<dpp::CompressedImage> points = CompressTiled(image, t, executor);
      if (!points.ok()) return points.status();
      if (runs == 0) {
        steps = StepsFor(image, *points, o.model, sized, colour_step_);
        if (choose_step) {
          if (point_share_ < 0) {
            // As for a whole image, judged on the points annealed at the
            // whole budget.
            StatusOr<PointShareChoice> share = ChoosePointShareTiled(
                image, gray, budget, fixed, o.model, *points, steps, tiles_, executor);
            if (!share.ok()) return share.status();
            share_choice = ShareChoiceReport(*share);
            share_choice["judged_in"] = "tiles";
            if (share->share < 1) {
              point_budget =
                  std::max(fixed, static_cast<int64_t>(std::floor(budget * share->share)));
            }
          }
          // The step chosen as for a whole image (ChooseColourStep), then
          // the tiles rerun at the count it affords, so that every point is
          // annealed; that run replaces this one.
          StatusOr<std::pair<DppSteps, int>> chosen = ChooseColourStepTiled(
              image, gray, point_budget, fixed, o.model, *points, steps, tiles_, executor);
          if (!chosen.ok()) return chosen.status();
          steps = chosen->first;
          first_run = std::move(points).value();
          t.start = &first_run;
          t.start_temperature = kSecondRunTemperature;
          t.total_points = std::max(1, chosen->second);
          points = CompressTiled(image, t, executor);
          if (!points.ok()) return points.status();
        }
      }
      out = ToPointImage(*points, gray, steps);
      bytes = io::EncodePointImage(out);
      const int64_t size = static_cast<int64_t>(bytes.size());
      if (budget > 0 && size <= point_budget &&
          size > static_cast<int64_t>(best_bytes.size())) {
        best_out = out;
        best_bytes = bytes;
      }
      // The window, [0.97, 1] of the budget while reruns are left (bytes
      // left unused are quality given away), [0.9, 1] at the last.
      const double low = runs < 2 ? 0.97 : 0.9;
      if (budget <= 0 || (size <= point_budget && size >= std::ceil(low * point_budget))) break;
      if (ctx.monitor->cut() || runs == 2) break;  // the last run, or past --time-limit
      const double target = 0.985 * point_budget;
      const int64_t asked = t.total_points;
      double next = asked * (target - fixed) / std::max<double>(1, size - fixed);
      if (last_size >= 0 && size != last_size && asked != last_asked) {
        next = asked + (target - size) * double(asked - last_asked) / double(size - last_size);
      }
      // The tiles kept well under the points asked for (their chains found
      // no point that pays), or more points asked for gave no more bytes:
      // the image needs no more.
      const int64_t kept = static_cast<int64_t>(out.points.size()) - 4;
      if (size < point_budget && (kept < 0.9 * asked ||
                            (last_size >= 0 && asked > last_asked && size <= last_size))) {
        break;
      }
      next = std::clamp(next, 0.5 * asked, 2.0 * asked);
      last_asked = asked;
      last_size = size;
      t.total_points = std::max(1, static_cast<int>(next));
      if (t.total_points == asked) break;
    }
    if (!best_bytes.empty()) {
      out = std::move(best_out);
      bytes = std::move(best_bytes);
    }
    if (budget > 0 && static_cast<int64_t>(bytes.size()) > point_budget && ctx.monitor->cut()) {
      return ResourceExhausted("stopped at --time-limit with " + std::to_string(bytes.size()) +
                               " bytes of points, more than their " +
                               std::to_string(point_budget) + " of --bytes " +
                               std::to_string(budget) + ": give it more time");
    }
    if (budget > 0 && static_cast<int64_t>(bytes.size()) > point_budget) {
      return Internal("the tiled file has " + std::to_string(bytes.size()) + " bytes of points, "
                      "more than their " + std::to_string(point_budget) + " of --bytes " +
                      std::to_string(budget) + " after 3 runs; give a larger --bytes");
    }
    if (budget > 0 && point_budget < budget) {
      // One layer for the whole image: its pixels as 8 bits and the
      // decoded points, two byte images, are what the layer needs in memory
      // besides its own coefficients.
      const cv::Mat reference = EightBit(image);
      const cv::Mat base = RenderFileAs(out, reference.channels());
      out.residual = FitResidual(reference, base, budget - static_cast<int64_t>(bytes.size()));
      bytes = io::EncodePointImage(out);
    }
    if (budget > 0 && static_cast<double>(bytes.size()) < 0.9 * budget && !ctx.monitor->cut()) {
      std::fprintf(stderr,
                   "parsimony: warning: %s: %zu bytes of --bytes %lld: the image needs no more\n",
                   ctx.input.c_str(), bytes.size(), static_cast<long long>(budget));
    }
    if (!ctx.output.empty()) PARSIMONY_RETURN_IF_ERROR(io::WritePointImage(ctx.output, out));
    const int tiles = static_cast<int>(SplitIntoTiles(image.cols, image.rows, tiles_).size());
    nlohmann::json result{
        {"brief", ctx.input + ": " + std::to_string(out.points.size()) + " points, " +
                      std::to_string(bytes.size()) + " bytes, " + std::to_string(tiles) +
                      " tiles"},
        {"points", out.points.size()},
        {"bytes", bytes.size()},
        {"bits_per_pixel", 8.0 * bytes.size() / (double(image.cols) * image.rows)},
        {"tiles", tiles},
        {"runs", runs + 1}};
    // No SSIM here: io::Ssim holds about a dozen double-precision copies of
    // a channel, over a gigabyte for a 12 MP image, and tiles exist so that
    // such images fit in memory.
    if (budget > 0) result["budget_bytes"] = budget;
    if (budget > 0) {
      AddResidualReport(ctx.input, out, bytes.size(), double(point_budget) / budget,
                        ", " + std::to_string(tiles) + " tiles", &result);
    }
    if (!share_choice.is_null()) result["point_share_choice"] = share_choice;
    return result;
  }

  // A byte budget chooses its colour step unless --colour-step sets it.
  bool ChoosesColourStep(int64_t budget) const { return budget > 0 && colour_step_ == 0; }

  dpp::CompressRunOptions options_;
  TileOptions tiles_;
  int points_ = -1;
  int colour_step_ = 0;       // 0: StepsFor chooses
  double position_step_ = 0;  // 0: AutoPositionStep chooses
  double point_share_ = -1;   // -1: ChoosePointShare
  std::string bytes_text_;
  const FlagParser* flags_ = nullptr;
};

}  // namespace

std::unique_ptr<Command> MakeDppCompressCommand() {
  return std::make_unique<DppCompressCommand>();
}

models::dpp::CompressedImage FromPointImage(const io::PointImage& in, bool* gray) {
  models::dpp::CompressedImage points;
  points.width = in.width;
  points.height = in.height;
  *gray = true;
  for (const auto& p : in.points) {
    points.points.push_back({p.x, p.y});
    points.colors.push_back({p.b / 255.0, p.g / 255.0, p.r / 255.0});
    *gray = *gray && p.r == p.g && p.g == p.b;
  }
  if (*gray) {
    for (auto& c : points.colors) c = {c[0], 0, 0};
  }
  return points;
}

}  // namespace parsimony::scheduler
