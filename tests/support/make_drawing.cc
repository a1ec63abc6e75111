// Writes one generated line drawing (and optionally its true curves as SVG),
// for benchmarks and by-hand checks:
//   parsimony_make_drawing OUT.png [--size N] [--height N] [--curves N] [--thickness PX]
//                          [--thickness-end PX] [--pressure P]
//                          [--strokes N] [--seed S] [--truth TRUTH.svg]
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "tests/support/drawings.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s OUT.png [--size N] [--height N] [--curves N] [--thickness PX] [--thickness-end PX] "
                 "[--pressure P] [--strokes N] [--length PX] "
                 "[--seed S] [--truth TRUTH.svg] [--pbm OUT.pbm]\n",
                 argv[0]);
    return 2;
  }
  parsimony::testing::DrawingOptions o;
  std::string truth, pbm;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const char* v = argv[i + 1];
    if (flag == "--size") {
      o.width = o.height = std::atoi(v);
    } else if (flag == "--height") {
      o.height = std::atoi(v);
    } else if (flag == "--curves") {
      o.num_curves = std::atoi(v);
    } else if (flag == "--thickness") {
      o.thickness = std::atof(v);
    } else if (flag == "--thickness-end") {
      o.thickness_end = std::atof(v);
    } else if (flag == "--pressure") {
      o.pressure = std::atof(v);
    } else if (flag == "--strokes") {
      o.strokes_per_curve = std::atoi(v);
    } else if (flag == "--pieces") {
      o.max_pieces = std::atoi(v);
    } else if (flag == "--separation") {
      o.separation_px = std::atof(v);
    } else if (flag == "--jitter") {
      o.stroke_jitter = std::atof(v);
    } else if (flag == "--length") {
      o.max_length_px = std::atof(v);
    } else if (flag == "--seed") {
      o.seed = std::strtoull(v, nullptr, 10);
    } else if (flag == "--truth") {
      truth = v;
    } else if (flag == "--pbm") {
      pbm = v;
    } else {
      std::fprintf(stderr, "unknown option %s\n", flag.c_str());
      return 2;
    }
  }
  const auto d = parsimony::testing::GenerateDrawing(o);
  if (!cv::imwrite(argv[1], d.image)) {
    std::fprintf(stderr, "cannot write %s\n", argv[1]);
    return 1;
  }
  if (!pbm.empty()) {
    // Binary PBM (P4) at a 50 % threshold, what potrace reads.
    std::ofstream out(pbm, std::ios::binary);
    out << "P4\n" << d.image.cols << " " << d.image.rows << "\n";
    for (int y = 0; y < d.image.rows; ++y) {
      std::string bits((d.image.cols + 7) / 8, '\0');
      for (int x = 0; x < d.image.cols; ++x) {
        if (d.image.at<uint8_t>(y, x) < 128) bits[x >> 3] |= static_cast<char>(0x80 >> (x & 7));
      }
      out << bits;
    }
  }
  if (!truth.empty()) {
    std::ofstream out(truth);
    out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << o.width << "\" height=\""
        << o.height << "\">\n";
    for (const auto& c : d.curves) {
      const auto& p = c.control_points();
      out << "<path fill=\"none\" stroke=\"black\" d=\"M " << p[0].x() << " " << p[0].y()
          << " C " << p[1].x() << " " << p[1].y() << " " << p[2].x() << " " << p[2].y() << " "
          << p[3].x() << " " << p[3].y() << "\"/>\n";
    }
    out << "</svg>\n";
  }
  std::printf("%s: %d curves (%zu pieces), %zu junctions\n", argv[1], d.num_chains,
              d.curves.size(), d.junctions.size());
  for (const auto& j : d.junctions) {
    std::printf("junction %c %.1f %.1f\n", j.type, j.position.x(), j.position.y());
  }
  return 0;
}
