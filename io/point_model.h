// The point model of the .dpp format (io/dpp_format.h): points on the
// header's grid (1/4 px by default), a grid of the points already coded,
// and the colour prediction and context modelling that makes colours cheap.
// Internal to io/.
#ifndef PARSIMONY_IO_POINT_MODEL_H_
#define PARSIMONY_IO_POINT_MODEL_H_

#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <utility>
#include <vector>

#include "io/range_coder.h"

namespace parsimony::io::internal {

// ---------------------------------------------------------------------------
// The point model.
// ---------------------------------------------------------------------------

// A point on the format's grid (1/4 px unless the header says coarser).
struct QuantizedPoint {
  uint32_t qx = 0, qy = 0;
  std::array<uint8_t, 3> rgb{};

  bool operator<(const QuantizedPoint& o) const {
    if (qy != o.qy) return qy < o.qy;
    if (qx != o.qx) return qx < o.qx;
    return rgb < o.rgb;
  }
};


// Points already coded, bucketed by position so that a point's colour can be
// predicted from its coded neighbours. Each cell remembers only its last
// kPerCell points (in raster order, the ones nearest the rows still to come),
// which keeps the work per point constant however the points cluster.
class NeighbourGrid {
 public:
  static constexpr int kPerCell = 4;

  // Cells are about two points each on average, so that the six cells
  // searched hold a handful of candidates.
  NeighbourGrid(uint32_t max_qx, uint32_t max_qy, size_t num_points) {
    const uint64_t target = std::max<uint64_t>(1, num_points / 2);
    while (static_cast<uint64_t>((max_qx >> shift_) + 1) *
               ((max_qy >> shift_) + 1) >
           target) {
      ++shift_;
    }
    cols_ = (max_qx >> shift_) + 1;
    cells_.resize(static_cast<size_t>(cols_) * ((max_qy >> shift_) + 1));
  }

  void Add(uint32_t qx, uint32_t qy, uint32_t index) {
    Cell& cell =
        cells_[static_cast<size_t>(qy >> shift_) * cols_ + (qx >> shift_)];
    cell.index[cell.count % kPerCell] = index;
    ++cell.count;
  }

  // Calls f(index) for the remembered points of the cells left of, at, right
  // of and above (qx, qy)'s cell: every coded point is above or left of it.
  template <typename F>
  void ForEachNear(uint32_t qx, uint32_t qy, F&& f) const {
    const uint32_t cx = qx >> shift_, cy = qy >> shift_;
    for (uint32_t y = cy > 0 ? cy - 1 : 0; y <= cy; ++y) {
      for (uint32_t x = cx > 0 ? cx - 1 : 0; x <= std::min(cx + 1, cols_ - 1);
           ++x) {
        const Cell& cell = cells_[static_cast<size_t>(y) * cols_ + x];
        const uint32_t n = std::min<uint32_t>(cell.count, kPerCell);
        for (uint32_t k = 0; k < n; ++k) f(cell.index[k]);
      }
    }
  }

 private:
  struct Cell {
    std::array<uint32_t, kPerCell> index{};
    uint32_t count = 0;
  };
  int shift_ = 0;
  uint32_t cols_ = 1;
  std::vector<Cell> cells_;
};

// Buckets of expected residual size: 0, 1-2, 3-6, 7-14, ..., 127+.
constexpr int kActivityBuckets = 8;
inline int ActivityBucket(int v) {
  return std::min(kActivityBuckets - 1, FloorLog2(v + 1));
}

// Division rounded to the nearest integer (halves up), den > 0.
inline int64_t RoundDiv(int64_t num, int64_t den) {
  // Floor first (C++ truncates toward zero), then round.
  const int64_t q = num / den;
  const int64_t floor_q = num % den < 0 ? q - 1 : q;
  const int64_t floor_r = num - floor_q * den;
  return 2 * floor_r >= den ? floor_q + 1 : floor_q;
}

// Colour prediction from the points already coded: several predictors per
// channel, blended with weights inversely proportional to the square of each
// one's recent error, so that the format suits colours that follow the image
// (nearby points agree) as well as colours that follow the coding order,
// without a flag. Integer arithmetic throughout: the encoder and the decoder
// must agree bit for bit on every platform.
class ColourModel {
 public:
  // Neighbours gathered for the plane fit; the nearest kIdw of them are
  // averaged.
  static constexpr int kNearest = 6;
  static constexpr int kIdw = 3;
  enum Predictor { kPrevious, kAverage, kPlane, kNumPredictors };
  // Channel coding order: green first; red and blue then use its residual
  // (luminance changes move all three channels alike).
  static constexpr std::array<int, 3> kOrder = {1, 0, 2};

