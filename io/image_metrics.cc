#include "io/image_metrics.h"

#include <cmath>
#include <limits>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

namespace parsimony::io {

namespace {

// SSIM's window (Wang et al. 2004: Gaussian, σ 1.5, 11 × 11) and
// stabilizing constants for 8-bit values.
constexpr double kSsimC1 = (0.01 * 255) * (0.01 * 255);
constexpr double kSsimC2 = (0.03 * 255) * (0.03 * 255);

cv::Mat SsimBlur(const cv::Mat& m) {
  cv::Mat out;
  cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5);
  return out;
}

double SsimOneChannel(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat x, y;
  a.convertTo(x, CV_64F);
  b.convertTo(y, CV_64F);
  const cv::Mat mx = SsimBlur(x), my = SsimBlur(y);
  const cv::Mat sxx = SsimBlur(x.mul(x)) - mx.mul(mx);
  const cv::Mat syy = SsimBlur(y.mul(y)) - my.mul(my);
  const cv::Mat sxy = SsimBlur(x.mul(y)) - mx.mul(my);
  cv::Mat num = (2 * mx.mul(my) + kSsimC1).mul(2 * sxy + kSsimC2);
  cv::Mat den = (mx.mul(mx) + my.mul(my) + kSsimC1).mul(sxx + syy + kSsimC2);
  cv::Mat map;
  cv::divide(num, den, map);
  return cv::mean(map)[0];
}

}  // namespace

double Ssim(const cv::Mat& a, const cv::Mat& b) {
  CHECK_EQ(a.size(), b.size());
  CHECK_EQ(a.type(), b.type());
  // Per channel: OpenCV's Mat + scalar adds to the first channel only.
  std::vector<cv::Mat> ca, cb;
  cv::split(a, ca);
  cv::split(b, cb);
  double sum = 0;
  for (size_t c = 0; c < ca.size(); ++c) sum += SsimOneChannel(ca[c], cb[c]);
  return sum / ca.size();
}

// Single precision loses the variances to cancellation (E[x²] − μ², about
// 6·10⁴ each at 8 bits) unless the values are centred first.
constexpr double kSsimCentre = 128;

SsimReference::SsimReference(const cv::Mat& reference) {
  reference.convertTo(x_, CV_32F, 1.0, -kSsimCentre);
  mx_ = SsimBlur(x_);
  sxx_ = SsimBlur(x_.mul(x_)) - mx_.mul(mx_);
}

double SsimReference::Score(const cv::Mat& image) const {
  CHECK_EQ(image.size(), x_.size());
  CHECK_EQ(image.channels(), x_.channels());
  const cv::Scalar c1 = cv::Scalar::all(kSsimC1), c2 = cv::Scalar::all(kSsimC2);
  cv::Mat y;
  image.convertTo(y, CV_32F, 1.0, -kSsimCentre);
  const cv::Mat my = SsimBlur(y);
  const cv::Mat syy = SsimBlur(y.mul(y)) - my.mul(my);
  const cv::Mat sxy = SsimBlur(x_.mul(y)) - mx_.mul(my);
  const cv::Scalar centre = cv::Scalar::all(kSsimCentre);
  const cv::Mat mx = mx_ + centre, muy = my + centre;
  cv::Mat num = (2 * mx.mul(muy) + c1).mul(2 * sxy + c2);
  cv::Mat den = (mx.mul(mx) + muy.mul(muy) + c1).mul(sxx_ + syy + c2);
  cv::Mat map;
  cv::divide(num, den, map);
  const cv::Scalar mean = cv::mean(map);
  double sum = 0;
  for (int c = 0; c < x_.channels(); ++c) sum += mean[c];
  return sum / x_.channels();
}

double Psnr(const cv::Mat& a, const cv::Mat& b) {
  CHECK_EQ(a.size(), b.size());
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) /
                     (static_cast<double>(a.total()) * a.channels());
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace parsimony::io
