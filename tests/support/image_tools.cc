// Small tools for the benchmarks (scripts/bench/compress.sh):
//   parsimony_image_tool make clipart|studio OUT.png [--size N] [--seed S]
//   parsimony_image_tool make layers OUT.png [--size N] [--seed S] [--opaque K] [--semi T]
//                                           the clipart model's generated cliparts
//                                           (tests/support/cliparts.h), K opaque shapes
//                                           and T semi-transparent ones
//   parsimony_image_tool compare A B        prints "SSIM PSNR" (A and B of one size)
//   parsimony_image_tool seams A B TILE     prints "SEAM INNER": mean SSIM of the 16 px
//                                           bands across the borders of `dpp compress
//                                           --tile TILE`'s tiles, and of bands through
//                                           the tiles' middles
//   parsimony_image_tool convert A B        re-encodes A in B's format (by extension)
//   parsimony_image_tool crop A B SIDE      B: the SIDE x SIDE square at A's centre
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>
#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"

namespace {

// Flat colour regions and linear gradients with hard edges: what the DPP
// codec's piecewise-linear model suits best.
cv::Mat Clipart(int size, uint64_t seed) {
  parsimony::Rng rng(seed);
  cv::Mat img(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(200 - 120 * y / size, 150 + 80 * x / size, 60 + 100 * y / size);
    }
  }
  for (int i = 0; i < 7; ++i) {
    const cv::Point c(rng.Uniform(0.15, 0.85) * size, rng.Uniform(0.15, 0.85) * size);
    const int r = static_cast<int>(rng.Uniform(0.06, 0.16) * size);
    const cv::Scalar color(rng.Uniform(0, 255), rng.Uniform(0, 255), rng.Uniform(0, 255));
    if (i % 2 == 0) {
      cv::circle(img, c, r, color, -1, cv::LINE_AA);
    } else {
      std::vector<cv::Point> poly;
      for (int k = 0; k < 4; ++k) {
        const double a = rng.Uniform(0, 2 * M_PI);
        poly.emplace_back(c.x + r * std::cos(a), c.y + r * std::sin(a));
      }
      cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, color, cv::LINE_AA);
    }
  }
  return img;
}

// Soft light, soft shadows, a little sensor noise: a studio shot.
cv::Mat Studio(int size, uint64_t seed) {
  parsimony::Rng rng(seed);
  cv::Mat img = Clipart(size, seed + 1);
  cv::GaussianBlur(img, img, cv::Size(0, 0), size / 60.0);
  cv::Mat f;
  img.convertTo(f, CV_32FC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double light = 0.75 + 0.25 * std::cos(3.0 * x / size) * std::cos(2.0 * y / size);
      cv::Vec3f& p = f.at<cv::Vec3f>(y, x);
      for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(p[c] * light + rng.Normal(0, 2.0));
    }
  }
  f.convertTo(img, CV_8UC3);
  return img;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string verb = argc > 1 ? argv[1] : "";
  if (verb == "make" && argc >= 4) {
    int size = 512, opaque = 2, semi = 1;
    uint64_t seed = 1;
    for (int i = 4; i + 1 < argc; i += 2) {
      const std::string flag = argv[i];
      if (flag == "--size") size = std::atoi(argv[i + 1]);
      if (flag == "--seed") seed = std::strtoull(argv[i + 1], nullptr, 10);
      if (flag == "--opaque") opaque = std::atoi(argv[i + 1]);
      if (flag == "--semi") semi = std::atoi(argv[i + 1]);
    }
    const std::string kind = argv[2];
    const cv::Mat img = kind == "studio"   ? Studio(size, seed)
                        : kind == "layers" ? parsimony::testing::MakeClipart({size, opaque, semi}, seed).image
                                           : Clipart(size, seed);
    return cv::imwrite(argv[3], img) ? 0 : 1;
  }
  if (verb == "convert" && argc == 4) {  // by extension: .ppm, .png, ...
    const cv::Mat a = cv::imread(argv[2], cv::IMREAD_COLOR);
    return !a.empty() && cv::imwrite(argv[3], a) ? 0 : 1;
  }
  if (verb == "crop" && argc == 5) {
    const cv::Mat a = cv::imread(argv[2], cv::IMREAD_COLOR);
    const int side = std::atoi(argv[4]);
    if (a.empty() || side < 1 || side > std::min(a.cols, a.rows)) {
      std::fprintf(stderr, "cannot crop %s to %s px\n", argv[2], argv[4]);
      return 1;
    }
    const cv::Rect r((a.cols - side) / 2, (a.rows - side) / 2, side, side);
    return cv::imwrite(argv[3], a(r)) ? 0 : 1;
  }
  if (verb == "compare" && argc == 4) {
    const cv::Mat a = cv::imread(argv[2], cv::IMREAD_COLOR), b = cv::imread(argv[3], cv::IMREAD_COLOR);
    if (a.empty() || b.empty() || a.size() != b.size()) {
      std::fprintf(stderr, "cannot compare %s and %s\n", argv[2], argv[3]);
      return 1;
    }
    std::printf("%.4f %.2f\n", parsimony::testing::Ssim(a, b), parsimony::testing::Psnr(a, b));
    return 0;
  }
  if (verb == "seams" && argc == 5) {
    const cv::Mat a = cv::imread(argv[2], cv::IMREAD_COLOR), b = cv::imread(argv[3], cv::IMREAD_COLOR);
    const int tile = std::atoi(argv[4]);
    if (a.empty() || b.empty() || a.size() != b.size() || tile < 64) {
      std::fprintf(stderr, "cannot compare %s and %s\n", argv[2], argv[3]);
      return 1;
    }
    // The cuts of scheduler/tiles.cc: n equal parts of each side.
    auto cuts = [](int size, int tile) {
      const int n = std::max(1, (size + tile - 1) / tile);
      std::vector<double> c;
      for (int i = 0; i <= n; ++i) c.push_back(static_cast<double>(size) * i / n);
      return c;
    };
    double seam = 0, inner = 0;
    int seams = 0, inners = 0;
    for (const bool columns : {true, false}) {
      const std::vector<double> c = cuts(columns ? a.cols : a.rows, tile);
      for (size_t i = 0; i + 1 < c.size(); ++i) {
        for (const double at : {c[i], (c[i] + c[i + 1]) / 2}) {
          const bool is_seam = at == c[i];
          if (is_seam && i == 0) continue;
          const int x = static_cast<int>(at) - 8;
          const cv::Rect r = columns ? cv::Rect(x, 0, 16, a.rows) : cv::Rect(0, x, a.cols, 16);
          const double s = parsimony::testing::Ssim(a(r), b(r));
          (is_seam ? seam : inner) += s;
          ++(is_seam ? seams : inners);
        }
      }
    }
    std::printf("%.4f %.4f\n", seams ? seam / seams : 0.0, inners ? inner / inners : 0.0);
    return 0;
  }
  std::fprintf(stderr,
               "usage: %s make clipart|studio|layers OUT.png [--size N] [--seed S] [--opaque K] [--semi T]\n"
               "       %s compare A B | seams A B TILE | convert A B | crop A B SIDE\n",
               argv[0], argv[0]);
  return 2;
}
