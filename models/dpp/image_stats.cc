#include "models/dpp/image_stats.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>

namespace parsimony::models::dpp {

PixelSums& PixelSums::operator+=(const PixelSums& o) {
  count += o.count;
  for (int c = 0; c < kMaxChannels; ++c) {
    sum[c] += o.sum[c];
    sum_sq[c] += o.sum_sq[c];
    sum_x[c] += o.sum_x[c];
    sum_y[c] += o.sum_y[c];
  }
  sum_px += o.sum_px;
  sum_py += o.sum_py;
  sum_pxx += o.sum_pxx;
  sum_pxy += o.sum_pxy;
  sum_pyy += o.sum_pyy;
  return *this;
}

ImageStats::ImageStats(const cv::Mat& image) {
  CHECK(!image.empty());
  CHECK(image.depth() == CV_8U || image.depth() == CV_32F);
  CHECK(image.channels() >= 1 && image.channels() <= kMaxChannels);
  width_ = image.cols;
  height_ = image.rows;
  channels_ = image.channels();
  stride_ = width_ + 1;
  cv::Mat f;
  image.convertTo(f, CV_MAKETYPE(CV_64F, channels_));
  const size_t n = static_cast<size_t>(height_) * stride_ * channels_;
  value_.assign(n, 0);
  value_sq_.assign(n, 0);
  value_x_.assign(n, 0);
  image_.resize(static_cast<size_t>(width_) * height_ * channels_);
  for (int y = 0; y < height_; ++y) {
    const double* row = f.ptr<double>(y);
    for (int c = 0; c < channels_; ++c) {
      double s = 0, s2 = 0, sx = 0;
      for (int x = 0; x < width_; ++x) {
        const double v = row[x * channels_ + c];
        image_[(static_cast<size_t>(y) * width_ + x) * channels_ + c] = v;
        const size_t at = (static_cast<size_t>(y) * stride_ + x + 1) * channels_ + c;
        s += v;
        s2 += v * v;
        sx += (x + 0.5) * v;
        value_[at] = s;
        value_sq_[at] = s2;
        value_x_[at] = sx;
      }
    }
  }
}

void ImageStats::AddSpan(int y, int x0, int x1, PixelSums* s) const {
  if (x1 <= x0) return;
  const double n = x1 - x0;
  const double yc = y + 0.5;
  s->count += n;
  // Σ (x + 0.5) for x in [x0, x1).
  const double sum_x = 0.5 * (static_cast<double>(x1) * x1 - static_cast<double>(x0) * x0);
  s->sum_px += sum_x;
  s->sum_py += n * yc;
  // Σ (x + 0.5)² over [0, m) is m³/3 - m/12.
  auto s2 = [](double m) { return m * m * m / 3 - m / 12; };
  s->sum_pxx += s2(x1) - s2(x0);
  s->sum_pxy += yc * sum_x;
  s->sum_pyy += n * yc * yc;
  const size_t base = static_cast<size_t>(y) * stride_;
  for (int c = 0; c < channels_; ++c) {
    const size_t lo = (base + x0) * channels_ + c, hi = (base + x1) * channels_ + c;
    const double v = value_[hi] - value_[lo];
    s->sum[c] += v;
    s->sum_sq[c] += value_sq_[hi] - value_sq_[lo];
    s->sum_x[c] += value_x_[hi] - value_x_[lo];
    s->sum_y[c] += yc * v;
  }
}

PixelSums ImageStats::Triangle(const Vec2& a, const Vec2& b, const Vec2& c) const {
  PixelSums s;
  const Vec2* v[3] = {&a, &b, &c};
  std::sort(v, v + 3, [](const Vec2* p, const Vec2* q) { return p->y() < q->y(); });
  const Vec2 &top = *v[0], &mid = *v[1], &bot = *v[2];
  if (bot.y() - top.y() <= 0) return s;
  // Rows whose centre y + 0.5 lies in [top.y, bot.y).
  const int y0 = std::max(0, static_cast<int>(std::ceil(top.y() - 0.5)));
  const int y1 = std::min(height_ - 1, static_cast<int>(std::ceil(bot.y() - 0.5)) - 1);
  auto x_at = [](const Vec2& p, const Vec2& q, double y) {
    return p.x() + (q.x() - p.x()) * (y - p.y()) / (q.y() - p.y());
  };
  for (int y = y0; y <= y1; ++y) {
    const double yc = y + 0.5;
    const double xa = x_at(top, bot, yc);  // the long edge
    const double xb = yc < mid.y() ? x_at(top, mid, yc) : x_at(mid, bot, yc);
    const double xl = std::min(xa, xb), xr = std::max(xa, xb);
    // Columns whose centre x + 0.5 lies in [xl, xr).
    const int x0 = std::max(0, static_cast<int>(std::ceil(xl - 0.5)));
    const int x1 = std::min(width_, static_cast<int>(std::ceil(xr - 0.5)));
    AddSpan(y, x0, x1, &s);
  }
  return s;
}

PixelSums ImageStats::TriangleBruteForce(const Vec2& a, const Vec2& b, const Vec2& c) const {
  PixelSums s;
  const double ymin = std::min({a.y(), b.y(), c.y()}), ymax = std::max({a.y(), b.y(), c.y()});
  const double xmin = std::min({a.x(), b.x(), c.x()}), xmax = std::max({a.x(), b.x(), c.x()});
  if (ymax - ymin <= 0) return s;
  // The same half-open rule as Triangle(), stated per pixel: the centre is
  // in the row range, and in the span between the edges at its height.
  const Vec2* v[3] = {&a, &b, &c};
  std::sort(v, v + 3, [](const Vec2* p, const Vec2* q) { return p->y() < q->y(); });
  const Vec2 &top = *v[0], &mid = *v[1], &bot = *v[2];
  auto x_at = [](const Vec2& p, const Vec2& q, double y) {
    return p.x() + (q.x() - p.x()) * (y - p.y()) / (q.y() - p.y());
  };
  for (int y = std::max(0, static_cast<int>(ymin) - 1);
       y <= std::min(height_ - 1, static_cast<int>(ymax) + 1); ++y) {
    const double yc = y + 0.5;
    if (yc < top.y() || yc >= bot.y()) continue;
    const double xa = x_at(top, bot, yc);
    const double xb = yc < mid.y() ? x_at(top, mid, yc) : x_at(mid, bot, yc);
    const double xl = std::min(xa, xb), xr = std::max(xa, xb);
    for (int x = std::max(0, static_cast<int>(xmin) - 1);
         x <= std::min(width_ - 1, static_cast<int>(xmax) + 1); ++x) {
      const double xc = x + 0.5;
      if (xc < xl || xc >= xr) continue;
      s.count += 1;
      s.sum_px += xc;
      s.sum_py += yc;
      s.sum_pxx += xc * xc;
      s.sum_pxy += xc * yc;
      s.sum_pyy += yc * yc;
      for (int ch = 0; ch < channels_; ++ch) {
        const double val = image_[(static_cast<size_t>(y) * width_ + x) * channels_ + ch];
        s.sum[ch] += val;
        s.sum_sq[ch] += val * val;
        s.sum_x[ch] += xc * val;
        s.sum_y[ch] += yc * val;
      }
    }
  }
  return s;
}

}  // namespace parsimony::models::dpp
