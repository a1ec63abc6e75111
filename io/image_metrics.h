// Image comparison: how close a result's render is to its input, for reports
// (and for the tests that judge renders and reconstructions).
#ifndef PARSIMONY_IO_IMAGE_METRICS_H_
#define PARSIMONY_IO_IMAGE_METRICS_H_

#include <opencv2/core.hpp>

namespace parsimony::io {

// Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 = 0.01,
// K2 = 0.03, L = 255) of two 8-bit images of equal size; colour images are
// averaged over channels.
double Ssim(const cv::Mat& a, const cv::Mat& b);

// Ssim against one reference, many times (an encoder trying candidates):
// the reference's means and variances are kept, and the arithmetic is in
// single precision, so a score costs about a third of Ssim's and agrees
// with it to a few 1e-6.
class SsimReference {
 public:
  explicit SsimReference(const cv::Mat& reference);
  // Ssim(reference, image); `image` of the reference's size and type.
  double Score(const cv::Mat& image) const;

 private:
  cv::Mat x_, mx_, sxx_;  // CV_32F, the reference's channels
};

// PSNR in dB of two 8-bit images of equal size (infinity when identical).
double Psnr(const cv::Mat& a, const cv::Mat& b);

}  // namespace parsimony::io

#endif  // PARSIMONY_IO_IMAGE_METRICS_H_
