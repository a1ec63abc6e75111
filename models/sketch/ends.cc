// Free ends of finished curves moved to where their ink ends
// (FitFreeEndsToInk, models/sketch/finalize.h).
#include <algorithm>
#include <cmath>
#include <vector>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "models/sketch/finalize.h"
#include "models/sketch/skeleton.h"

namespace parsimony::models::sketch {

void FitFreeEndsToInk(const cv::Mat& gray, const cv::Mat& ink, std::vector<FinalCurve>* curves) {
  CHECK(gray.type() == CV_8UC1 && ink.type() == CV_8UC1 && gray.size() == ink.size());
  // Pixel (i, j) covers [i, i + 1) x [j, j + 1): its centre is at +0.5
  // (engine/README.md).
  auto pixel = [](const Vec2& p, int* x, int* y) {
    *x = static_cast<int>(std::floor(p.x()));
    *y = static_cast<int>(std::floor(p.y()));
  };
  auto on_ink = [&](const Vec2& p) {
    int x, y;
    pixel(p, &x, &y);
    return x >= 0 && y >= 0 && x < ink.cols && y < ink.rows && ink.at<uint8_t>(y, x) != 0;
  };
  // The distance to the paper from pixel centres bounds the cross-sections
  // below, which may run on into a line that passes close by.
  cv::Mat dist;
  cv::distanceTransform(ink, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  auto to_paper = [&](const Vec2& p) {
    int x, y;
    pixel(p, &x, &y);
    return x >= 0 && y >= 0 && x < ink.cols && y < ink.rows ? double{dist.at<float>(y, x)} : 0.0;
  };
  constexpr double kStep = 0.25;
  // Distance from p along the unit direction d to the ink's edge: where
  // the gray level, sampled between samples, crosses halfway from the ink
  // at p to the paper beyond (anti-aliasing puts the geometric edge there,
  // at any width). Returns -1 when p is not on ink.
  auto edge = [&](const Vec2& p, const Vec2& d) {
    if (!on_ink(p)) return -1.0;
    double s = 0;
    while (on_ink(p + (s + kStep) * d) && s < 4 * std::max(ink.cols, ink.rows)) s += kStep;
    const double dark = GrayAt(gray, p), paper = GrayAt(gray, p + (s + 2) * d);
    const double mid = 0.5 * (dark + paper);
    if (!(paper - dark > 8)) return s + 0.5 * kStep;
    double prev = GrayAt(gray, p + std::max(0.0, s - 2) * d);
    for (double u = std::max(0.0, s - 2) + kStep; u <= s + 2; u += kStep) {
      const double g = GrayAt(gray, p + u * d);
      if (g >= mid && prev < mid) return u - kStep + kStep * (mid - prev) / (g - prev);
      prev = g;
    }
    return s + 0.5 * kStep;
  };
  for (FinalCurve& f : *curves) {
    if (f.frozen) continue;
    for (const bool at_end : {false, true}) {
      if (!(at_end ? f.free_end : f.free_start)) continue;
      Bezier& c = f.curve;
      const Vec2 p = at_end ? c.back() : c.front();
      Vec2 d = at_end ? c.Derivative(1) : Vec2(-c.Derivative(0));
      if (d.norm() < 1e-9) continue;
      d.normalize();
      const double ink_end = edge(p, d);
      if (ink_end < 0) continue;
      // The half-width: cross-sections of the line's last stretch (an
      // upper quartile: the cap at the very end is narrower).
      const double length = c.Length();
      std::vector<double> halves;
      double widest = 0;
      const Vec2 n0(-d.y(), d.x());
      const double first = std::max(0.0, edge(p, n0)) + std::max(0.0, edge(p, -n0));
      const double reach = std::min(0.5 * length, 1.5 * first + 3);
      for (double s = 0; s <= reach; s += 1) {
        const double t = length > 0 ? s / length : 0;
        const double tt = at_end ? 1 - t : t;
        const Vec2 q = c.Eval(tt);
        Vec2 n = c.Derivative(tt);
        if (n.norm() < 1e-9) continue;
        n = Vec2(-n.y(), n.x()).normalized();
        const double a = edge(q, n), b = edge(q, -n);
        if (a >= 0 && b >= 0) halves.push_back(0.5 * (a + b));
        widest = std::max(widest, to_paper(q));
      }
      if (halves.empty()) continue;
      std::sort(halves.begin(), halves.end());
      const double half_width = std::min(halves[halves.size() * 3 / 4], widest + 0.5);
      // Back by at most half a width, and a quarter of the curve, so that a
      // short stroke cannot turn over.
      const double move =
          std::clamp(ink_end - half_width, -std::min(half_width, 0.25 * length), ink_end);
      std::vector<Vec2>& cp = c.mutable_control_points();
      (at_end ? cp.back() : cp.front()) += move * d;
    }
  }
}

}  // namespace parsimony::models::sketch
