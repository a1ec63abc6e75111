// Image comparison used by tests to judge renders and reconstructions.
#ifndef PARSIMONY_TESTS_SUPPORT_METRICS_H_
#define PARSIMONY_TESTS_SUPPORT_METRICS_H_

#include <opencv2/core.hpp>

namespace parsimony::testing {

// Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 = 0.01,
// K2 = 0.03, L = 255) of two 8-bit images of equal size; colour images are
// averaged over channels.
double Ssim(const cv::Mat& a, const cv::Mat& b);

// PSNR in dB of two 8-bit images of equal size (infinity when identical).
double Psnr(const cv::Mat& a, const cv::Mat& b);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_METRICS_H_
