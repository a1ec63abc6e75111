// `parsimony dpp contour in.png --scribbles s.png -o out.svg`: the outline
// of the object the blue strokes of s.png mark, against the background its
// red strokes mark, as closed polygons (models/dpp/contour.h, thesis 6.3.3).
#include "scheduler/dpp_contour_command.h"

#include <string>
#include <vector>

#include "io/image.h"
#include "io/svg.h"
#include "models/dpp/contour.h"
#include "scheduler/parallel.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

// The rings as one even-odd path, so that holes show as holes: filled
// translucent, so that the image shows through where the SVG is laid over
// it, and stroked 1 px.
io::SvgDocument ContourSvg(int width, int height, const std::vector<Polyline>& rings) {
  io::SvgDocument doc;
  doc.width_px = width;
  doc.height_px = height;
  io::SvgPath path;
  path.id = "object";
  path.polylines = rings;
  path.fill = Rgba{0.0, 0.45, 1.0, 0.35};
  path.fill_rule = io::SvgFillRule::kEvenOdd;
  io::SvgStroke stroke;
  stroke.paint = Rgba{0.0, 0.2, 0.8, 1.0};
  stroke.width_px = 1.0;
  stroke.join = io::SvgLineJoin::kRound;
  path.stroke = stroke;
  doc.elements.push_back(std::move(path));
  return doc;
}

class DppContourCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddString("scribbles", &scribbles_,
                    "required: strokes on a copy of INPUT (same size), pure blue (RGB 0,0,255) "
                    "on the object and pure red (RGB 255,0,0) on the background, +-60 per "
                    "channel; other pixels are ignored (in a batch every job reads this file)");
    flags.AddDouble("alpha", &options_.model.alpha,
                    "simplicity against fidelity: higher gives fewer polygon vertices",
                    Bounds::Open(0, 1), "ContourOptions.alpha");
    flags.AddInt("proposals", &options_.anneal.proposals, "proposals of the annealing",
                 Bounds::Closed(1000, 1e10), "AnnealOptions.proposals");
    flags.AddInt("chains", &options_.anneal.num_chains, "parallel tempering replicas",
                 Bounds::Closed(1, 256), "AnnealOptions.num_chains");
    flags.AddDouble("min-edge", &options_.model.length_b_fraction,
                    "edges shorter than about half this fraction of the image diagonal pay the "
                    "short-edge prior: lower keeps smaller details (thin parts, small objects)",
                    Bounds::Open(0, 1), "ContourOptions.length_b_fraction");
    flags.AddBool("anywhere", &options_.model.scribbles.anywhere,
                  "the object may be anywhere its colours are, also where no blue stroke "
                  "reaches (the thesis); by default only what the blue strokes touch");
    flags.AddInt("refine-band", &options_.model.refine.band_px,
                 "the outline is refined by a graph cut (GrabCut) over the pixels within this "
                 "many px of it, to follow the image's edges; 0 keeps the Delaunay polygon",
                 Bounds::Closed(0, 1000), "RefineOptions.band_px");
    flags.AddString("color-model", &color_model_,
                    "mixture (a Gaussian mixture per scribble colour class) or nearest (the "
                    "thesis: nearest scribbled colour after an 11 px mean filter)");
  }

  Status CheckOptions() const override {
    if (color_model_ != "mixture" && color_model_ != "nearest") {
      return InvalidArgument("option --color-model expects mixture or nearest, got '" +
                             color_model_ + "'");
    }
    if (scribbles_.empty()) {
      return InvalidArgument(
          "--scribbles PATH is required: an image the size of the input with blue "
          "(object) and red (background) strokes");
    }
    return options_.Check();
  }

  std::vector<NamedPath> ExtraInputs() const override {
    return {{"--scribbles", scribbles_, ""}};
  }

  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, ctx.load);
    if (!image.ok()) return image.status();
    io::ImageLoadOptions load = ctx.load;
    load.color = io::ImageLoadOptions::Color::kBgr;
    StatusOr<io::LoadedImage> scribbles = LoadJobImage(scribbles_, load);
    if (!scribbles.ok()) return scribbles.status();

    dpp::ContourRunOptions o = options_;
    o.model.scribbles.color_model = color_model_ == "nearest"
                                        ? dpp::ScribbleOptions::ColorModel::kNearest
                                        : dpp::ScribbleOptions::ColorModel::kMixture;
    o.anneal.seed = ctx.seed;
    o.anneal.image_id = ctx.image_id;
    OpenMpExecutor executor(ctx.num_threads);
    RunSummary summary;
    TemperingCallback callback = ctx.monitor->Callback("dpp contour: " + ctx.input);
    StatusOr<dpp::ContourResult> result =
        dpp::ExtractContour(image->pixels, scribbles->pixels, o, executor, callback, &summary);
    if (!result.ok()) {
      // The model's messages about the scribbles cannot name their file.
      const std::string& m = result.status().message();
      if (m.find("scribbles") == std::string::npos) return result.status();
      return Status(result.status().code(), scribbles_ + ": " + m);
    }
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(
          io::WriteSvg(ctx.output, ContourSvg(image->width, image->height, result->rings)));
    }
    const int object_pixels = cv::countNonZero(result->mask);
    return nlohmann::json{
        {"brief", ctx.input + ": " + std::to_string(result->rings.size()) +
                      (result->rings.size() == 1 ? " polygon, " : " polygons, ") +
                      std::to_string(result->num_vertices) + " vertices, " +
                      std::to_string(result->num_points) + " points"},
        {"polygons", result->rings.size()},
        {"vertices", result->num_vertices},
        {"points", result->num_points},
        {"object_triangles", result->num_object_faces},
        {"object_pixels", object_pixels},
        {"alpha", o.model.alpha},
        {"energy", result->energy},
        {"run", RunReport(summary)}};
  }

 private:
  dpp::ContourRunOptions options_;
  std::string color_model_ = "mixture";
  std::string scribbles_;
};

}  // namespace

std::unique_ptr<Command> MakeDppContourCommand() { return std::make_unique<DppContourCommand>(); }

}  // namespace parsimony::scheduler
