// Writes one generated test scene with exact truth, for benchmarks, examples
// and by-hand checks:
//   parsimony_make_network vessels|tiles OUT.png [--seed S]
//   parsimony_make_network contour OUT.png SCRIBBLES.png [MASK.png] [--seed S]
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "tests/support/networks.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: %s vessels|tiles OUT.png [--seed S]\n"
                 "       %s contour OUT.png SCRIBBLES.png [MASK.png] [--seed S]\n",
                 argv[0], argv[0]);
    return 2;
  }
  const std::string kind = argv[1];
  uint64_t seed = 1;
  std::vector<std::string> paths;
  for (int i = 2; i < argc; ++i) {
    if (std::string(argv[i]) == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      paths.push_back(argv[i]);
    }
  }
  namespace t = parsimony::testing;
  bool ok = true;
  if (kind == "vessels") {
    t::VesselTreeOptions o;
    o.seed = seed;
    ok = cv::imwrite(paths.at(0), t::GenerateVesselTree(o).image);
  } else if (kind == "tiles") {
    t::TileGridOptions o;
    o.seed = seed;
    ok = cv::imwrite(paths.at(0), t::GenerateTileGrid(o).image);
  } else if (kind == "contour" && paths.size() >= 2) {
    t::ContourSceneOptions o;
    o.seed = seed;
    const t::ContourScene s = t::GenerateContourScene(o);
    ok = cv::imwrite(paths[0], s.image) && cv::imwrite(paths[1], s.scribbles) &&
         (paths.size() < 3 || cv::imwrite(paths[2], s.mask));
  } else {
    std::fprintf(stderr, "unknown scene '%s' or missing paths\n", kind.c_str());
    return 2;
  }
  if (!ok) {
    std::fprintf(stderr, "could not write the images\n");
    return 1;
  }
  return 0;
}
