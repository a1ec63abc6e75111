// `parsimony dpp lines in.png -o out.svg`: the active edges of a Delaunay
// point process (models/dpp/lines.h, thesis 6.3.1) as SVG polylines.
#include "scheduler/dpp_lines_command.h"

#include <cstdio>
#include <optional>
#include <string>

#include "io/image.h"
#include "io/svg.h"
#include "models/dpp/lines.h"
#include "scheduler/dpp_lines_tiled.h"
#include "scheduler/parallel.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

class DppLinesCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags_ = &flags;  // outlives every Run: it is the command line's parser
    flags.AddDouble("alpha", &options_.run.model.alpha,
                    "prior against fidelity: higher gives fewer, longer lines", Bounds::Open(0, 1),
                    "LineNetworkOptions.alpha");
    flags.AddDouble("beta", &options_.run.model.beta,
                    "weight of the connectivity term (free ends, sharp turns)",
                    Bounds::Closed(0, 1000), "LineNetworkOptions.beta");
    flags.AddDouble("band", &options_.run.model.band_px,
                    "the widest line half-width in px looked for", Bounds::Closed(0.5, 256),
                    "LineNetworkOptions.band_px");
    flags.AddString("polarity", &polarity_,
                    "the lines looked for: dark, light, either, or auto (the opposite of the "
                    "image's median grey); one polarity keeps the gaps between wide lines "
                    "(with a larger --band) from reading as lines (default: either, auto for "
                    "images larger than --tile)");
    flags.AddDouble("min-edge-px", &options_.run.model.length_b_px,
                    "edges shorter than about half this length in px pay the short-edge prior: "
                    "lower follows tighter curves and keeps shorter branches, higher ignores "
                    "texture and noise",
                    Bounds::OpenClosed(0, 10000), "LineNetworkOptions.length_b_px");
    flags.AddInt("proposals", &options_.run.anneal.proposals, "proposals of the annealing",
                 Bounds::Closed(1000, 1e10), "AnnealOptions.proposals");
    flags.AddInt("chains", &options_.run.anneal.num_chains, "parallel tempering replicas",
                 Bounds::Closed(1, 256), "AnnealOptions.num_chains");
    flags.AddInt("tile", &options_.tiles.tile_px,
                 "images wider or taller than this (px) run in tiles of about this side, "
                 "concurrently, their lines joined across tile borders; --proposals is per tile",
                 Bounds::Closed(64, 65535), "TileOptions.tile_px");
    flags.AddInt("coarse", &options_.coarse_factor,
                 "0: one pass; F >= 2: passes at 1/F, ... 1/4, 1/2 of the size find lines "
                 "wider than --band (best with --polarity auto, light or dark), added where "
                 "nothing was found before (default: 0, 4 for images larger than --tile)",
                 Bounds::Closed(0, 64), "TiledLineOptions.coarse_factor");
    flags.AddDouble("stroke-width", &stroke_width_, "stroke width of the SVG lines in px",
                    Bounds::OpenClosed(0, 1000));
  }
  Status CheckOptions() const override {
    if (!ParsePolarity(polarity_).has_value()) {
      return InvalidArgument("option --polarity expects dark, light, either or auto, got '" +
                             polarity_ + "'");
    }
    return options_.Check();
  }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    TiledLineOptions o = options_;
    // Images in tiles are scans and photos of a page or a leaf, where the
    // widest lines (a midrib, 13 px on the 12.5 MP leaf) exceed the band:
    // the coarse passes find them, and one polarity keeps the cells between
    // the veins from reading as lines at those scales (the leaf: with both
    // defaults, recall on its widest veins 0.915 / 0.948 at 3 px, 78 s at 2
    // threads, against 0.109 / 0.056 in 74 s with neither; with --coarse 4
    // and either polarity 0.736 / 0.649 at precision 0.841;
    // docs/BENCHMARKS.md).
    const bool in_tiles =
        image->pixels.cols > o.tiles.tile_px || image->pixels.rows > o.tiles.tile_px;
    std::string polarity = polarity_;
    if (in_tiles && !flags_->WasSet("polarity")) polarity = "auto";
    if (in_tiles && !flags_->WasSet("coarse")) o.coarse_factor = 4;
    o.run.model.polarity = *ParsePolarity(polarity);
    o.run.anneal.seed = ctx.seed;
    o.run.anneal.image_id = ctx.image_id;
    JobMonitor* monitor = ctx.monitor;
    o.should_stop = [monitor] { return monitor->Expired(); };
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    TemperingCallback callback = ctx.monitor->Callback("dpp lines: " + ctx.input);
    StatusOr<TiledLineNetwork> tiled =
        ExtractLinesTiled(image->pixels, o, executor, callback, &summary);
    if (!tiled.ok()) return tiled.status();
    const dpp::LineNetwork& network = tiled->network;
    if (network.lines.empty()) {
      std::fprintf(stderr,
                   "parsimony: warning: %s: no line found; try a lower --alpha, more --proposals, "
                   "or a lower --min-edge-px (lines shorter than about half of it are ignored)\n",
                   ctx.input.c_str());
    }
    double length = 0;
    for (const Polyline& l : network.lines) {
      for (size_t i = 0; i + 1 < l.points.size(); ++i) length += (l.points[i + 1] - l.points[i]).norm();
      if (l.closed && l.points.size() > 2) length += (l.points.front() - l.points.back()).norm();
    }
    if (!ctx.output.empty()) {
      io::SvgDocument doc;
      doc.width_px = image->pixels.cols;
      doc.height_px = image->pixels.rows;
      io::SvgPath path;
      path.id = "network";
      path.polylines = network.lines;
      io::SvgStroke stroke;
      stroke.paint = Rgba{0.85, 0.1, 0.1, 1};
      stroke.width_px = stroke_width_;
      stroke.cap = io::SvgLineCap::kRound;
      stroke.join = io::SvgLineJoin::kRound;
      path.stroke = stroke;
      doc.elements.push_back(path);
      PARSIMONY_RETURN_IF_ERROR(io::WriteSvg(ctx.output, doc));
    }
    return nlohmann::json{
        {"brief", ctx.input + ": " + std::to_string(network.lines.size()) + " polylines, " +
                      std::to_string(network.num_active_edges) + " active edges, " +
                      std::to_string(network.num_points) + " points"},
        {"polylines", network.lines.size()},
        {"active_edges", network.num_active_edges},
        {"points", network.num_points},
        {"length_px", length},
        {"alpha", o.run.model.alpha},
        {"polarity", polarity},
        {"coarse", o.coarse_factor},
        {"tiles", tiled->num_tiles},
        {"joins", tiled->num_joins},
        {"coarse_lines", tiled->num_coarse_lines},
        {"run", RunReport(summary)}};
  }

 private:
  static std::optional<dpp::LinePolarity> ParsePolarity(const std::string& polarity) {
    if (polarity == "either") return dpp::LinePolarity::kEither;
    if (polarity == "dark") return dpp::LinePolarity::kDark;
    if (polarity == "light") return dpp::LinePolarity::kLight;
    if (polarity == "auto") return dpp::LinePolarity::kAuto;
    return std::nullopt;
  }

  TiledLineOptions options_;
  std::string polarity_ = "either";
  double stroke_width_ = 1.5;
  const FlagParser* flags_ = nullptr;
};

}  // namespace

std::unique_ptr<Command> MakeDppLinesCommand() { return std::make_unique<DppLinesCommand>(); }

}  // namespace parsimony::scheduler
