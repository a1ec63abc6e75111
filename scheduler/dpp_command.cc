// `parsimony dpp compress` / `dpp decompress`: images as colored Delaunay
// points (models/dpp/compression.h, thesis 6.3.4) in the .dpp format
// (io/dpp_format.h).
#include "scheduler/dpp_command.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "io/dpp_format.h"
#include "io/image.h"
#include "io/image_metrics.h"
#include "io/svg.h"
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
  bool gray = true;
  const dpp::CompressedImage points = FromPointImage(file, &gray);
  const cv::Mat decoded = dpp::RenderPoints(points, gray ? 1 : 3, 1.0);
  cv::Mat reference = input;
  if (input.channels() != decoded.channels()) {
    cv::cvtColor(input, reference, decoded.channels() == 1 ? cv::COLOR_BGR2GRAY
                                                           : cv::COLOR_GRAY2BGR);
  }
  if (reference.size() != decoded.size() || reference.depth() != CV_8U) return;
  (*result)["ssim"] = io::Ssim(reference, decoded);
  (*result)["psnr_db"] = io::Psnr(reference, decoded);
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
      // Tiles run at this count; a whole image places this many points
      // greedily to measure their bytes (below), the count it was tuned at.
      o.model.max_points = tiled ? PointsFor(0.985 * budget, smallest, kStartBytesPerPoint)
                                 : PointsFor(0.95 * budget, smallest, kGreedyBytesPerPoint);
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
      return RunTiled(ctx, image->pixels, gray, budget, smallest, sized, o, executor);
    }
    // From the annealed points (ChooseColourStep).
    const bool choose_step = ChoosesColourStep(budget);
    int64_t second_proposals = 0;
    StatusOr<dpp::CompressedImage> points = [&]() -> StatusOr<dpp::CompressedImage> {
      if (budget <= 0) return dpp::CompressImage(image->pixels, o, executor, callback, &summary);
      // The point count from the bytes per point of the greedy start, so
      // that the chain anneals about the points the file will hold: grown
      // afterwards, points are placed greedily, not annealed (a start from
      // a fixed 3.5 bytes a point left 2 KB emoji a third short).
      StatusOr<dpp::CompressedImage> start =
          dpp::GreedyPoints(image->pixels, o.model.max_points, o.model);
      if (!start.ok()) return start.status();
      const int n = static_cast<int>(start->points.size()) - 4;
      // The steps the result will likely take: an annealed set of this
      // size leaves about kAnnealedErrorPerGreedy of the greedy one's error.
      const DppSteps steps = StepsFor(image->pixels, *start, o.model, sized, colour_step_,
                                   kAnnealedErrorPerGreedy);
      const int64_t size = static_cast<int64_t>(
          io::EncodePointImage(ToPointImage(*start, gray, steps)).size());
      const double per_point = n > 0 ? std::max(0.5, double(size - smallest) / n) : kStartBytesPerPoint;
      o.model.max_points = PointsFor(0.985 * budget, smallest, kAnnealedBytesPerGreedy * per_point);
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
    if (choose_step) {
      // The second half of the proposals anneals the set grown for the step
      // chosen: points added greedily after a single run stay where the
      // greedy pass put them (the 9 emoji AVIF fits at 1 KB: SSIM 0.9461
      // with one run, 0.9538 with a second at the same step).
      StatusOr<ColourStepChoice> choice =
          ChooseColourStep(image->pixels, gray, budget, smallest, o.model, *points, steps);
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
      PARSIMONY_RETURN_IF_ERROR(FitToBudget(image->pixels, gray, budget, smallest, o.model, steps,
                                            &*points, &out, &bytes, &resizes));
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
  // in memory, which is what tiles avoid.
  StatusOr<nlohmann::json> RunTiled(const JobContext& ctx, const cv::Mat& image, bool gray,
                                    int64_t budget, int64_t fixed, bool sized,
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
    for (; runs < 3; ++runs) {
      StatusOr<dpp::CompressedImage> points = CompressTiled(image, t, executor);
      if (!points.ok()) return points.status();
      if (runs == 0) {
        steps = StepsFor(image, *points, o.model, sized, colour_step_);
        if (choose_step) {
          // The step chosen as for a whole image (ChooseColourStep), then
          // the tiles rerun at the count it affords, so that every point is
          // annealed; that run replaces this one.
          StatusOr<std::pair<DppSteps, int>> chosen = ChooseColourStepTiled(
              image, gray, budget, fixed, o.model, *points, steps, tiles_, executor);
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
      if (budget > 0 && size <= budget && size > static_cast<int64_t>(best_bytes.size())) {
        best_out = out;
        best_bytes = bytes;
      }
      // The window, [0.97, 1] of the budget while reruns are left (bytes
      // left unused are quality given away), [0.9, 1] at the last.
      const double low = runs < 2 ? 0.97 : 0.9;
      if (budget <= 0 || (size <= budget && size >= std::ceil(low * budget))) break;
      if (ctx.monitor->cut() || runs == 2) break;  // the last run, or past --time-limit
      const double target = 0.985 * budget;
      const int64_t asked = t.total_points;
      double next = asked * (target - fixed) / std::max<double>(1, size - fixed);
      if (last_size >= 0 && size != last_size && asked != last_asked) {
        next = asked + (target - size) * double(asked - last_asked) / double(size - last_size);
      }
      // The tiles kept well under the points asked for (their chains found
      // no point that pays), or more points asked for gave no more bytes:
      // the image needs no more.
      const int64_t kept = static_cast<int64_t>(out.points.size()) - 4;
      if (size < budget && (kept < 0.9 * asked ||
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
    if (budget > 0 && static_cast<int64_t>(bytes.size()) > budget && ctx.monitor->cut()) {
      return ResourceExhausted("stopped at --time-limit with " + std::to_string(bytes.size()) +
                               " bytes, more than --bytes " + std::to_string(budget) +
                               ": give it more time");
    }
    if (budget > 0 && static_cast<int64_t>(bytes.size()) > budget) {
      return Internal("the tiled file has " + std::to_string(bytes.size()) + " bytes, more than "
                      "--bytes " + std::to_string(budget) + " after 3 runs; give a larger --bytes");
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
    return result;
  }

  // A byte budget chooses its colour step unless --colour-step sets it.
  bool ChoosesColourStep(int64_t budget) const { return budget > 0 && colour_step_ == 0; }

  dpp::CompressRunOptions options_;
  TileOptions tiles_;
  int points_ = -1;
  int colour_step_ = 0;       // 0: StepsFor chooses
  double position_step_ = 0;  // 0: AutoPositionStep chooses
  std::string bytes_text_;
  const FlagParser* flags_ = nullptr;
};

// ---------------------------------------------------------------------------
// Triangles as SVG. SVG cannot interpolate three vertex colours, so each
// triangle gets a two-stop linear gradient: colour varies along one
// direction u only, c(x) = c̄ + B (u·(x - x̄)), x̄ and c̄ the vertex means.
// u and B minimize Σ_k |c_k - c̄ - B (u·d_k)|² over the vertices (d_k =
// p_k - x̄, e_k = c_k - c̄). For fixed u, B = Σ e_k t_k / Σ t_k² with
// t_k = u·d_k, and the best u maximizes uᵀ Dᵀ E Eᵀ D u / uᵀ Dᵀ D u (rows of D
// and E: d_k and e_k), a 2x2 generalized eigenproblem. That u is the
// direction of steepest change: when the three colours lie on one line in
// colour space (a grey triangle, a blend of two colours) it is the gradient
// of the triangle's affine colour (of its luminance, say) and the fit is
// exact; otherwise it weighs every channel's change (for an equilateral
// triangle, the top eigenvector of GᵀG, G the colour Jacobian), and the
// third colour's part that lies off the line is the residual.
// Because a triangle's area covariance is proportional to Σ d_k d_kᵀ, this
// vertex fit is also the least-squares fit of the affine colour over the
// triangle's area. The stops sit where the vertices project to the
// extremes of t, so "pad" never acts inside the triangle; stop colours are
// clamped to [0, 1].
// ---------------------------------------------------------------------------

// Vertex colours at most one 8-bit level apart get a flat fill: a gradient
// could show at most one band edge there.
constexpr double kFlatSpread = 1.5 / 255;

io::SvgPaint TrianglePaint(const std::array<Vec2, 3>& p,
                           const std::array<Eigen::Vector3d, 3>& c) {
  const Vec2 x_mean = (p[0] + p[1] + p[2]) / 3;
  const Eigen::Vector3d c_mean = (c[0] + c[1] + c[2]) / 3;
  const Eigen::Vector3d spread =
      c[0].cwiseMax(c[1]).cwiseMax(c[2]) - c[0].cwiseMin(c[1]).cwiseMin(c[2]);
  const auto flat = Rgba{c_mean[0], c_mean[1], c_mean[2], 1};
  if (spread.maxCoeff() < kFlatSpread) return flat;
  Eigen::Matrix<double, 3, 2> d;
  Eigen::Matrix3d e;
  for (int k = 0; k < 3; ++k) {
    d.row(k) = (p[k] - x_mean).transpose();
    e.row(k) = (c[k] - c_mean).transpose();
  }
  const Eigen::Matrix2d shape = d.transpose() * d;
  const Eigen::Matrix<double, 2, 3> de = d.transpose() * e;
  // A sliver (or a triangle of repeated points) has no direction to fit.
  if (!(shape.determinant() > 1e-9 * shape.trace() * shape.trace())) return flat;
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> solver(de * de.transpose(), shape);
  if (solver.info() != Eigen::Success) return flat;
  const Vec2 u = solver.eigenvectors().col(1).normalized();  // largest eigenvalue
  Eigen::Vector3d t;
  for (int k = 0; k < 3; ++k) t[k] = u.dot(d.row(k).transpose());
  const Eigen::Vector3d b = e.transpose() * t / t.squaredNorm();
  const double t0 = t.minCoeff(), t1 = t.maxCoeff();
  auto color = [&](double tk) {
    const Eigen::Vector3d v = (c_mean + b * tk).cwiseMax(0.0).cwiseMin(1.0);
    return Rgba{v[0], v[1], v[2], 1};
  };
  LinearGradient g;
  g.p0 = x_mean + t0 * u;
  g.p1 = x_mean + t1 * u;
  g.from = color(t0);
  g.to = color(t1);
  return g;
}

// The triangles of `points` at `scale` x their coordinates on a
// width x height canvas, one closed path each. Antialiased, two triangles
// sharing an edge each cover the pixels on it partly, and the background
// shows through as hairline seams. The document asks for
// shape-rendering="crispEdges" instead: each pixel goes to the triangle
// holding its centre, which is also how RenderPoints samples, and edges
// between triangles are not image edges (colour is nearly continuous across
// them), so nothing is lost. Measured with rsvg-convert on a 128 x 96
// test image against the PNG decode: SSIM 0.969 with crispEdges, 0.900 with
// a 0.5 px stroke in each triangle's own paint instead (seams still show),
// 0.956 with a 1 px stroke, 0.50 with neither. A renderer that ignores the
// hint shows the seams.
io::SvgDocument TriangleSvg(const io::PointImage& points,
                            const std::vector<std::array<int, 3>>& triangles, double scale,
                            int width, int height) {
  io::SvgDocument doc;
  doc.width_px = width;
  doc.height_px = height;
  doc.shape_rendering = io::SvgShapeRendering::kCrispEdges;
  for (const auto& tri : triangles) {
    std::array<Vec2, 3> p;
    std::array<Eigen::Vector3d, 3> c;
    for (int k = 0; k < 3; ++k) {
      const io::ColoredPoint& v = points.points[tri[k]];
      p[k] = Vec2(v.x * scale, v.y * scale);
      c[k] = Eigen::Vector3d(v.r, v.g, v.b) / 255.0;
    }
    io::SvgPath path;
    path.polylines.push_back(Polyline{{p[0], p[1], p[2]}, true});
    path.fill = TrianglePaint(p, c);
    doc.elements.push_back(std::move(path));
  }
  return doc;
}

class DppDecompressCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("scale", &scale_, "render at this multiple of the stored size",
                    Bounds::OpenClosed(0, 16));
    flags.AddString("svg", &svg_,
                    "also write the triangles as SVG here, at the decoded size, one linear "
                    "gradient each (for single runs: in a batch every job writes this file)");
  }
  Status CheckOptions() const override { return Status::Ok(); }
  std::vector<NamedPath> ExtraOutputs() const override { return {{"--svg", svg_, ".svg"}}; }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::PointImage> in = io::ReadPointImage(ctx.input);
    if (!in.ok()) return in.status();
    const double out_pixels = in->width * scale_ * in->height * scale_;
    if (out_pixels > static_cast<double>(ctx.load.max_pixels)) {
      return ResourceExhausted(ctx.input + ": decoding at --scale " + FormatNumber(scale_) +
                               " makes " + FormatNumber(std::round(out_pixels)) +
                               " pixels, more than --max-pixels allows; lower --scale");
    }
    bool gray = true;
    const dpp::CompressedImage points = FromPointImage(*in, &gray);
    // RenderPoints' size.
    const int width = std::max(1, static_cast<int>(std::lround(in->width * scale_)));
    const int height = std::max(1, static_cast<int>(std::lround(in->height * scale_)));
    if (!ctx.output.empty()) {
      const cv::Mat image = dpp::RenderPoints(points, gray ? 1 : 3, scale_);
      PARSIMONY_RETURN_IF_ERROR(io::WritePng(ctx.output, image));
    }
    nlohmann::json result = {{"brief", ctx.input + ": " + std::to_string(width) + "x" +
                                           std::to_string(height) + " from " +
                                           std::to_string(in->points.size()) + " points"},
                             {"width", width},
                             {"height", height},
                             {"points", in->points.size()}};
    if (!svg_.empty()) {
      // Triangulated as RenderPoints does, scaled first, so that the SVG
      // splits cocircular quadruples by the same diagonals as the PNG.
      dpp::CompressedImage scaled = points;
      for (auto& p : scaled.points) p = {p[0] * scale_, p[1] * scale_};
      const std::vector<std::array<int, 3>> triangles = dpp::TriangulatePoints(scaled);
      PARSIMONY_RETURN_IF_ERROR(
          io::WriteSvg(svg_, TriangleSvg(*in, triangles, scale_, width, height)));
      result["svg"] = svg_;
      result["triangles"] = triangles.size();
    }
    return result;
  }

 private:
  double scale_ = 1.0;
  std::string svg_;
};

}  // namespace

std::unique_ptr<Command> MakeDppCompressCommand() {
  return std::make_unique<DppCompressCommand>();
}
std::unique_ptr<Command> MakeDppDecompressCommand() {
  return std::make_unique<DppDecompressCommand>();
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
