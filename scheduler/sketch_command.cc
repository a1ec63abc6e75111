// `parsimony sketch`: a line drawing to a compact network of Bézier curves
// (models/sketch, thesis chapter 4).
#include "scheduler/sketch_command.h"

#include <algorithm>
#include <map>
#include <thread>

#include "io/constraints.h"
#include "io/image.h"
#include "io/svg.h"
#include "models/sketch/sketch.h"
#include "scheduler/parallel.h"
#include "scheduler/sketch_tiled.h"

namespace parsimony::scheduler {
namespace {

namespace sk = models::sketch;

class SketchCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("lambda", &options_.energy.lambda,
                    "simplicity against fidelity (higher: fewer curves)", Bounds::Closed(0, 1),
                    "EnergyOptions.lambda");
    flags.AddDouble("mu", &options_.energy.mu, "cost per Bézier degree (higher: straighter)",
                    Bounds::Closed(0, 1000), "EnergyOptions.mu");
    flags.AddInt("threshold", &options_.skeleton.threshold,
                 "ink is darker than this gray level", Bounds::Closed(1, 255).Or(-1, "Otsu"),
                 "SkeletonOptions.threshold");
    flags.AddInt("ball-radius", &options_.skeleton.ball_radius_px,
                 "trapped-ball radius in px: gaps narrower than ~2x this are closed",
                 Bounds::Closed(1, 64), "SkeletonOptions.ball_radius_px");
    flags.AddBool("no-open-curves", &no_open_curves_,
                  "drawing of closed regions: do not look for open curves");
    flags.AddInt("chains", &chains_,
                 "parallel tempering replicas (the default follows this machine's cores, not "
                 "--threads, so the result does not depend on the thread count; in tiles, 1 a "
                 "tile)",
                 Bounds::Closed(1, 256).Or(-1, "one per core"), "SketchOptions.num_chains");
    flags.AddDouble("hottest-ratio", &options_.hottest_ratio,
                    "initial temperature of the hottest replica relative to the coldest",
                    Bounds::Closed(1, 1e6), "SketchOptions.hottest_ratio");
    flags.AddDouble("swap-target", &options_.target_swap_acceptance,
                    "the replicas' ladder adapts toward this swap acceptance", Bounds::Open(0, 1),
                    "SketchOptions.target_swap_acceptance");
    flags.AddBool("tangent-continuity", &options_.finalize.tangent_continuity,
                  "align the tangents of almost collinear successive curves");
    flags.AddDouble("stroke-width", &stroke_width_,
                    "stroke width of every output curve in px, dots included",
                    Bounds::OpenClosed(0, 1000).Or(-1, "median line thickness; dots their own"));
    flags.AddDouble("split-error", &options_.split.max_rms_px,
                    "initial segments are split until their RMS fitting error is below this (px)",
                    Bounds::OpenClosed(0, 100), "SplitOptions.max_rms_px");
    flags.AddDouble("corner-angle", &options_.split.corner_angle_deg,
                    "initial segments are split where the line turns sharper than this "
                    "(degrees; 0: never)",
                    Bounds::ClosedOpen(0, 180),
                    "SplitOptions.corner_angle_deg");
    flags.AddInt("max-proposals", &options_.max_proposals,
                 "stop the exploration after this many proposals",
                 Bounds::Closed(0, 1e12).Or(-1, "cool to the end"), "SketchOptions.max_proposals");
    flags.AddDouble("max-seconds", &options_.max_seconds,
                    "anneal in this many seconds (cooling follows the clock)",
                    Bounds::OpenClosed(0, 604800).Or(-1, "by proposals"),
                    "SketchOptions.max_seconds");
    flags.AddInt("tile", &tiles_.tile_px,
                 "drawings wider or taller than this (px) run in tiles of about this side: "
                 "skeletons concurrently, the exploration split by tile with a seam pass",
                 Bounds::Closed(64, 65535), "TileOptions.tile_px");
    flags.AddDouble("seam-start", &options_.seam_start,
                    "in tiles, the seam pass starts at this fraction of the initial temperature",
                    Bounds::OpenClosed(0, 1), "SketchOptions.seam_start");
    flags.AddString("dump-initial", &dump_initial_,
                    "write the initial segments, with their ids, to this SVG");
    flags.AddString("constraints", &constraints_path_,
                    "JSON file of merge / split / freeze constraints on segment ids");
  }

  Status CheckOptions() const override {
    sk::SketchOptions o = options_;
    o.skeleton.open_curves = !no_open_curves_;
    return TiledSketchOptions{o, tiles_}.Check();
  }

