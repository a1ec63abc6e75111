#include "tests/support/photos.h"

#include <cmath>
#include <vector>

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

cv::Mat TexturedScene(int width, int height, uint64_t seed) {
  Rng rng(seed);
  cv::Mat img(height, width, CV_32FC3);
  const cv::Vec3f sky(rng.Uniform(0.3, 0.9), rng.Uniform(0.3, 0.9), rng.Uniform(0.3, 0.9));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      img.at<cv::Vec3f>(y, x) = sky * (0.6f + 0.4f * static_cast<float>(y) / height);
    }
  }
  const int surfaces = 5 + static_cast<int>(rng.Uniform(0, 4));
  for (int i = 0; i < surfaces; ++i) {
    cv::Mat mask(height, width, CV_8U, cv::Scalar(0));
    std::vector<cv::Point> polygon;
    const double cx = rng.Uniform(0.1, 0.9) * width, cy = rng.Uniform(0.1, 0.9) * height;
    const double r = rng.Uniform(0.12, 0.35) * std::min(width, height);
    const int corners = 3 + static_cast<int>(rng.Uniform(0, 4));
    for (int k = 0; k < corners; ++k) {
      const double a = 2 * M_PI * (k + rng.Uniform(0, 0.7)) / corners;
      polygon.emplace_back(static_cast<int>(cx + r * std::cos(a)),
                           static_cast<int>(cy + r * std::sin(a)));
    }
    cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255));
    const cv::Vec3f colour(rng.Uniform(0.1, 0.9), rng.Uniform(0.1, 0.9), rng.Uniform(0.1, 0.9));
    const bool grating = rng.Uniform() < 0.7;
    const double period = rng.Uniform(3, 12), angle = rng.Uniform(0, M_PI);
    const double amplitude = rng.Uniform(0.05, 0.2);
    const double kx = 2 * M_PI * std::cos(angle) / period, ky = 2 * M_PI * std::sin(angle) / period;
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        if (!mask.at<uint8_t>(y, x)) continue;
        const double t = grating ? std::sin(kx * x + ky * y) : rng.Uniform(-1, 1);
        const float shade = static_cast<float>(1 + amplitude * t);
        img.at<cv::Vec3f>(y, x) = colour * shade;
      }
    }
  }
  cv::Mat out;
  img.convertTo(out, CV_8UC3, 255);
  return out;
}

}  // namespace parsimony::testing
