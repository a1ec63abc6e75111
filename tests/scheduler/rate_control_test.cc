// `parsimony dpp compress --bytes N` as a user runs it: the file lands in
// [0.9 N, N] and quality grows with N, on generated 512 x 512 images of two
// kinds (a textured, photo-like one and a clipart that needs few bytes).
#include <sys/stat.h>

#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"
#include "tests/support/photos.h"

namespace parsimony::scheduler {
namespace {

cv::Mat Clipart(int size) {
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(240, 230, 220));
  cv::circle(img, {size / 3, size / 3}, size / 5, cv::Scalar(40, 90, 200), -1, cv::LINE_AA);
  cv::rectangle(img, {size / 2, size / 2}, {size * 7 / 8, size * 7 / 8}, cv::Scalar(30, 160, 60),
                -1);
  return img;
}

struct Coded {
  long bytes = 0;
  double ssim = 0;
  std::string err;
};

Coded Compress(const io::TempDir& dir, const std::string& image, const std::string& budget,
               const std::string& extra = "") {
  std::string tag = budget + extra;
  for (char& c : tag) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  const std::string dpp = dir.File("out_" + tag + ".dpp");
  const std::string png = dir.File("out_" + tag + ".png");
  Coded r;
  const Outcome c = RunParsimony("dpp compress " + image + " -o " + dpp + " --bytes " + budget +
                                 " --threads 1 --quiet " + extra);
  EXPECT_EQ(c.code, 0) << c.err;
  r.err = c.err;
  struct stat st;
  if (::stat(dpp.c_str(), &st) == 0) r.bytes = st.st_size;
  const Outcome d = RunParsimony("dpp decompress " + dpp + " -o " + png + " --quiet");
  EXPECT_EQ(d.code, 0) << d.err;
  r.ssim = testing::Ssim(cv::imread(image), cv::imread(png));
  return r;
}

TEST(RateControlTest, FileLandsInTheWindowAndQualityGrowsWithTheBudget) {
  io::TempDir dir;
  const std::string image = dir.File("photo.png");
  cv::imwrite(image, testing::PhotoLike(512, 3));
  double previous = 0;
  for (const auto& [text, n] : std::vector<std::pair<std::string, long>>{
           {"300", 300}, {"1K", 1024}, {"4K", 4096}, {"16K", 16384}}) {
    const Coded r = Compress(dir, image, text);
    std::printf("--bytes %s: %ld bytes, SSIM %.4f\n", text.c_str(), r.bytes, r.ssim);
    EXPECT_LE(r.bytes, n);
    EXPECT_GE(r.bytes, static_cast<long>(std::ceil(0.9 * n)));
    EXPECT_GT(r.ssim, previous) << text;
    EXPECT_EQ(r.err, "");
    previous = r.ssim;
  }
}

// An image that two shapes describe: past what it needs, more bytes buy
// nothing, and the command says so instead of padding the file.
TEST(RateControlTest, ASimpleImageSaysWhenItNeedsNoMore) {
  io::TempDir dir;
  const std::string image = dir.File("clipart.png");
  cv::imwrite(image, Clipart(512));
  const Coded r = Compress(dir, image, "16K");
  std::printf("--bytes 16K on clipart: %ld bytes, SSIM %.4f\n", r.bytes, r.ssim);
  EXPECT_LE(r.bytes, 16384);
  EXPECT_GE(r.ssim, 0.98);
  if (r.bytes < 0.9 * 16384) {
    EXPECT_NE(r.err.find("no further point lowers the error"), std::string::npos) << r.err;
    EXPECT_EQ(Lines(r.err), 1);
  }
}

bool HasResidualLayer(const std::string& dpp) {
  const std::string bytes = ReadAll(dpp);
  return bytes.size() > 4 && bytes[4] == 3;  // format version 3 (io/dpp_format.h)
}

// A photograph's texture (here generated: gratings and fine noise on
// surfaces) goes into a residual layer of DCT blocks where that scores
// better than more points; a clipart keeps points only, and then the
// file is the one --point-share 1 writes, byte for byte.
TEST(RateControlTest, TextureTakesAResidualLayerWherePointsCannotHoldIt) {
  io::TempDir dir;
  const std::string photo = dir.File("photo.png");
  cv::imwrite(photo, testing::TexturedScene(512, 384, 5));
  const Coded mixed = Compress(dir, photo, "8K");
  const Coded points = Compress(dir, photo, "8K", "--point-share 1");
  std::printf("photo at 8K: SSIM %.4f with the layer chosen, %.4f points only\n", mixed.ssim,
              points.ssim);
  EXPECT_TRUE(HasResidualLayer(dir.File("out_8K.dpp")));
  EXPECT_FALSE(HasResidualLayer(dir.File("out_8K__point_share_1.dpp")));
  EXPECT_GE(mixed.ssim, points.ssim + 0.02);
  EXPECT_LE(mixed.bytes, 8192);
  EXPECT_GE(mixed.bytes, static_cast<long>(std::ceil(0.9 * 8192)));

  // The decoder renders the layer at any scale.
  const std::string half = dir.File("half.png");
  const Outcome d =
      RunParsimony("dpp decompress " + dir.File("out_8K.dpp") + " -o " + half + " --scale 0.5");
  ASSERT_EQ(d.code, 0) << d.err;
  const cv::Mat small = cv::imread(half);
  EXPECT_EQ(small.size(), cv::Size(256, 192));
  cv::Mat reference;
  cv::resize(cv::imread(photo), reference, small.size(), 0, 0, cv::INTER_AREA);
  EXPECT_GE(testing::Ssim(reference, small), mixed.ssim - 0.05);
  // An SVG cannot hold the layer, and the user is told so.
  const Outcome svg = RunParsimony("dpp decompress " + dir.File("out_8K.dpp") + " --svg " +
                                   dir.File("mesh.svg") + " --quiet");
  EXPECT_EQ(svg.code, 0) << svg.err;
  EXPECT_NE(svg.err.find("not the file's residual layer"), std::string::npos) << svg.err;
  EXPECT_EQ(Lines(svg.err), 1);

  testing::ClipartSpec spec;
  spec.size_px = 384;
  const std::string clipart = dir.File("clipart.png");
  cv::imwrite(clipart, testing::MakeClipart(spec, 4).image);
  const Coded chosen = Compress(dir, clipart, "4K");
  const std::string chosen_bytes = ReadAll(dir.File("out_4K.dpp"));
  Compress(dir, clipart, "4K", "--point-share 1");
  EXPECT_EQ(chosen_bytes, ReadAll(dir.File("out_4K__point_share_1.dpp")));
  EXPECT_GE(chosen.ssim, 0.95);

  // Black on white stored in colour: gray points, compared in colour (they
  // once rendered blue in the choice, which then took a layer: SSIM 0.88
  // on a gray emoji that points alone code at 0.96).
  cv::Mat ink(384, 384, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::circle(ink, {150, 170}, 90, cv::Scalar(20, 20, 20), 9, cv::LINE_AA);
  cv::line(ink, {40, 330}, {350, 60}, cv::Scalar(60, 60, 60), 5, cv::LINE_AA);
  cv::rectangle(ink, {230, 230}, {340, 340}, cv::Scalar(120, 120, 120), -1);
  const std::string drawing = dir.File("ink.png");
  cv::imwrite(drawing, ink);
  const Coded gray_chosen = Compress(dir, drawing, "2K");
  const Coded gray_points = Compress(dir, drawing, "2K", "--point-share 1");
  std::printf("gray content at 2K: SSIM %.4f chosen, %.4f points only\n", gray_chosen.ssim,
              gray_points.ssim);
  EXPECT_GE(gray_chosen.ssim, gray_points.ssim - 0.005);
  EXPECT_GE(gray_chosen.ssim, 0.9);
}

// The colour step a sized file chooses for itself does at least as well as
// any a user could pick: at 1 KB a coarse step buys points, at 8 KB a fine
// one keeps colours; no one step is best for both (docs/BENCHMARKS.md).
TEST(RateControlTest, TheChosenColourStepIsAsGoodAsAnyFixedOne) {
  io::TempDir dir;
  for (const uint64_t seed : {3, 8}) {
    testing::ClipartSpec spec;
    spec.size_px = 384;
    spec.opaque_shapes = 4;
    spec.transparent_shapes = 2;
    const std::string image = dir.File("clipart" + std::to_string(seed) + ".png");
    cv::imwrite(image, testing::MakeClipart(spec, seed).image);
    for (const std::string budget : {"1K", "6K"}) {
      const Coded chosen = Compress(dir, image, budget);
      double best_fixed = 0;
      int best_step = 0;
      for (const int step : {2, 8, 16, 32}) {
        const Coded fixed =
            Compress(dir, image, budget, "--colour-step " + std::to_string(step));
        if (fixed.ssim > best_fixed) {
          best_fixed = fixed.ssim;
          best_step = step;
        }
      }
      std::printf("seed %llu at %s: chosen step SSIM %.4f, best fixed (%d) %.4f\n",
                  static_cast<unsigned long long>(seed), budget.c_str(), chosen.ssim, best_step,
                  best_fixed);
      EXPECT_GE(chosen.ssim, best_fixed - 0.002) << "seed " << seed << " at " << budget;
    }
  }
}

}  // namespace
}  // namespace parsimony::scheduler
