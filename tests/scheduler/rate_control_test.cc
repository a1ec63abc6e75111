// `parsimony dpp compress --bytes N` as a user runs it: the file lands in
// [0.9 N, N] and quality grows with N, on generated 512 x 512 images of two
// kinds (a textured, photo-like one and a clipart that needs few bytes).
#include <sys/stat.h>

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/metrics.h"

namespace parsimony::scheduler {
namespace {

// Smooth noise at two scales, a lit gradient, discs with soft and hard
// edges: detail everywhere, so every byte can buy quality.
cv::Mat PhotoLike(int size, uint64_t seed) {
  Rng rng(seed);
  cv::Mat coarse(size / 32, size / 32, CV_32FC3), fine(size / 4, size / 4, CV_32FC3);
  for (cv::Mat* m : {&coarse, &fine}) {
    for (int y = 0; y < m->rows; ++y) {
      for (int x = 0; x < m->cols; ++x) {
        m->at<cv::Vec3f>(y, x) = cv::Vec3f(rng.Uniform(), rng.Uniform(), rng.Uniform());
      }
    }
  }
  cv::resize(coarse, coarse, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
  cv::resize(fine, fine, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
  cv::Mat img = 0.6 * coarse + 0.25 * fine;
  for (int i = 0; i < 6; ++i) {
    const cv::Point c(rng.Uniform(0.1, 0.9) * size, rng.Uniform(0.1, 0.9) * size);
    const cv::Scalar color(rng.Uniform(), rng.Uniform(), rng.Uniform());
    cv::circle(img, c, static_cast<int>(rng.Uniform(0.03, 0.12) * size), color, -1,
               i % 2 ? cv::LINE_AA : cv::LINE_8);
  }
  cv::Mat out;
  img.convertTo(out, CV_8UC3, 255);
  return out;
}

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

Coded Compress(const io::TempDir& dir, const std::string& image, const std::string& budget) {
  const std::string dpp = dir.File("out_" + budget + ".dpp");
  const std::string png = dir.File("out_" + budget + ".png");
  Coded r;
  const Outcome c = RunParsimony("dpp compress " + image + " -o " + dpp + " --bytes " + budget +
                                 " --threads 1 --quiet");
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
  cv::imwrite(image, PhotoLike(512, 3));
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

}  // namespace
}  // namespace parsimony::scheduler
