#include "io/image_metrics.h"

#include <cmath>
#include <limits>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

namespace parsimony::io {

namespace {

double SsimOneChannel(const cv::Mat& a, const cv::Mat& b) {
  const double c1 = (0.01 * 255) * (0.01 * 255);
  const double c2 = (0.03 * 255) * (0.03 * 255);
  cv::Mat x, y;
  a.convertTo(x, CV_64F);
  b.convertTo(y, CV_64F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5);
    return out;
  };
  const cv::Mat mx = blur(x), my = blur(y);
  const cv::Mat sxx = blur(x.mul(x)) - mx.mul(mx);
  const cv::Mat syy = blur(y.mul(y)) - my.mul(my);
  const cv::Mat sxy = blur(x.mul(y)) - mx.mul(my);
  cv::Mat num = (2 * mx.mul(my) + c1).mul(2 * sxy + c2);
  cv::Mat den = (mx.mul(mx) + my.mul(my) + c1).mul(sxx + syy + c2);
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

double Psnr(const cv::Mat& a, const cv::Mat& b) {
  CHECK_EQ(a.size(), b.size());
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) /
                     (static_cast<double>(a.total()) * a.channels());
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace parsimony::io