  // Colours are indices in [0, levels): the 8-bit value itself for a colour
  // step of 1, else the value divided by the step (io/dpp_format.h).
  // `per_px`: grid positions per pixel.
  ColourModel(uint32_t max_qx, uint32_t max_qy, size_t num_points, int levels, int per_px)
      : grid_(max_qx, max_qy, num_points), levels_(levels), per_px_(per_px) {}

  template <typename Coder>
  void Code(Coder& coder, std::vector<QuantizedPoint>& points, size_t i) {
    QuantizedPoint& p = points[i];

    // The nearest coded neighbours, by squared distance in grid units.
    std::array<Neighbour, kNearest> near{};
    int num_near = 0;
    grid_.ForEachNear(p.qx, p.qy, [&](uint32_t j) {
      const int64_t dx = int64_t{points[j].qx} - p.qx;
      const int64_t dy = int64_t{points[j].qy} - p.qy;
      const auto d2 = static_cast<uint64_t>(dx * dx + dy * dy);
      int k = num_near < kNearest ? num_near++ : kNearest;
      if (k == kNearest && d2 >= near[kNearest - 1].d2) return;
      if (k == kNearest) k = kNearest - 1;
      while (k > 0 && near[k - 1].d2 > d2) {
        near[k] = near[k - 1];
        --k;
      }
      near[k] = {d2, dx, dy, j};
    });
    const Plane plane = FitPlane(near, num_near);

    // The distinct colours of the nearest neighbours, nearest first: what a
    // point may copy instead of the blend (format version 2). On an image of
    // flat regions the points line both sides of every edge, and a blend of
    // neighbours from both sides predicts neither side.
    std::array<std::array<int, 3>, kMaxCopies> copies{};
    int num_copies = 0;
    int green_lo = levels_ - 1, green_hi = 0;
    for (int k = 0; k < num_near && copy_modes_; ++k) {
      const QuantizedPoint& q = points[near[k].index];
      green_lo = std::min<int>(green_lo, q.rgb[1]);
      green_hi = std::max<int>(green_hi, q.rgb[1]);
      const std::array<int, 3> c = {q.rgb[0], q.rgb[1], q.rgb[2]};
      if (num_copies < kMaxCopies &&
          std::find(copies.begin(), copies.begin() + num_copies, c) ==
              copies.begin() + num_copies) {
        copies[num_copies++] = c;
      }
    }

    int mode = 0;  // 0: the blend; k: copies[k - 1]
    if (num_copies > 0) {
      const int context = (num_copies - 1) * 3 +
                          std::min(2, ActivityBucket(green_hi - green_lo) / 2);
      if constexpr (!Coder::kDecoding) {
        // The cheapest under the models as they stand. The decoder reads the
        // choice, so any rule would decode; this one spends the fewest bits.
        CostCoder blend;
        CodeMode(blend, context, num_copies, 0);
        Blend(&blend, /*track=*/false, points, i, near, num_near, plane);
        uint32_t best = blend.bits;
        for (int k = 1; k <= num_copies; ++k) {
          CostCoder copy;
          CodeMode(copy, context, num_copies, k);
          Copy(copy, p, copies[k - 1]);
          if (copy.bits < best) {
            best = copy.bits;
            mode = k;
          }
        }
      }
      mode = CodeMode(coder, context, num_copies, mode);
    }
    if (mode == 0) {
      Blend(&coder, /*track=*/true, points, i, near, num_near, plane);
    } else {
      Copy(coder, p, copies[mode - 1]);
      // The blend's predictors learn from every point, whichever it used.
      Blend(static_cast<CostCoder*>(nullptr), /*track=*/true, points, i, near,
            num_near, plane);
    }
    grid_.Add(p.qx, p.qy, static_cast<uint32_t>(i));
  }

