#include "models/dpp/contour_refine.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

namespace parsimony::models::dpp {

Status RefineOptions::Check() const {
  std::ostringstream err;
  if (band_px < 0) {
    err << "RefineOptions.band_px = " << band_px << " must be >= 0";
  } else if (iterations < 1) {
    err << "RefineOptions.iterations = " << iterations << " must be >= 1";
  } else if (!(tolerance_px >= 0)) {
    err << "RefineOptions.tolerance_px = " << tolerance_px << " must be >= 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

namespace {

// Holes of the cut under 1 % of the object's area are filled: a cut over
// pixels leaves pinholes at specular spots and texture, which a user's
// outline has not (the BSDS photos: up to 12 rings an object before, 4
// after; mean IoU 0.849 -> 0.852).
void FillSmallHoles(cv::Mat* mask) {
  const double limit = 0.01 * cv::countNonZero(*mask);
  cv::Mat paper = *mask == 0, parts, stats, centroids;
  const int n = cv::connectedComponentsWithStats(paper, parts, stats, centroids, 4, CV_32S);
  std::vector<uint8_t> fill(n, 0);
  for (int c = 1; c < n; ++c) {
    const int x = stats.at<int>(c, cv::CC_STAT_LEFT), y = stats.at<int>(c, cv::CC_STAT_TOP);
    const int w = stats.at<int>(c, cv::CC_STAT_WIDTH), h = stats.at<int>(c, cv::CC_STAT_HEIGHT);
    const bool on_border = x == 0 || y == 0 || x + w == mask->cols || y + h == mask->rows;
    fill[c] = !on_border && stats.at<int>(c, cv::CC_STAT_AREA) < limit;
  }
  for (int y = 0; y < mask->rows; ++y) {
    const int* p = parts.ptr<int>(y);
    uint8_t* m = mask->ptr<uint8_t>(y);
    for (int x = 0; x < mask->cols; ++x) {
      if (fill[p[x]]) m[x] = 255;
    }
  }
}

}  // namespace

cv::Mat RefineObjectMask(const cv::Mat& image, const cv::Mat& mask, const cv::Mat& object,
                         const cv::Mat& background, bool anywhere, const RefineOptions& options) {
  if (options.band_px <= 0 || cv::countNonZero(mask) == 0) return mask.clone();
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  const int side = 2 * options.band_px + 1;
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(side, side));
  cv::Mat inner, outer;
  cv::erode(mask, inner, disc);
  cv::dilate(mask, outer, disc);
  cv::Mat labels(mask.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  labels.setTo(cv::GC_PR_BGD, outer);
  labels.setTo(cv::GC_PR_FGD, mask);
  labels.setTo(cv::GC_FGD, inner);
  labels.setTo(cv::GC_FGD, object);
  labels.setTo(cv::GC_BGD, background);
  // GrabCut's k-means start draws from OpenCV's thread-local generator.
  cv::setRNGSeed(0);
  cv::Mat background_model, foreground_model;
  cv::grabCut(bgr, labels, cv::Rect(), background_model, foreground_model, options.iterations,
              cv::GC_INIT_WITH_MASK);
  cv::Mat out = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
  FillSmallHoles(&out);
  return anywhere ? out : PartsReached(out, object);
}

cv::Mat PartsReached(const cv::Mat& mask, const cv::Mat& marks) {
  cv::Mat parts;
  const int n = cv::connectedComponents(mask != 0, parts, 8, CV_32S);
  std::vector<uint8_t> reached(n, 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* p = parts.ptr<int>(y);
    const uint8_t* m = marks.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] && p[x] > 0) reached[p[x]] = 1;
    }
  }
  cv::Mat out(mask.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < mask.rows; ++y) {
    const int* p = parts.ptr<int>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (reached[p[x]]) o[x] = 255;
    }
  }
  return out;
}

std::vector<Polyline> RingsOfMask(const cv::Mat& mask, double tolerance_px) {
  cv::Mat big;
  cv::resize(mask != 0, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(big, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  std::vector<Polyline> rings;
  for (size_t i = 0; i < contours.size(); ++i) {
    std::vector<cv::Point2f> points;
    for (const cv::Point& p : contours[i]) points.emplace_back((p.x + 0.5f) / 2, (p.y + 0.5f) / 2);
    // A small part gets a finer tolerance: the area a tolerance ε cuts off
    // is about ε times the perimeter, 4 ε / sqrt(area) of the area of a
    // compact shape; ε <= sqrt(area) / 50 keeps that under 8 % (a 314 px
    // object of the BSDS photos: IoU 0.750 at 1 px, 0.812 at 0.5 px).
    const double size = std::abs(cv::contourArea(points));
    std::vector<cv::Point2f> simple;
    cv::approxPolyDP(points, simple, std::min(tolerance_px, std::sqrt(size) / 50),
                     /*closed=*/true);
    if (simple.size() < 3) continue;
    Polyline ring;
    ring.closed = true;
    double area = 0;
    // Points on the outermost pixels lie on the image's edge: the object
    // reaches it.
    const auto snap = [](double v, double size) {
      return v < 0.5 ? 0.0 : v > size - 0.5 ? size : v;
    };
    for (const cv::Point2f& p : simple) {
      ring.points.emplace_back(snap(p.x, mask.cols), snap(p.y, mask.rows));
    }
    for (size_t k = 0; k < ring.points.size(); ++k) {
      const Vec2& a = ring.points[k];
      const Vec2& b = ring.points[(k + 1) % ring.points.size()];
      area += a.x() * b.y() - b.x() * a.y();
    }
    const bool hole = hierarchy[i][3] >= 0;
    if ((area > 0) == hole) std::reverse(ring.points.begin(), ring.points.end());
    rings.push_back(std::move(ring));
  }
  return rings;
}

}  // namespace parsimony::models::dpp
