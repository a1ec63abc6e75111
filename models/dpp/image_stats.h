// Per-triangle pixel statistics for the Delaunay point processes (thesis
// chapter 6): count, Σ I, Σ I² and first moments Σ x·I, Σ y·I per channel
// over the pixels whose centres lie in a triangle, in time proportional to
// the triangle's rows, not its area. This is the hot loop of every DPP model:
// each move re-evaluates the few triangles around one vertex.
//
// Row prefix sums of 1, I, I², x·I and y·I turn each scanline's span between
// the two edge crossings into two look-ups (shared/design/performance.md).
//
// Coverage rule (what makes adjacent triangles share no pixel and miss
// none): a pixel belongs to a triangle when its centre (x + 0.5, y + 0.5)
// lies in it, with spans half-open on the right, [x_left, x_right), and
// rows half-open at the bottom, [y_top, y_bottom). Any triangulation of the
// image rectangle therefore covers every pixel exactly once.
#ifndef PARSIMONY_MODELS_DPP_IMAGE_STATS_H_
#define PARSIMONY_MODELS_DPP_IMAGE_STATS_H_

#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::models::dpp {

constexpr int kMaxChannels = 3;

struct PixelSums {
  double count = 0;
  std::array<double, kMaxChannels> sum{};     // Σ I_c
  std::array<double, kMaxChannels> sum_sq{};  // Σ I_c²
  std::array<double, kMaxChannels> sum_x{};   // Σ x·I_c (x of the pixel centre)
  std::array<double, kMaxChannels> sum_y{};   // Σ y·I_c
  double sum_px = 0, sum_py = 0;              // Σ x, Σ y (geometry only)
  double sum_pxx = 0, sum_pxy = 0, sum_pyy = 0;  // Σ x², Σ xy, Σ y²

  PixelSums& operator+=(const PixelSums& o);
};

class ImageStats {
 public:
  // `image`: CV_8U or CV_32F with 1 to 3 channels; values are used as they
  // are (callers scale to [0, 1] if they wish).
  explicit ImageStats(const cv::Mat& image);

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }

  // Sums over the pixels of triangle (a, b, c), in pixel coordinates (any
  // orientation; a degenerate triangle has no pixel).
  PixelSums Triangle(const Vec2& a, const Vec2& b, const Vec2& c) const;

  // Sums over the same pixels by testing every pixel of the bounding box:
  // the reference the fast path is tested against.
  PixelSums TriangleBruteForce(const Vec2& a, const Vec2& b, const Vec2& c) const;

 private:
  // Adds pixels [x0, x1) of row y.
  void AddSpan(int y, int x0, int x1, PixelSums* s) const;

  int width_ = 0, height_ = 0, channels_ = 0;
  int stride_ = 0;  // width + 1 prefix entries per row
  // For each row y and quantity q, prefix_[q][y * stride + x] is the sum of
  // the quantity over pixels [0, x) of row y.
  std::vector<double> value_, value_sq_, value_x_;  // per channel interleaved
  std::vector<double> image_;                       // raw values, for brute force
};

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_IMAGE_STATS_H_
