// The table of job commands: the one place that wires models to names.
#include <cstdio>

#include "scheduler/check_command.h"
#include "scheduler/clipart_command.h"
#include "scheduler/command.h"
#include "scheduler/dpp_command.h"
#include "scheduler/dpp_contour_command.h"
#include "scheduler/dpp_lines_command.h"
#include "scheduler/dpp_sketch_command.h"
#include "scheduler/sketch_command.h"

namespace parsimony::scheduler {

const std::vector<CommandInfo>& JobCommands() {
  static const std::vector<CommandInfo> kCommands = {
      {"check", "load an image as the models would and report it (-o writes it normalized)",
       ".png", MakeCheckCommand},
      {"sketch", "line drawing to few, long Bézier curves with precise junctions (thesis ch. 4)",
       ".svg", MakeSketchCommand},
      {"clipart",
       "colour image to opaque and semi-transparent linear-gradient layers (thesis ch. 5)",
       ".svg", MakeClipartCommand},
      {"dpp compress", "image to colored Delaunay points, a .dpp file (thesis 6.3.4)", ".dpp",
       MakeDppCompressCommand},
      {"dpp lines", "line network (vessels, roads, grout) as SVG polylines (thesis 6.3.1)", ".svg",
       MakeDppLinesCommand},
      {"dpp contour", "object outline as closed polygons from blue/red scribbles (thesis 6.3.3)",
       ".svg", MakeDppContourCommand},
      {"dpp sketch", "line drawing to cubic curves by Delaunay point process (thesis 6.3.2)",
       ".svg", MakeDppSketchCommand},
      {"dpp decompress", "a .dpp file to a PNG at any --scale (and --svg triangles)", ".png",
       MakeDppDecompressCommand,
       {".dpp"}},
  };
  return kCommands;
}

StatusOr<io::LoadedImage> LoadJobImage(const std::string& path, const io::ImageLoadOptions& load) {
  StatusOr<io::LoadedImage> image = io::LoadImage(path, load);
  if (image.ok()) {
    for (const std::string& w : image->warnings) {
      std::fprintf(stderr, "parsimony: warning: %s\n", w.c_str());
    }
  }
  return image;
}

const CommandInfo* FindJobCommand(const std::string& name) {
  for (const CommandInfo& c : JobCommands()) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

}  // namespace parsimony::scheduler
