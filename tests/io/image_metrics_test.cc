// SsimReference, the encoder's repeated SSIM, against io::Ssim, the one the
// reports give: an encoder that chose by a different measure from the one it
// reports would choose wrong.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "io/image_metrics.h"

namespace parsimony::io {
namespace {

cv::Mat Noisy(const cv::Mat& base, double sigma, uint64_t seed) {
  cv::Mat noise(base.size(), CV_32FC(base.channels()));
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
  cv::Mat f;
  base.convertTo(f, CV_32F);
  cv::Mat out;
  cv::Mat(f + noise).convertTo(out, base.type());
  return out;
}

TEST(ImageMetricsTest, SsimReferenceAgreesWithSsim) {
  for (const int type : {CV_8UC1, CV_8UC3}) {
    cv::Mat base(97, 131, type, cv::Scalar::all(200));
    cv::circle(base, {60, 50}, 30, cv::Scalar(20, 120, 240), -1, cv::LINE_AA);
    cv::line(base, {0, 90}, {130, 10}, cv::Scalar(90, 30, 10), 3, cv::LINE_AA);
    const cv::Mat reference = Noisy(base, 6, 1);
    const SsimReference ssim_of(reference);
    for (const double sigma : {0.0, 3.0, 25.0}) {
      const cv::Mat other = Noisy(base, sigma, 2);
      const double want = Ssim(reference, other);
      EXPECT_NEAR(ssim_of.Score(other), want, 5e-6) << "sigma " << sigma;
      EXPECT_LT(want, 0.999) << "the images must differ for the comparison to mean anything";
    }
    EXPECT_NEAR(ssim_of.Score(reference), 1.0, 1e-6);
  }
}

}  // namespace
}  // namespace parsimony::io
