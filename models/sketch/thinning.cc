#include "models/sketch/thinning.h"

#include <algorithm>

namespace parsimony::models::sketch::internal {

BinaryGrid::BinaryGrid(const cv::Mat& mask)
    : cols_(mask.cols), rows_(mask.rows), stride_(mask.cols + 2),
      on_(static_cast<size_t>(mask.rows + 2) * (mask.cols + 2), 0) {
  for (int k = 0; k < 8; ++k) ring_[k] = kRingDy[k] * stride_ + kRingDx[k];
  for (int y = 0; y < rows_; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < cols_; ++x) {
      if (!m[x]) continue;
      const int p = (y + 1) * stride_ + x + 1;
      on_[p] = 1;
      pixels_.push_back(p);  // raster order
    }
  }
}

void BinaryGrid::FillSmallHoles(int max_area) {
  // 0: not seen, 1: in the search at hand, 2: part of a large background.
  std::vector<uint8_t> state(on_.size(), 0);
  std::vector<int> hole;
  const int rows = rows_ + 2, cols = cols_ + 2;
  const size_t num_pixels = pixels_.size();
  for (size_t i = 0; i < num_pixels; ++i) {
    for (int k = 0; k < 8; k += 2) {
      const int q = pixels_[i] + ring_[k];
      if (on_[q] || state[q]) continue;
      // Breadth-first through the background, given up past max_area, at
      // the border or on meeting a large background.
      hole.assign(1, q);
      state[q] = 1;
      bool enclosed = true;
      for (size_t head = 0; head < hole.size() && enclosed; ++head) {
        const int r = hole[head];
        const int x = r % cols, y = r / cols;
        if (x == 0 || y == 0 || x + 1 == cols || y + 1 == rows ||
            static_cast<int>(hole.size()) > max_area) {
          enclosed = false;
          break;
        }
        for (int j = 0; j < 8; j += 2) {
          const int t = r + ring_[j];
          if (on_[t] || state[t] == 1) continue;
          if (state[t] == 2) {
            enclosed = false;
            break;
          }
          state[t] = 1;
          hole.push_back(t);
        }
      }
      for (int r : hole) {
        if (enclosed) {
          on_[r] = 1;
          pixels_.push_back(r);
        }
        state[r] = enclosed ? 0 : 2;
      }
    }
  }
  std::sort(pixels_.begin(), pixels_.end());
}

void BinaryGrid::ZhangSuen() {
  std::vector<uint8_t> listed(on_.size(), 0);
  std::vector<int> contour, marked, next;
  for (int p : pixels_) {
    if (HasBackgroundNeighbour(p)) {
      contour.push_back(p);
      listed[p] = 1;
    }
  }
  for (int idle_subiterations = 0; idle_subiterations < 2;) {
    for (int sub = 0; sub < 2; ++sub) {
      marked.clear();
      for (int p : contour) {
        if (ZhangSuenDeletable(p, sub)) marked.push_back(p);
      }
      idle_subiterations = marked.empty() ? idle_subiterations + 1 : 0;
      for (int p : marked) on_[p] = 0;
      // New contour: survivors, and pixels the deletions uncovered.
      next.clear();
      for (int p : contour) {
        if (on_[p]) next.push_back(p); else listed[p] = 0;
      }
      for (int p : marked) {
        for (int k = 0; k < 8; ++k) {
          const int q = p + ring_[k];
          if (on_[q] && !listed[q]) {
            listed[q] = 1;
            next.push_back(q);
          }
        }
      }
      contour.swap(next);
      if (idle_subiterations >= 2) break;
    }
  }
  Compact();
}

void BinaryGrid::RemoveRedundantPixels() {
  for (bool changed = true; changed;) {
    changed = false;
    for (int p : pixels_) {
      if (on_[p] && Redundant(p)) {
        on_[p] = 0;
        changed = true;
      }
    }
    Compact();
  }
}