  std::vector<NamedPath> ExtraInputs() const override {
    return {{"--constraints", constraints_path_, ".json"}};
  }
  std::vector<NamedPath> ExtraOutputs() const override {
    return {{"--dump-initial", dump_initial_, ".svg"}};
  }

  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    sk::SketchConstraints constraints;
    if (!constraints_path_.empty()) {
      StatusOr<io::CurveConstraints> c = io::ReadCurveConstraints(constraints_path_);
      if (!c.ok()) return c.status();
      constraints.merge = c->merge;
      constraints.split = c->split;
      constraints.freeze = c->freeze;
    }
    io::ImageLoadOptions load = ctx.load;
    load.color = io::ImageLoadOptions::Color::kGray;
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, load);
    if (!image.ok()) return image.status();

    sk::SketchOptions options = options_;
    options.skeleton.open_curves = !no_open_curves_;
    // The replica count shapes the result, the thread count must not: the
    // default follows the machine's cores, never --threads or OMP_NUM_THREADS.
    // A drawing in tiles spends the cores on its tiles: one chain a tile
    // scores as two replicas do (2 MP in 2 x 2 tiles: 220 curves, energy
    // 247.6, against 219, 247.9) in 0.6 of the time.
    const bool tiled = SplitIntoTiles(image->pixels.cols, image->pixels.rows, tiles_).size() > 1;
    options.num_chains = chains_ != -1 ? chains_
                         : tiled       ? 1
                                       : std::max(1u, std::thread::hardware_concurrency());
    options.seed = ctx.seed;
    options.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    TemperingCallback callback = ctx.monitor->Callback("sketch: exploring " + ctx.input);
    ctx.progress->Update("sketch: skeleton " + ctx.input);
    StatusOr<sk::SketchResult> result = VectorizeSketchTiled(
        image->pixels, TiledSketchOptions{options, tiles_}, constraints, executor, callback);
    if (!result.ok()) return result.status();

    const double width = stroke_width_ > 0 ? stroke_width_ : result->median_thickness_px;
    if (!dump_initial_.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WriteSvg(
          dump_initial_, io::StrokedCurves(result->width, result->height,
                                           result->initial_segments, "seg-",
                                           std::max(1.0, width / 2))));
    }
    std::vector<Bezier> curves;
    // A dot keeps its own width unless the user asked for one width.
    std::vector<double> widths;
    std::map<int, int> degrees;
    int control_points = 0;
    for (const auto& c : result->curves) {
      curves.push_back(c.curve);
      widths.push_back(stroke_width_ <= 0 && c.width_px > 0 ? c.width_px : width);
      ++degrees[c.curve.degree()];
      control_points += c.curve.degree() + 1;
    }
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WriteSvg(
          ctx.output, io::StrokedCurves(result->width, result->height, curves, "curve-", widths)));
    }
    nlohmann::json degree_counts = nlohmann::json::object();
    for (const auto& [d, n] : degrees) degree_counts[std::to_string(d)] = n;
    const RunSummary& s = result->summary;
    nlohmann::json summary = {{"termination", TerminationName(s.termination)},
                              {"message", s.message},
                              {"brief", s.BriefReport()},
                              {"initial_energy", s.initial_energy},
                              {"best_energy", s.best_energy},
                              {"proposals", s.proposals},
                              {"accepted", s.accepted},
                              {"replica_acceptance", s.replica_acceptance},
                              {"swap_acceptance", s.swap_acceptance},
                              {"round_trips", s.round_trips},
                              {"seconds", s.wall_seconds}};
    std::string brief = ctx.input + ": " + std::to_string(curves.size()) + " curves (" +
                        std::to_string(control_points) + " control points) from " +
                        std::to_string(result->num_edges) + " initial segments";
    for (const std::string& w : result->warnings) {
      std::fprintf(stderr, "parsimony: warning: %s: %s\n", ctx.input.c_str(), w.c_str());
    }
    return nlohmann::json{
        {"brief", brief},
        {"curves", curves.size()},
        {"degrees", degree_counts},
        {"control_points", control_points},
        {"dots", result->num_dots},
        {"rings", result->num_rings},
        {"initial_segments", result->num_edges},
        {"nodes", result->num_nodes},
        {"stroke_width_px", width},
        {"median_thickness_px", result->median_thickness_px},
        {"energy", {{"total", result->energy},
                    {"fidelity", result->terms.fidelity},
                    {"simplicity", result->terms.simplicity},
                    {"lambda", options.energy.lambda},
                    {"mu", options.energy.mu}}},
        {"chains", options.num_chains},
        {"regions", result->num_regions},
        {"seam_hyperedges", result->seam_hyperedges},
        {"run", summary},
        {"warnings", result->warnings},
        {"timings_s", {{"skeleton", result->skeleton_seconds},
                       {"graph", result->graph_seconds},
                       {"explore", result->explore_seconds},
                       {"seam", result->seam_seconds},
                       {"finalize", result->finalize_seconds}}}};
  }

 private:
  sk::SketchOptions options_;
  TileOptions tiles_ = TiledSketchOptions().tiles;
  bool no_open_curves_ = false;
  int chains_ = -1;
  double stroke_width_ = -1;
  std::string dump_initial_;
  std::string constraints_path_;
};

}  // namespace

std::unique_ptr<Command> MakeSketchCommand() { return std::make_unique<SketchCommand>(); }

}  // namespace parsimony::scheduler