  // Whether points may copy a neighbour's colour: format version 2 on.
  void set_copy_modes(bool copy_modes) { copy_modes_ = copy_modes; }

 private:
  // The least-squares plane through the neighbours, evaluated at the point:
  // sum_k weight[k] * colour_k / denominator.
  struct Plane {
    bool ok = false;
    std::array<int64_t, kNearest> weight{};
    int64_t denominator = 1;
  };

  static constexpr int kMaxCopies = 4;
  // The number of contexts of CodeMode: copies 1 to kMaxCopies times three
  // buckets of the neighbours' green spread.
  static constexpr int kModeContexts = kMaxCopies * 3;

  struct Neighbour {
    uint64_t d2 = 0;
    int64_t dx = 0, dy = 0;
    uint32_t index = 0;
  };

  // Mode 0 (the blend) or k in [1, copies]: a flag, then k - 1 in unary.
  template <typename Coder>
  int CodeMode(Coder& coder, int context, int copies, int mode) {
    std::array<BitModel, kMaxCopies>& m = mode_[context];
    if (coder.Bit(m[0], mode != 0 ? 1 : 0) == 0) return 0;
    int k = 1;
    while (k < copies && coder.Bit(m[k], mode > k ? 1 : 0)) ++k;
    return k;
  }

  // The three channels of p as residuals from `colour`, green first, red and
  // blue in contexts of green's residual.
  template <typename Coder>
  void Copy(Coder& coder, QuantizedPoint& p, const std::array<int, 3>& colour) {
    int green_residual = 0;
    for (const int c : kOrder) {
      const int context = c == 1 ? 0 : 1 + std::min(2, ActivityBucket(std::abs(green_residual)));
      const int residual = copy_residual_[c == 1 ? 0 : 1][context].Code(
          coder, Wrap(int{p.rgb[c]} - colour[c]));
      const int value = Mod(colour[c] + residual);
      if constexpr (Coder::kDecoding) p.rgb[c] = static_cast<uint8_t>(value);
      if (c == 1) green_residual = residual;
    }
  }

