#include "models/sketch/dots.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace parsimony::models::sketch::internal {
namespace {

// The ring radius of a round dot (InkDot::ring_radius), or 0. A loop a few
// pixels across binarizes to a disc, but its grey centre is lighter than
// its ring: there the drawing has a hole, not a blot.
double RingRadius(const cv::Mat& gray, const InkDot& dot, const cv::Rect& box) {
  const double extent = 0.5 * std::max(box.width, box.height);
  if (dot.half_length > 0.25 * extent || extent < 2.5) return 0;
  // The mean grey on the circle of radius r around the dot, 24 samples.
  const auto on_circle = [&](double r) {
    double sum = 0;
    for (int k = 0; k < 24; ++k) {
      const double a = 2 * M_PI * k / 24;
      sum += GrayAt(gray, dot.centre + r * Vec2(std::cos(a), std::sin(a)));
    }
    return sum / 24;
  };
  double darkest = 255, darkest_r = 0;
  for (double r = 1; r <= extent; r += 0.25) {
    const double level = on_circle(r);
    if (level < darkest) {
      darkest = level;
      darkest_r = r;
    }
  }
  if (darkest_r < 1.5) return 0;
  const double paper = on_circle(extent + 1.5);
  // Lighter by a quarter of the ring's contrast with the paper around it.
  if (paper - darkest < 24 || GrayAt(gray, dot.centre) - darkest < 0.25 * (paper - darkest)) {
    return 0;
  }
  // The darkness-weighted mean distance from the centre, over a box one
  // pixel larger than the ink's (antialiasing lies outside it).
  double sum = 0, weight = 0;
  for (int y = std::max(0, box.y - 1); y < std::min(gray.rows, box.y + box.height + 1); ++y) {
    for (int x = std::max(0, box.x - 1); x < std::min(gray.cols, box.x + box.width + 1); ++x) {
      const double d = (Vec2(x + 0.5, y + 0.5) - dot.centre).norm();
      if (d > extent + 1) continue;
      const double w = std::max(0.0, paper - gray.at<uint8_t>(y, x));
      sum += w * d;
      weight += w;
    }
  }
  return weight > 0 ? sum / weight : 0;
}

}  // namespace

std::vector<InkDot> TakeDots(const cv::Mat& ink, const cv::Mat& gray, cv::Mat* skeleton) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(ink, labels, stats, centroids, 8, CV_32S);
  std::vector<int> skeleton_pixels(n, 0);
  for (int y = 0; y < ink.rows; ++y) {
    const uint8_t* s = skeleton->ptr<uint8_t>(y);
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < ink.cols; ++x) {
      if (s[x] && l[x] > 0) ++skeleton_pixels[l[x]];
    }
  }
  std::vector<InkDot> dots;
  for (int c = 1; c < n; ++c) {
    if (skeleton_pixels[c] > 2) continue;
    const cv::Rect box(stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
                       stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, count = 0;
    for (int y = box.y; y < box.y + box.height; ++y) {
      const int* l = labels.ptr<int>(y);
      uint8_t* s = skeleton->ptr<uint8_t>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        if (l[x] != c) continue;
        s[x] = 0;
        const double px = x + 0.5, py = y + 0.5;
        sx += px;
        sy += py;
        sxx += px * px;
        syy += py * py;
        sxy += px * py;
        ++count;
      }
    }
    InkDot dot;
    dot.area_px = count;
    dot.centre = Vec2(sx / count, sy / count);
    const double vxx = sxx / count - dot.centre.x() * dot.centre.x();
    const double vyy = syy / count - dot.centre.y() * dot.centre.y();
    const double vxy = sxy / count - dot.centre.x() * dot.centre.y();
    const double mean = 0.5 * (vxx + vyy);
    const double root = std::sqrt(std::max(0.0, 0.25 * (vxx - vyy) * (vxx - vyy) + vxy * vxy));
    const double along = mean + root, across = std::max(0.0, mean - root);
    const double angle = 0.5 * std::atan2(2 * vxy, vxx - vyy);
    dot.axis = Vec2(std::cos(angle), std::sin(angle));
    dot.half_length = 0.5 * std::max(0.0, std::sqrt(12 * along) - std::sqrt(12 * across));
    if (gray.type() == CV_8UC1) dot.ring_radius = RingRadius(gray, dot, box);
    dots.push_back(dot);
  }
  return dots;
}

}  // namespace parsimony::models::sketch::internal
