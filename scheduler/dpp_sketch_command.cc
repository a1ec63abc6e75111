// `parsimony dpp sketch in.png -o out.svg`: a line drawing as cubic Bézier
// curves grouped on the active edges of a Delaunay point process
// (models/dpp/curves.h, thesis 6.3.2).
#include "scheduler/dpp_sketch_command.h"

#include <cstdio>

#include "io/image.h"
#include "io/svg.h"
#include "models/dpp/curves.h"
#include "scheduler/parallel.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

class DppSketchCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("alpha", &options_.lines.model.alpha, "line network: prior against fidelity",
                    Bounds::Open(0, 1), "LineNetworkOptions.alpha");
    flags.AddDouble("lambda", &options_.curves.lambda,
                    "curves: simplicity against fidelity (higher: fewer curves)",
                    Bounds::ClosedOpen(0, 1), "CurveNetworkOptions.lambda");
    flags.AddDouble("band", &options_.lines.model.band_px,
                    "the widest stroke half-width in px looked for", Bounds::Closed(0.5, 256),
                    "LineNetworkOptions.band_px");
    flags.AddInt("proposals", &options_.lines.anneal.proposals,
                 "proposals of the line network's annealing", Bounds::Closed(1000, 1e10),
                 "AnnealOptions.proposals");
    flags.AddInt("chains", &options_.lines.anneal.num_chains, "parallel tempering replicas",
                 Bounds::Closed(1, 256), "AnnealOptions.num_chains");
    flags.AddDouble("stroke-width", &stroke_width_, "stroke width of the SVG curves in px",
                    Bounds::OpenClosed(0, 1000));
  }
  Status CheckOptions() const override { return options_.Check(); }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    dpp::DppSketchOptions o = options_;
    o.lines.anneal.seed = ctx.seed;
    o.lines.anneal.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    TemperingCallback callback = ctx.monitor->Callback("dpp sketch: " + ctx.input);
    StatusOr<dpp::DppSketch> result =
        dpp::VectorizeByDpp(image->pixels, o, executor, callback, &summary);
    if (!result.ok()) return result.status();
    if (result->network.curves.empty()) {
      std::fprintf(stderr,
                   "parsimony: warning: %s: no stroke found; try a lower --alpha or more "
                   "--proposals\n",
                   ctx.input.c_str());
    }
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WriteSvg(
          ctx.output, io::StrokedCurves(image->pixels.cols, image->pixels.rows,
                                        result->network.curves, "curve-", stroke_width_)));
    }
    const size_t n = result->network.curves.size();
    return nlohmann::json{
        {"brief", ctx.input + ": " + std::to_string(n) + " cubic curves from " +
                      std::to_string(result->lines.num_active_edges) + " active edges"},
        {"curves", n},
        {"control_points", 4 * n},
        {"active_edges", result->lines.num_active_edges},
        {"points", result->lines.num_points},
        {"energy", {{"total", result->energy},
                    {"curve_network", result->network.energy},
                    {"curve_fidelity_px2", result->network.fidelity_px2},
                    {"alpha", o.lines.model.alpha},
                    {"lambda", o.curves.lambda},
                    {"epsilon", o.curves.epsilon}}},
        {"run", RunReport(summary)}};
  }

 private:
  dpp::DppSketchOptions options_;
  double stroke_width_ = 2;
};

}  // namespace

std::unique_ptr<Command> MakeDppSketchCommand() { return std::make_unique<DppSketchCommand>(); }

}  // namespace parsimony::scheduler