void BinaryGrid::PruneSpurs(const cv::Mat& thickness) {
  std::vector<int> ends, path;
  for (int p : pixels_) {
    if (Neighbours(p) == 1) ends.push_back(p);
  }
  for (int e : ends) {
    if (!on_[e] || Neighbours(e) != 1) continue;
    path.assign(1, e);
    int prev = -1, cur = e;
    bool to_junction = false;
    while (true) {
      int next = -1;
      for (int k = 0; k < 8; ++k) {
        const int q = cur + ring_[k];
        if (on_[q] && q != prev && std::find(path.begin(), path.end(), q) == path.end()) {
          next = q;
          break;
        }
      }
      if (next < 0) break;
      if (Neighbours(next) >= 3) {
        const float t = thickness.at<float>(next / stride_ - 1, next % stride_ - 1);
        to_junction = static_cast<double>(path.size()) <= std::max(2.0, double{t});
        break;
      }
      if (path.size() > 64) break;  // long: a branch, not a spur
      path.push_back(next);
      prev = cur;
      cur = next;
    }
    if (!to_junction) continue;
    for (int p : path) on_[p] = 0;
  }
  Compact();
}

cv::Mat BinaryGrid::ToMat() const {
  cv::Mat out = cv::Mat::zeros(rows_, cols_, CV_8UC1);
  for (int p : pixels_) out.at<uint8_t>(p / stride_ - 1, p % stride_ - 1) = 255;
  return out;
}

int BinaryGrid::Neighbours(int p) const {
  int c = 0;
  for (int k = 0; k < 8; ++k) c += on_[p + ring_[k]];
  return c;
}

bool BinaryGrid::HasBackgroundNeighbour(int p) const {
  for (int k = 0; k < 8; ++k) {
    if (!on_[p + ring_[k]]) return true;
  }
  return false;
}

bool BinaryGrid::ZhangSuenDeletable(int p, int sub) const {
  // Zhang-Suen's names: P2 = N, then clockwise to P9 = NW.
  const int p2 = on_[p - stride_], p3 = on_[p - stride_ + 1], p4 = on_[p + 1],
            p5 = on_[p + stride_ + 1], p6 = on_[p + stride_], p7 = on_[p + stride_ - 1],
            p8 = on_[p - 1], p9 = on_[p - stride_ - 1];
  const int b = p2 + p3 + p4 + p5 + p6 + p7 + p8 + p9;
  if (b < 2 || b > 6) return false;
  const int a = (!p2 && p3) + (!p3 && p4) + (!p4 && p5) + (!p5 && p6) +
                (!p6 && p7) + (!p7 && p8) + (!p8 && p9) + (!p9 && p2);
  if (a != 1) return false;
  if (sub == 0) return !(p2 && p4 && p6) && !(p4 && p6 && p8);
  return !(p2 && p4 && p8) && !(p2 && p6 && p8);
}

bool BinaryGrid::Redundant(int p) const {
  int on[8];
  int count = 0;
  for (int k = 0; k < 8; ++k) count += on[k] = on_[p + ring_[k]];
  if (count < 2) return false;
  int connectivity = 0;
  for (int k = 0; k < 8; k += 2) {
    const int a = 1 - on[k], b = 1 - on[(k + 1) & 7], c = 1 - on[(k + 2) & 7];
    connectivity += a - a * b * c;
  }
  return connectivity == 1;
}

void BinaryGrid::Compact() {
  pixels_.erase(std::remove_if(pixels_.begin(), pixels_.end(),
                               [this](int p) { return !on_[p]; }),
                pixels_.end());
}

// Holes up to this size are filled before thinning.
constexpr int kMaxHoleAreaPx = 8;

cv::Mat Thin(const cv::Mat& mask) {
  BinaryGrid grid(mask);
  grid.FillSmallHoles(kMaxHoleAreaPx);
  grid.ZhangSuen();
  grid.RemoveRedundantPixels();
  return grid.ToMat();
}

}  // namespace parsimony::models::sketch::internal
