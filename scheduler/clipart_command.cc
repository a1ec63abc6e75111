// `parsimony clipart`: a colour image to a stack of opaque and
// semi-transparent linear-gradient layers (models/clipart, thesis ch. 5).
#include "scheduler/clipart_command.h"

#include <cstdio>
#include <sstream>

#include "engine/rng.h"
#include "io/image.h"
#include "io/image_metrics.h"
#include "io/svg.h"
#include "models/clipart/clipart.h"
#include "scheduler/parallel.h"

namespace parsimony::scheduler {
namespace {

namespace cl = models::clipart;

nlohmann::json ColorJson(const Rgba& c) { return {c.r, c.g, c.b, c.a}; }

// A distinct colour per label (a hash, so neighbours rarely look alike).
cv::Mat LabelColors(const cv::Mat& labels) {
  cv::Mat out(labels.size(), CV_8UC3);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const uint64_t h = SplitMix64(static_cast<uint64_t>(labels.at<int>(y, x)) + 1);
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(h & 0xff, (h >> 8) & 0xff, (h >> 16) & 0xff);
    }
  }
  return out;
}

// "x,y" or "x,y;x,y;..." to points.
StatusOr<std::vector<Vec2>> ParsePoints(const std::string& text) {
  std::vector<Vec2> out;
  std::stringstream all(text);
  std::string item;
  while (std::getline(all, item, ';')) {
    double x = 0, y = 0;
    char comma = 0, extra = 0;
    std::istringstream in(item);
    if (!(in >> x >> comma >> y) || comma != ',' || (in >> extra)) {
      return InvalidArgument("--opaque '" + item +
                             "': expected a point as x,y in pixels (several: x,y;x,y)");
    }
    out.emplace_back(x, y);
  }
  return out;
}

class ClipartCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("lambda", &options_.search.lambda,
                    "simplicity against fidelity; 0.1 suits clean cliparts, photographs want "
                    "about 0.5 (fewer layers, details abstracted away)",
                    Bounds::Closed(0, 1), "SearchOptions.lambda");
    flags.AddDouble("beta", &options_.search.beta,
                    "cost of an opaque layer relative to a semi-transparent one (higher: more "
                    "highlights and shadows as semi-transparent layers)",
                    Bounds::Closed(1, 10), "SearchOptions.beta");
    flags.AddInt("k", &options_.search.k_best,
                 "the tree search follows the k best children of a node", Bounds::Closed(1, 64),
                 "SearchOptions.k_best");
    flags.AddString("opaque", &opaque_,
                    "x,y (or x,y;x,y...): these regions are one opaque layer each; they seed the "
                    "search when the image has no X-junction");
    flags.AddBool("no-xjunctions", &no_xjunctions_,
                  "search without the X-junction generator and roots (ablation)");
    flags.AddBool("refit-all", &options_.search.refit_all,
                  "refit every layer at every node instead of re-using them (ablation; slow)");
    flags.AddString("segmentation", &segmentation_,
                    "label image of the input's size, one colour per region, instead of the "
                    "automatic segmentation");
    flags.AddBool("mean-shift", &options_.segmentation.mean_shift,
                  "smooth with mean shift before segmenting (photographs)");
    flags.AddInt("color-tolerance", &options_.segmentation.color_tolerance,
                 "neighbouring pixels differing by at most this (0-255, every channel) share a "
                 "region",
                 Bounds::Closed(0, 255), "SegmentationOptions.color_tolerance");
    flags.AddInt("max-regions", &options_.segmentation.max_regions,
                 "refuse images that segment into more regions than this", Bounds::Closed(1, 100000),
                 "SegmentationOptions.max_regions");
    flags.AddInt("erosion", &options_.segmentation.erosion_px,
                 "region borders left out of fitting, in px", Bounds::Closed(0, 16),
                 "SegmentationOptions.erosion_px");
    flags.AddString("dump-segmentation", &dump_segmentation_,
                    "write the segmentation used (after border pixels are assigned) as a label "
                    "PNG, one colour per region: edit it and pass it back as --segmentation");
    flags.AddDouble("leaves-per-region", &options_.search.leaves_per_region,
                    "stop the search after this many complete decompositions per region",
                    Bounds::OpenClosed(0, 1000), "SearchOptions.leaves_per_region");
  }

  Status CheckOptions() const override {
    if (!opaque_.empty()) {
      StatusOr<std::vector<Vec2>> p = ParsePoints(opaque_);
      if (!p.ok()) return p.status();
    }
    return options_.Check();
  }

  std::vector<NamedPath> ExtraInputs() const override {
    return {{"--segmentation", segmentation_, ""}};
  }
  std::vector<NamedPath> ExtraOutputs() const override {
    return {{"--dump-segmentation", dump_segmentation_, ".png"}};
  }

  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    io::ImageLoadOptions load = ctx.load;
    load.color = io::ImageLoadOptions::Color::kBgr;
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, load);
    if (!image.ok()) return image.status();
    cv::Mat labels;
    if (!segmentation_.empty()) {
      StatusOr<io::LoadedImage> l = LoadJobImage(segmentation_, load);
      if (!l.ok()) return l.status();
      labels = l->pixels;
    }
    cl::ClipartOptions options = options_;
    options.search.use_xjunctions = !no_xjunctions_;
    JobMonitor* monitor = ctx.monitor;
    options.search.should_stop = [monitor] { return monitor->Expired(); };
    options.seed = ctx.seed ^ ctx.image_id;
    if (!opaque_.empty()) options.opaque_points = *ParsePoints(opaque_);
    OpenMpExecutor executor(ctx.num_threads);
    ctx.progress->Update("clipart: " + ctx.input);
    StatusOr<cl::ClipartResult> result =
        cl::VectorizeClipart(image->pixels, labels, options, executor);
    if (!result.ok()) return result.status();
    ctx.monitor->set_trace_x("leaves");
    for (const auto& [leaves, energy] : result->trace) ctx.monitor->AddPoint(leaves, energy);

    if (!dump_segmentation_.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WritePng(dump_segmentation_, LabelColors(result->labels)));
    }
    std::vector<Layer> shapes;
    nlohmann::json layers = nlohmann::json::array();
    int transparent = 0, gradients = 0;
    for (const cl::ClipartLayer& l : result->layers) {
      shapes.push_back(l.shape);
      transparent += !l.opaque;
      const LinearGradient& g = l.shape.fill;
      const bool gradient = (g.p1 - g.p0).norm() > 0 &&
                            (std::abs(g.from.r - g.to.r) + std::abs(g.from.g - g.to.g) +
                             std::abs(g.from.b - g.to.b) + std::abs(g.from.a - g.to.a)) > 1.0 / 255;
      gradients += gradient;
      layers.push_back({{"opaque", l.opaque},
                        {"min_opacity", l.min_opacity},
                        {"max_opacity", l.max_opacity},
                        {"regions", l.regions},
                        {"area_px", l.area_px},
                        {"subpaths", l.shape.outline.size()},
                        {"gradient", {{"x1", g.p0.x()}, {"y1", g.p0.y()}, {"x2", g.p1.x()},
                                      {"y2", g.p1.y()}, {"from", ColorJson(g.from)},
                                      {"to", ColorJson(g.to)}}}});
    }
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WriteSvg(
          ctx.output, io::FilledLayers(result->width, result->height, shapes, "layer-")));
    }
    const std::string brief =
        ctx.input + ": " + std::to_string(shapes.size()) + " layers (" +
        std::to_string(transparent) + " semi-transparent) from " +
        std::to_string(result->regions) + " regions, " + std::to_string(result->xjunctions) +
        " X-junctions, " + std::to_string(result->nodes) + " nodes";
    nlohmann::json out{
        {"brief", brief},
        {"layers", layers},
        {"num_layers", shapes.size()},
        {"semi_transparent_layers", transparent},
        {"gradients", gradients},
        {"energy", {{"total", result->energy.total},
                    {"fidelity", result->energy.fidelity},
                    {"simplicity", result->energy.simplicity},
                    {"lambda", options.search.lambda},
                    {"beta", options.search.beta}}},
        {"search", {{"regions", result->regions},
                    {"xjunctions", result->xjunctions},
                    {"roots", result->roots},
                    {"nodes", result->nodes},
                    {"leaves", result->leaves},
                    {"expansions", result->expansions}}},
        {"run", RunReport(result->summary)},
        {"timings_s", {{"segment", result->segment_seconds},
                       {"search", result->search_seconds},
                       {"search_tree", result->tree_seconds},
                       {"search_merge", result->merge_seconds},
                       {"search_refit", result->refit_seconds},
                       {"finalize", result->finalize_seconds}}}};
    // The layers as the model rasterized them (before tracing) against the
    // input: what the search optimized, in the figure users compare.
    if (result->render.size() == image->pixels.size() &&
        result->render.type() == image->pixels.type()) {
      out["ssim"] = io::Ssim(image->pixels, result->render);
    }
    return out;
  }

 private:
  cl::ClipartOptions options_;
  bool no_xjunctions_ = false;
  std::string opaque_;
  std::string segmentation_;
  std::string dump_segmentation_;
};

}  // namespace

std::unique_ptr<Command> MakeClipartCommand() { return std::make_unique<ClipartCommand>(); }

}  // namespace parsimony::scheduler