  // The three channels of point i against the blend of predictors. With a
  // coder, each residual is coded (decoding fills p.rgb); without one
  // (nullptr) the values are known already. `track`: the predictors'
  // recent errors learn from the values.
  template <typename Coder>
  void Blend(Coder* coder, bool track, std::vector<QuantizedPoint>& points,
             size_t i, const std::array<Neighbour, kNearest>& near, int num_near,
             const Plane& plane) {
    QuantizedPoint& p = points[i];
    int green_residual = 0;
    for (const int c : kOrder) {
      std::array<int, kNumPredictors> guess{};
      std::array<bool, kNumPredictors> have{};
      guess[kPrevious] = i > 0 ? points[i - 1].rgb[c] : levels_ / 2;
      have[kPrevious] = true;
      int spread = 0;
      if (num_near > 0) {
        // Weights 1 / (d^2 + 1 px^2), so coincident points do not swamp the
        // rest; at least 1, so far neighbours in a huge sparse image count.
        int64_t sum = 0, weights = 0;
        int lo = levels_ - 1, hi = 0;
        for (int k = 0; k < std::min(num_near, kIdw); ++k) {
          const int64_t w = std::max<int64_t>(
              1,
              (int64_t{1} << 24) /
                  static_cast<int64_t>(near[k].d2 + per_px_ * per_px_));
          const int v = points[near[k].index].rgb[c];
          sum += w * v;
          weights += w;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        guess[kAverage] = static_cast<int>(RoundDiv(sum, weights));
        have[kAverage] = true;
        spread = hi - lo;
      }
      if (plane.ok) {
        int64_t num = 0;
        for (int k = 0; k < num_near; ++k) {
          num += plane.weight[k] * points[near[k].index].rgb[c];
        }
        guess[kPlane] = static_cast<int>(
            std::clamp<int64_t>(RoundDiv(num, plane.denominator), 0, levels_ - 1));
        have[kPlane] = true;
      }
      int64_t sum = 0, weights = 0;
      for (int k = 0; k < kNumPredictors; ++k) {
        if (!have[k]) continue;
        const int64_t w =
            (int64_t{1} << 40) / ((error_[c][k] + 1) * (error_[c][k] + 1));
        sum += w * guess[k];
        weights += w;
      }
      const int plain = static_cast<int>(RoundDiv(sum, weights));
      int prediction = plain;
      int with_green = plain;
      if (c != 1) {
        with_green = std::clamp(plain + green_residual, 0, levels_ - 1);
        const int64_t wa = (green_error_[c] + 1) * (green_error_[c] + 1);
        const int64_t wb = (plain_error_[c] + 1) * (plain_error_[c] + 1);
        prediction = static_cast<int>(
            RoundDiv(int64_t{plain} * wa + int64_t{with_green} * wb, wa + wb));
      }

      const int context =
          c == 1 ? ActivityBucket(spread)
                 : ActivityBucket((spread + 3 * std::abs(green_residual)) / 2);
      int value = p.rgb[c];
      if (coder != nullptr) {
        const int residual =
            residual_[c][context].Code(*coder, Wrap(int{p.rgb[c]} - prediction));
        value = Mod(prediction + residual);
        if constexpr (Coder::kDecoding) p.rgb[c] = static_cast<uint8_t>(value);
      }
      if (c == 1) green_residual = Wrap(value - prediction);
      if (!track) continue;

      for (int k = 0; k < kNumPredictors; ++k) {
        if (have[k]) Track(error_[c][k], value - guess[k]);
      }
      if (c != 1) {
        Track(green_error_[c], value - with_green);
        Track(plain_error_[c], value - plain);
      }
    }
  }

  template <typename Neighbours>
  static Plane FitPlane(const Neighbours& near, int n) {
    Plane plane;
    if (n < 3) return plane;
    // Coordinates scaled to below 2^8, which keeps every product below in
    // int64; the plane needs only their ratios.
    int64_t extent = 1;
    for (int k = 0; k < n; ++k) {
      extent = std::max({extent, std::abs(near[k].dx), std::abs(near[k].dy)});
    }
    int64_t scale = 1;
    while (extent / scale >= 256) scale *= 2;
    std::array<int64_t, kNearest> x{}, y{};
    int64_t sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    for (int k = 0; k < n; ++k) {
      x[k] = near[k].dx / scale;
      y[k] = near[k].dy / scale;
      sx += x[k];
      sy += y[k];
      sxx += x[k] * x[k];
      sxy += x[k] * y[k];
      syy += y[k] * y[k];
    }
    const int64_t cxx = n * sxx - sx * sx;
    const int64_t cxy = n * sxy - sx * sy;
    const int64_t cyy = n * syy - sy * sy;
    const int64_t det = cxx * cyy - cxy * cxy;
    // Nearly collinear neighbours leave the plane's tilt across them
    // undetermined.
    if (det <= 0 || det * 16 < (cxx + cyy) * (cxx + cyy)) return plane;
    // a(0, 0) = (Sc det - bnum Sx - cnum Sy) / (n det), where bnum and cnum
    // are linear in the colours: expand into one weight per neighbour.
    for (int k = 0; k < n; ++k) {
      const int64_t dxc = n * x[k] - sx;  // d(n Sxc - Sx Sc) / d c_k
      const int64_t dyc = n * y[k] - sy;
      const int64_t dbnum = dxc * cyy - dyc * cxy;
      const int64_t dcnum = dyc * cxx - dxc * cxy;
      plane.weight[k] = det - dbnum * sx - dcnum * sy;
    }
    plane.denominator = n * det;
    plane.ok = true;
    return plane;
  }

  // Recent absolute error, exponentially decayed (scaled by 16).
  void Track(int64_t& error, int difference) const {
    error += std::abs(Wrap(difference)) - error / 16;
  }
  // x mod levels, into [0, levels).
  int Mod(int x) const { return ((x % levels_) + levels_) % levels_; }
  // x mod levels, into [-levels / 2, levels - levels / 2): for 256 levels
  // [-128, 127].
  int Wrap(int x) const { return Mod(x + levels_ / 2) - levels_ / 2; }

  NeighbourGrid grid_;
  int levels_ = 256;
  int per_px_ = 4;
  bool copy_modes_ = false;
  std::array<std::array<BitModel, kMaxCopies>, kModeContexts> mode_{};
  std::array<std::array<ResidualModel, 4>, 2> copy_residual_{};
  std::array<std::array<ResidualModel, kActivityBuckets>, 3> residual_{};
  std::array<std::array<int64_t, kNumPredictors>, 3> error_{};
  std::array<int64_t, 3> green_error_{};
  std::array<int64_t, 3> plain_error_{};
};

// Codes points[0, num_points) in raster order. When decoding, `points` starts
// empty and is filled as the points are decoded; decoding stops at the first
// structural error (coder.failed()).
template <typename Coder>
void CodePoints(Coder& coder, int width, int height, size_t num_points, int colour_levels,
                int per_px, bool copy_modes, std::vector<QuantizedPoint>& points) {
  const auto max_qx = static_cast<uint32_t>(width) * per_px;
  const auto max_qy = static_cast<uint32_t>(height) * per_px;
  // Whether the next point shares the row depends on how much of the row is
  // left after the previous one, so the row step is coded in contexts of
  // where the previous point lies, in eighths of the width.
  constexpr int kRowStepContexts = 8;
  std::vector<UintModel> row_step(kRowStepContexts, UintModel(max_qy));
  UintModel column_step(max_qx);
  FixedWidthModel column(FloorLog2(max_qx) + 1);
  ColourModel colours(max_qx, max_qy, num_points, colour_levels, per_px);
  colours.set_copy_modes(copy_modes);

  uint32_t previous_qx = 0, previous_qy = 0;
  for (size_t i = 0; i < num_points; ++i) {
    if constexpr (Coder::kDecoding) {
      if (coder.failed()) return;
      points.emplace_back();
    }
    QuantizedPoint& p = points[i];
    const auto where = static_cast<size_t>(
        uint64_t{previous_qx} * kRowStepContexts / (uint64_t{max_qx} + 1));
    const uint32_t dy = row_step[where].Code(coder, p.qy - previous_qy);
    if (dy > max_qy - previous_qy) coder.Fail("a point lies below the image");
    p.qy = previous_qy + std::min(dy, max_qy - previous_qy);
    if (i > 0 && dy == 0) {
      const uint32_t dx = column_step.Code(coder, p.qx - previous_qx);
      if (dx > max_qx - previous_qx)
        coder.Fail("a point lies right of the image");
      p.qx = previous_qx + std::min(dx, max_qx - previous_qx);
    } else {
      const uint32_t qx = column.Code(coder, p.qx);
      if (qx > max_qx) coder.Fail("a point lies right of the image");
      p.qx = std::min(qx, max_qx);
    }
    colours.Code(coder, points, i);
    previous_qx = p.qx;
    previous_qy = p.qy;
  }
}


}  // namespace parsimony::io::internal

#endif  // PARSIMONY_IO_POINT_MODEL_H_
