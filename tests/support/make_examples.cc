// Writes the bundled examples/ (generated line drawings), so that they can
// be regenerated and their provenance is code, not a download:
//   build/tests/parsimony_make_examples examples/
#include <cstdio>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "tests/support/drawings.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  using parsimony::testing::DrawingOptions;
  DrawingOptions clean;
  clean.seed = 11;
  clean.thickness = 3;
  clean.num_curves = 14;
  clean.max_pieces = 2;
  DrawingOptions thick;
  thick.seed = 12;
  thick.num_curves = 8;
  thick.thickness = 9;
  DrawingOptions sketchy;
  sketchy.seed = 13;
  sketchy.num_curves = 12;
  sketchy.strokes_per_curve = 3;
  sketchy.stroke_jitter = 1.2;
  sketchy.thickness = 1;
  const std::pair<const char*, DrawingOptions> examples[] = {
      {"clean_lines.png", clean}, {"thick_lines.png", thick}, {"sketchy_lines.png", sketchy}};
  for (const auto& [name, options] : examples) {
    const auto drawing = parsimony::testing::GenerateDrawing(options);
    if (!cv::imwrite(dir + "/" + name, drawing.image, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
      std::fprintf(stderr, "cannot write %s/%s\n", dir.c_str(), name);
      return 1;
    }
  }
  return 0;
}
