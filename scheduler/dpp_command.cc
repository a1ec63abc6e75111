// `parsimony dpp compress` / `dpp decompress`: images as colored Delaunay
// points (models/dpp/compression.h, thesis 6.3.4) in the .dpp format
// (io/dpp_format.h).
#include "scheduler/dpp_command.h"

#include <algorithm>
#include <cmath>

#include "io/dpp_format.h"
#include "io/image.h"
#include "models/dpp/compression.h"
#include "scheduler/parallel.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

uint8_t ToByte(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(255 * v), 0L, 255L));
}

class DppCompressCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags_ = &flags;  // outlives every Run: it is the command line's parser
    flags.AddDouble("alpha", &options_.model.alpha,
                    "simplicity against fidelity, in (0, 1): higher gives fewer points");
    flags.AddDouble("poisson", &options_.model.poisson,
                    "Poisson parameter λ of the point prior |p|/λ (> 0)");
    flags.AddInt("proposals", &options_.proposals, "proposals of the annealing");
    flags.AddInt("points", &points_,
                 "at most this many points (a size target; α then defaults to 1e-5); -1: no cap");
    flags.AddInt("chains", &options_.num_chains, "parallel tempering replicas");
  }
  Status CheckOptions() const override {
    if (points_ < -1) return InvalidArgument("option --points must be -1 (no cap) or >= 0");
    const Status s = options_.Check();
    if (!s.ok() && s.message().find("alpha") != std::string::npos) {
      return InvalidArgument("option --alpha = " + std::to_string(options_.model.alpha) +
                             " must be in (0, 1)");
    }
    return s;
  }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = io::LoadImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    dpp::CompressRunOptions o = options_;
    if (points_ >= 0) {
      o.model.max_points = points_;
      if (!flags_->WasSet("alpha")) o.model.alpha = 1e-5;
    }
    o.seed = ctx.seed;
    o.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    auto callback = [&](const TemperingProgress& p) {
      ctx.progress->Update("dpp compress: " + ctx.input, p.proposals, p.best_energy);
      return true;
    };
    StatusOr<dpp::CompressedImage> points =
        dpp::CompressImage(image->pixels, o, executor, callback, &summary);
    if (!points.ok()) return points.status();
    io::PointImage out;
    out.width = points->width;
    out.height = points->height;
    const bool gray = image->pixels.channels() == 1;
    for (size_t i = 0; i < points->points.size(); ++i) {
      const auto& c = points->colors[i];
      io::ColoredPoint p;
      p.x = points->points[i][0];
      p.y = points->points[i][1];
      // The model's channels are OpenCV's: B, G, R.
      p.r = ToByte(gray ? c[0] : c[2]);
      p.g = ToByte(gray ? c[0] : c[1]);
      p.b = ToByte(c[0]);
      out.points.push_back(p);
    }
    const std::string bytes = io::EncodePointImage(out);
    if (!ctx.output.empty()) PARSIMONY_RETURN_IF_ERROR(io::WritePointImage(ctx.output, out));
    const double pixels = static_cast<double>(out.width) * out.height;
    return nlohmann::json{
        {"brief", ctx.input + ": " + std::to_string(out.points.size()) + " points, " +
                      std::to_string(bytes.size()) + " bytes"},
        {"points", out.points.size()},
        {"bytes", bytes.size()},
        {"bits_per_pixel", 8.0 * bytes.size() / pixels},
        {"run", {{"termination", TerminationName(summary.termination)},
                 {"brief", summary.BriefReport()},
                 {"best_energy", summary.best_energy},
                 {"proposals", summary.proposals},
                 {"seconds", summary.wall_seconds}}}};
  }

 private:
  dpp::CompressRunOptions options_;
  int points_ = -1;
  const FlagParser* flags_ = nullptr;
};

class DppDecompressCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("scale", &scale_, "render at this multiple of the stored size (> 0)");
  }
  Status CheckOptions() const override {
    if (!(scale_ > 0 && scale_ <= 16)) {
      return InvalidArgument("option --scale must be in (0, 16]");
    }
    return Status::Ok();
  }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::PointImage> in = io::ReadPointImage(ctx.input);
    if (!in.ok()) return in.status();
    const double out_pixels = in->width * scale_ * in->height * scale_;
    if (out_pixels > static_cast<double>(ctx.load.max_pixels)) {
      return ResourceExhausted("decoding " + ctx.input + " at --scale " + std::to_string(scale_) +
                               " makes more pixels than --max-pixels allows");
    }
    dpp::CompressedImage points;
    points.width = in->width;
    points.height = in->height;
    bool gray = true;
    for (const auto& p : in->points) {
      points.points.push_back({p.x, p.y});
      points.colors.push_back({p.b / 255.0, p.g / 255.0, p.r / 255.0});
      gray = gray && p.r == p.g && p.g == p.b;
    }
    if (gray) {
      for (auto& c : points.colors) c = {c[0], 0, 0};
    }
    const cv::Mat image = dpp::RenderPoints(points, gray ? 1 : 3, scale_);
    if (!ctx.output.empty()) PARSIMONY_RETURN_IF_ERROR(io::WritePng(ctx.output, image));
    return nlohmann::json{{"brief", ctx.input + ": " + std::to_string(image.cols) + "x" +
                                        std::to_string(image.rows) + " from " +
                                        std::to_string(in->points.size()) + " points"},
                          {"width", image.cols},
                          {"height", image.rows},
                          {"points", in->points.size()}};
  }

 private:
  double scale_ = 1.0;
};

}  // namespace

std::unique_ptr<Command> MakeDppCompressCommand() {
  return std::make_unique<DppCompressCommand>();
}
std::unique_ptr<Command> MakeDppDecompressCommand() {
  return std::make_unique<DppDecompressCommand>();
}

}  // namespace parsimony::scheduler
