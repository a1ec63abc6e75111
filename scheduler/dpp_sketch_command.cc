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
    flags.AddDouble("alpha", &options_.lines.model.alpha,
                    "line network: prior against fidelity, in (0, 1)");
    flags.AddDouble("lambda", &options_.curves.lambda,
                    "curves: simplicity against fidelity, in [0, 1) (higher: fewer curves)");
    flags.AddDouble("band", &options_.lines.model.band_px,
                    "the widest stroke half-width in px looked for (>= 0.5)");
    flags.AddInt("proposals", &options_.lines.anneal.proposals,
                 "proposals of the line network's annealing");
    flags.AddInt("chains", &options_.lines.anneal.num_chains, "parallel tempering replicas");
    flags.AddDouble("stroke-width", &stroke_width_, "stroke width of the SVG curves in px (> 0)");
  }
  Status CheckOptions() const override {
    const double a = options_.lines.model.alpha, l = options_.curves.lambda;
    if (!(a > 0 && a < 1)) {
      return InvalidArgument("option --alpha = " + std::to_string(a) + " must be in (0, 1)");
    }
    if (!(l >= 0 && l < 1)) {
      return InvalidArgument("option --lambda = " + std::to_string(l) + " must be in [0, 1)");
    }
    if (!(options_.lines.model.band_px >= 0.5)) {
      return InvalidArgument("option --band must be >= 0.5");
    }
    if (options_.lines.anneal.proposals < 1000) {
      return InvalidArgument("option --proposals must be >= 1000");
    }
    if (options_.lines.anneal.num_chains < 1) {
      return InvalidArgument("option --chains must be >= 1");
    }
    if (!(stroke_width_ > 0)) return InvalidArgument("option --stroke-width must be > 0");
    return options_.Check();
  }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = io::LoadImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    dpp::DppSketchOptions o = options_;
    o.lines.anneal.seed = ctx.seed;
    o.lines.anneal.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    auto callback = [&](const TemperingProgress& p) {
      ctx.progress->Update("dpp sketch: " + ctx.input, p.proposals, p.best_energy);
      return true;
    };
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
