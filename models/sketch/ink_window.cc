#include "models/sketch/ink_window.h"

namespace parsimony::models::sketch::internal {

InkWindow::InkWindow(const cv::Mat& ink, const Vec2& centre, double radius)
    : centre_(centre), radius_(radius) {
  const int x0 = std::max(0, static_cast<int>(std::floor(centre.x() - radius)));
  const int y0 = std::max(0, static_cast<int>(std::floor(centre.y() - radius)));
  const int x1 = std::min(ink.cols, static_cast<int>(std::ceil(centre.x() + radius)) + 1);
  const int y1 = std::min(ink.rows, static_cast<int>(std::ceil(centre.y() + radius)) + 1);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const Vec2 p(x + 0.5, y + 0.5);
      if ((p - centre).squaredNorm() > radius * radius) continue;
      pixels_.push_back(p);
      ink_.push_back(ink.at<uint8_t>(y, x) ? 1.0 : 0.0);
    }
  }
  fixed_.assign(pixels_.size(), 0.0);
}

void InkWindow::AddFixed(const Bezier& c, double width) {
  fixed_curves_.push_back({c, width});
  Draw(c, scale_ * width, &fixed_);
}

void InkWindow::FitWidths(const std::vector<std::pair<Bezier, double>>& moving) {
  double best = 1e300, best_scale = 1;
  for (double scale = 0.6; scale < 1.45; scale += 0.1) {
    SetScale(scale);
    const double m = Mismatch(moving);
    if (m < best) best = m, best_scale = scale;
  }
  SetScale(best_scale);
}

double InkWindow::Mismatch(const std::vector<std::pair<Bezier, double>>& moving) const {
  std::vector<double> cover = fixed_;
  for (const auto& [c, width] : moving) Draw(c, scale_ * width, &cover);
  double sum = 0;
  for (size_t i = 0; i < cover.size(); ++i) sum += std::abs(cover[i] - ink_[i]);
  return sum;
}

void InkWindow::SetScale(double scale) {
  scale_ = scale;
  fixed_.assign(pixels_.size(), 0.0);
  for (const auto& [c, width] : fixed_curves_) Draw(c, scale_ * width, &fixed_);
}

void InkWindow::Draw(const Bezier& c, double width, std::vector<double>* cover) const {
  const int n = std::max(8, static_cast<int>(c.Length() / 1.5));
  const std::vector<Vec2> all = c.Sample(n);
  const double h = 0.5 * width;
  // The polyline's pieces that can reach the disc.
  std::vector<std::pair<Vec2, Vec2>> near;
  for (size_t k = 1; k < all.size(); ++k) {
    const double reach = radius_ + h + 1 + (all[k] - all[k - 1]).norm();
    if ((all[k] - centre_).squaredNorm() < reach * reach) near.push_back({all[k - 1], all[k]});
  }
  if (near.empty()) return;
  for (size_t i = 0; i < pixels_.size(); ++i) {
    double best = 1e300;
    for (const auto& [a, b] : near) {
      const Vec2 d = b - a;
      const double len2 = d.squaredNorm();
      const double u = len2 > 0 ? std::clamp((pixels_[i] - a).dot(d) / len2, 0.0, 1.0) : 0;
      best = std::min(best, (pixels_[i] - a - u * d).squaredNorm());
    }
    const double v = std::clamp(h - std::sqrt(best) + 0.5, 0.0, 1.0);
    (*cover)[i] = std::max((*cover)[i], v);
  }
}

}  // namespace parsimony::models::sketch::internal
