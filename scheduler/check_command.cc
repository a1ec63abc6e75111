// `parsimony check`: loads an image exactly as every model will (limits,
// alpha over white, 16-bit to 8-bit) and reports what it found; with -o it
// writes that normalized image as PNG. The first thing to run on an archive:
// a batch of `check` lists every file a model would refuse, and why.
#include "scheduler/check_command.h"

#include "io/image.h"

namespace parsimony::scheduler {
namespace {

class CheckCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddString("color", &color_,
                    "channels of the normalized image: keep, gray or bgr");
  }

  Status CheckOptions() const override {
    if (color_ != "keep" && color_ != "gray" && color_ != "bgr") {
      return InvalidArgument("option --color expects keep, gray or bgr, got '" +
                             color_ + "'");
    }
    return Status::Ok();
  }

  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    io::ImageLoadOptions load = ctx.load;
    load.color = color_ == "gray"  ? io::ImageLoadOptions::Color::kGray
                 : color_ == "bgr" ? io::ImageLoadOptions::Color::kBgr
                                   : io::ImageLoadOptions::Color::kKeep;
    ctx.progress->Update("check: " + ctx.input);
    StatusOr<io::LoadedImage> image = LoadJobImage(ctx.input, load);
    if (!image.ok()) return image.status();
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WritePng(ctx.output, image->pixels));
    }
    const std::string brief =
        ctx.input + ": " + image->format + " " + std::to_string(image->width) +
        "x" + std::to_string(image->height) + ", " +
        std::to_string(image->channels) + " channel(s), " +
        std::to_string(image->bit_depth) + "-bit";
    return nlohmann::json{{"brief", brief},
                          {"format", image->format},
                          {"width", image->width},
                          {"height", image->height},
                          {"channels", image->channels},
                          {"bit_depth", image->bit_depth},
                          {"output_channels", image->pixels.channels()}};
  }

 private:
  std::string color_ = "keep";
};

}  // namespace

std::unique_ptr<Command> MakeCheckCommand() {
  return std::make_unique<CheckCommand>();
}

}  // namespace parsimony::scheduler
