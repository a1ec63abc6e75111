#include "tests/support/photos.h"

#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::testing {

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

}  // namespace parsimony::testing
