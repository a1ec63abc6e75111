#include "io/dpp_format.h"

#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "io/file_util.h"

namespace parsimony::io {
namespace internal {

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  static const std::array<uint32_t, 256> kTable = [] {
    std::array<uint32_t, 256> table{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    return table;
  }();
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) {
    crc = kTable[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  }
  return ~crc;
}

namespace {

// ---------------------------------------------------------------------------
// Adaptive binary range coder (the carry-propagating coder of LZMA).
// ---------------------------------------------------------------------------

// Probabilities are of a 0 bit, in units of 2^-16: finer than LZMA's 2^-11
// because many decisions here (a unary prefix that almost always stops at the
// same length) are nearly certain, and each costs -log2(p) bits.
constexpr int kProbBits = 16;
constexpr uint32_t kProbOne = 1u << kProbBits;
// The clamp (probabilities within [2^-7, 1 - 2^-7]) keeps a nearly certain
// decision from becoming free, which bounds how many points a payload byte
// can hold (kMaxPointsPerPayloadByte) and so what a crafted file of a given
// size can make the decoder allocate. It costs under 0.1% in size.
constexpr uint32_t kProbMin = 512;
constexpr uint32_t kProbMax = kProbOne - kProbMin;
constexpr uint32_t kTopValue = 1u << 24;
// Adaptation slows from 1/2 to 1/2^kMaxShift as a context sees more bits:
// roughly the Krichevsky-Trofimov estimate while a context is young (most are,
// in a file of a few thousand points), then an exponential forgetting window
// that follows the statistics across the image.
constexpr int kMaxShift = 7;

int FloorLog2(uint64_t v) {  // v >= 1
  int n = 0;
  while (v >>= 1) ++n;
  return n;
}

struct BitModel {
  uint32_t p0 = kProbOne / 2;
  uint32_t seen = 0;

  void Update(int bit) {
    const int shift = std::min(kMaxShift, FloorLog2(seen + 2));
    if (seen < 255) ++seen;
    if (bit == 0) {
      p0 += (kProbOne - p0) >> shift;
    } else {
      p0 -= p0 >> shift;
    }
    p0 = std::clamp(p0, kProbMin, kProbMax);
  }
};

class RangeEncoder {
 public:
  static constexpr bool kDecoding = false;

  // Codes `bit` and returns it (the decoder's Bit returns what it decoded, so
  // that the modelling below is written once for both directions).
  int Bit(BitModel& model, int bit) {
    const uint32_t bound = (range_ >> kProbBits) * model.p0;
    if (bit == 0) {
      range_ = bound;
    } else {
      low_ += bound;
      range_ -= bound;
    }
    model.Update(bit);
    while (range_ < kTopValue) {
      range_ <<= 8;
      ShiftLow();
    }
    return bit;
  }

  // The encoder is only handed values in range.
  void Fail(const char* what) { LOG(FATAL) << "dpp encoder: " << what; }

  std::string Finish() {
    for (int i = 0; i < 5; ++i) ShiftLow();
    // The first byte is the initial cache, always 0 (the coded interval never
    // carries past 1.0); the decoder does not need it.
    CHECK(!out_.empty() && out_[0] == 0);
    return out_.substr(1);
  }

 private:
  // Emits the top byte of low_, holding back runs of 0xFF bytes until it is
  // known whether a carry will ripple through them.
  void ShiftLow() {
    if (static_cast<uint32_t>(low_) < 0xFF000000u || (low_ >> 32) != 0) {
      const auto carry = static_cast<uint8_t>(low_ >> 32);
      uint8_t byte = cache_;
      do {
        out_.push_back(static_cast<char>(static_cast<uint8_t>(byte + carry)));
        byte = 0xFF;
      } while (--pending_ != 0);
      cache_ = static_cast<uint8_t>(low_ >> 24);
    }
    ++pending_;
    low_ = (low_ & 0x00FFFFFFu) << 8;
  }

  uint64_t low_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  uint8_t cache_ = 0;
  uint64_t pending_ = 1;
  std::string out_;
};

class RangeDecoder {
 public:
  static constexpr bool kDecoding = true;

  RangeDecoder(const uint8_t* data, size_t size) : data_(data), size_(size) {
    for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | NextByte();
  }

  // Decodes a bit; `bit` (what an encoder would code) is ignored.
  int Bit(BitModel& model, int /*bit*/) {
    const uint32_t bound = (range_ >> kProbBits) * model.p0;
    int bit;
    if (code_ < bound) {
      range_ = bound;
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      bit = 1;
    }
    model.Update(bit);
    while (range_ < kTopValue) {
      range_ <<= 8;
      code_ = (code_ << 8) | NextByte();
    }
    return bit;
  }

  // Records the first structural error; decoding goes on harmlessly until the
  // caller next looks at failed().
  void Fail(const char* what) {
    if (error_ == nullptr) error_ = what;
  }
  bool failed() const { return error_ != nullptr || overrun(); }
  const char* error() const {
    return error_ != nullptr ? error_ : "it ends before the last point";
  }

  // A valid payload is consumed exactly, and the code value stays inside the
  // coded interval; anything else means the payload was not written by the
  // encoder.
  bool EndedCleanly() const { return pos_ == size_ && code_ < range_; }
  size_t position() const { return std::min(pos_, size_); }

 private:
  bool overrun() const { return pos_ > size_; }
  uint8_t NextByte() {
    if (pos_ < size_) return data_[pos_++];
    pos_ = size_ + 1;  // past the end: reads as 0 and is reported
    return 0;
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  uint32_t code_ = 0;
  uint32_t range_ = 0xFFFFFFFFu;
  const char* error_ = nullptr;
};

// ---------------------------------------------------------------------------
// Binarizations with adaptive contexts.
// ---------------------------------------------------------------------------

// An integer in [0, max_value], Exp-Golomb style: n = floor(log2(v + 1)) in
// unary (one context per position; the stop bit is left out at the largest n
// possible), then the n bits of v + 1 below its leading one, high to low. The
// top two of those bits have binary-tree contexts (they shape the distribution
// within an octave); the rest one context per (n, position).
class UintModel {
 public:
  explicit UintModel(uint32_t max_value)
      : max_value_(max_value),
        max_n_(FloorLog2(uint64_t{max_value} + 1)),
        prefix_(max_n_ + 1),
        mantissa_(max_n_ + 1) {
    for (int n = 0; n <= max_n_; ++n) mantissa_[n].resize(3 + n);
  }

  template <typename Coder>
  uint32_t Code(Coder& coder, uint32_t value) {
    const uint64_t u = uint64_t{value} + 1;
    const int want_n = FloorLog2(u);
    int n = 0;
    while (n < max_n_ && coder.Bit(prefix_[n], n < want_n ? 1 : 0)) ++n;
    std::vector<BitModel>& m = mantissa_[n];
    uint64_t v = 1;
    for (int i = n - 1; i >= 0; --i) {
      const int depth = n - 1 - i;  // 0 for the bit below the leading one
      BitModel& model = depth < 2
                            ? m[(v & ((1u << depth) - 1)) + (1u << depth) - 1]
                            : m[3 + i];
      v = (v << 1) | static_cast<uint64_t>(coder.Bit(model, (u >> i) & 1));
    }
    if (v - 1 > max_value_) {
      coder.Fail("a value exceeds its field's range");
      return max_value_;
    }
    return static_cast<uint32_t>(v - 1);
  }

 private:
  uint32_t max_value_;
  int max_n_;
  std::vector<BitModel> prefix_;
  std::vector<std::vector<BitModel>> mantissa_;
};

// A colour residual in [-128, 127] (a difference mod 256): zero flag, sign,
// magnitude - 1.
class ResidualModel {
 public:
  template <typename Coder>
  int Code(Coder& coder, int value) {
    if (coder.Bit(zero_, value != 0 ? 1 : 0) == 0) return 0;
    const int negative = coder.Bit(sign_, value < 0 ? 1 : 0);
    const int magnitude =
        1 + static_cast<int>(magnitude_.Code(
                coder, static_cast<uint32_t>(std::abs(value) - 1)));
    return negative ? -magnitude : magnitude;
  }

 private:
  BitModel zero_;
  BitModel sign_;
  UintModel magnitude_{127};
};

// A number of `bits` bits, high to low; the top kTreeBits with binary-tree
// contexts (so that the model can learn an uneven distribution over coarse
// intervals), the rest one context per position.
class FixedWidthModel {
 public:
  static constexpr int kTreeBits = 5;

  explicit FixedWidthModel(int bits)
      : bits_(bits), tree_(size_t{1} << kTreeBits), low_(bits) {}

  template <typename Coder>
  uint32_t Code(Coder& coder, uint32_t value) {
    uint32_t v = 0;
    for (int i = bits_ - 1; i >= 0; --i) {
      const int depth = bits_ - 1 - i;
      BitModel& model =
          depth < kTreeBits ? tree_[(v | (1u << depth)) - 1] : low_[i];
      v = (v << 1) | static_cast<uint32_t>(coder.Bit(model, (value >> i) & 1));
    }
    return v;
  }

 private:
  int bits_;
  std::vector<BitModel> tree_;
  std::vector<BitModel> low_;
};

// ---------------------------------------------------------------------------
// The point model.
// ---------------------------------------------------------------------------

// A point on the 1/4 px grid.
struct QuantizedPoint {
  uint32_t qx = 0, qy = 0;
  std::array<uint8_t, 3> rgb{};

  bool operator<(const QuantizedPoint& o) const {
    if (qy != o.qy) return qy < o.qy;
    if (qx != o.qx) return qx < o.qx;
    return rgb < o.rgb;
  }
};

constexpr int kGridPerPx = 4;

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
int ActivityBucket(int v) {
  return std::min(kActivityBuckets - 1, FloorLog2(v + 1));
}

// Division rounded to the nearest integer (halves up), den > 0.
int64_t RoundDiv(int64_t num, int64_t den) {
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

  ColourModel(uint32_t max_qx, uint32_t max_qy, size_t num_points)
      : grid_(max_qx, max_qy, num_points) {}

  template <typename Coder>
  void Code(Coder& coder, std::vector<QuantizedPoint>& points, size_t i) {
    QuantizedPoint& p = points[i];

    // The nearest coded neighbours, by squared distance in grid units.
    struct Neighbour {
      uint64_t d2 = 0;
      int64_t dx = 0, dy = 0;
      uint32_t index = 0;
    };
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

    int green_residual = 0;
    for (const int c : kOrder) {
      std::array<int, kNumPredictors> guess{};
      std::array<bool, kNumPredictors> have{};
      guess[kPrevious] = i > 0 ? points[i - 1].rgb[c] : 128;
      have[kPrevious] = true;
      int spread = 0;
      if (num_near > 0) {
        // Weights 1 / (d^2 + 1 px^2), so coincident points do not swamp the
        // rest; at least 1, so far neighbours in a huge sparse image count.
        int64_t sum = 0, weights = 0;
        int lo = 255, hi = 0;
        for (int k = 0; k < std::min(num_near, kIdw); ++k) {
          const int64_t w = std::max<int64_t>(
              1,
              (int64_t{1} << 24) /
                  static_cast<int64_t>(near[k].d2 + kGridPerPx * kGridPerPx));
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
            std::clamp<int64_t>(RoundDiv(num, plane.denominator), 0, 255));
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
        with_green = std::clamp(plain + green_residual, 0, 255);
        const int64_t wa = (green_error_[c] + 1) * (green_error_[c] + 1);
        const int64_t wb = (plain_error_[c] + 1) * (plain_error_[c] + 1);
        prediction = static_cast<int>(
            RoundDiv(int64_t{plain} * wa + int64_t{with_green} * wb, wa + wb));
      }

      const int context =
          c == 1 ? ActivityBucket(spread)
                 : ActivityBucket((spread + 3 * std::abs(green_residual)) / 2);
      const int residual =
          residual_[c][context].Code(coder, Wrap(int{p.rgb[c]} - prediction));
      const int value = (prediction + residual) & 0xFF;
      if constexpr (Coder::kDecoding) p.rgb[c] = static_cast<uint8_t>(value);
      if (c == 1) green_residual = Wrap(value - prediction);

      for (int k = 0; k < kNumPredictors; ++k) {
        if (have[k]) Track(error_[c][k], value - guess[k]);
      }
      if (c != 1) {
        Track(green_error_[c], value - with_green);
        Track(plain_error_[c], value - plain);
      }
    }
    grid_.Add(p.qx, p.qy, static_cast<uint32_t>(i));
  }

 private:
  // The least-squares plane through the neighbours, evaluated at the point:
  // sum_k weight[k] * colour_k / denominator.
  struct Plane {
    bool ok = false;
    std::array<int64_t, kNearest> weight{};
    int64_t denominator = 1;
  };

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
  static void Track(int64_t& error, int difference) {
    error += std::abs(Wrap(difference)) - error / 16;
  }
  // x mod 256 into [-128, 127].
  static int Wrap(int x) { return ((x + 128) & 0xFF) - 128; }

  NeighbourGrid grid_;
  std::array<std::array<ResidualModel, kActivityBuckets>, 3> residual_{};
  std::array<std::array<int64_t, kNumPredictors>, 3> error_{};
  std::array<int64_t, 3> green_error_{};
  std::array<int64_t, 3> plain_error_{};
};

// Codes points[0, num_points) in raster order. When decoding, `points` starts
// empty and is filled as the points are decoded; decoding stops at the first
// structural error (coder.failed()).
template <typename Coder>
void CodePoints(Coder& coder, int width, int height, size_t num_points,
                std::vector<QuantizedPoint>& points) {
  const auto max_qx = static_cast<uint32_t>(width) * kGridPerPx;
  const auto max_qy = static_cast<uint32_t>(height) * kGridPerPx;
  // Whether the next point shares the row depends on how much of the row is
  // left after the previous one, so the row step is coded in contexts of
  // where the previous point lies, in eighths of the width.
  constexpr int kRowStepContexts = 8;
  std::vector<UintModel> row_step(kRowStepContexts, UintModel(max_qy));
  UintModel column_step(max_qx);
  FixedWidthModel column(FloorLog2(max_qx) + 1);
  ColourModel colours(max_qx, max_qy, num_points);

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

// ---------------------------------------------------------------------------
// Container.
// ---------------------------------------------------------------------------

constexpr char kMagic[4] = {'P', 'D', 'P', 'P'};
constexpr uint8_t kVersion = 1;
constexpr size_t kHeaderBytes = 17;
constexpr size_t kCrcBytes = 4;
constexpr int kMaxSide = 65535;
// Each point costs at least five coded decisions (row step, column, three
// colour zero flags) of at least -log2(1 - 2^-7) = 0.0113 bits each, and an
// L-byte payload that ends cleanly carries at most 8 L bits, so it holds at
// most ~141 L points; a larger count is corrupt (or crafted).
constexpr uint64_t kMaxPointsPerPayloadByte = 256;

void PutLe(std::string& out, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i)
    out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
uint64_t GetLe(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// OK, or the rule `image` breaks, starting with "PointImage.".
Status CheckPointImage(const PointImage& image) {
  for (const auto& [name, value] :
       {std::pair<const char*, int>{"width", image.width},
        {"height", image.height}}) {
    if (value < 1 || value > kMaxSide) {
      return InvalidArgument(std::string("PointImage.") + name + " = " +
                             std::to_string(value) + " is outside [1, 65535]");
    }
  }
  if (static_cast<int64_t>(image.points.size()) > kMaxDppPoints) {
    return InvalidArgument("PointImage.points has " +
                           std::to_string(image.points.size()) +
                           " points, more than the format's limit of 2^24");
  }
  for (size_t i = 0; i < image.points.size(); ++i) {
    const ColoredPoint& p = image.points[i];
    // Rounds to [0, 4 * size] on the 1/4 px grid.
    const auto on_grid = [](double v, int size) {
      return std::isfinite(v) && v * kGridPerPx > -0.5 &&
             v * kGridPerPx < size * kGridPerPx + 0.5;
    };
    if (!on_grid(p.x, image.width) || !on_grid(p.y, image.height)) {
      return InvalidArgument(
          "PointImage.points[" + std::to_string(i) + "] = (" +
          std::to_string(p.x) + ", " + std::to_string(p.y) +
          ") lies outside the image [0, " + std::to_string(image.width) +
          "] x [0, " + std::to_string(image.height) + "]");
    }
  }
  return Status::Ok();
}

}  // namespace
}  // namespace internal

using internal::QuotePath;

std::string EncodePointImage(const PointImage& image) {
  const Status valid = internal::CheckPointImage(image);
  CHECK(valid.ok()) << "EncodePointImage: " << valid.message();

  std::vector<internal::QuantizedPoint> points(image.points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const ColoredPoint& p = image.points[i];
    points[i].qx =
        static_cast<uint32_t>(std::llround(p.x * internal::kGridPerPx));
    points[i].qy =
        static_cast<uint32_t>(std::llround(p.y * internal::kGridPerPx));
    points[i].rgb = {p.r, p.g, p.b};
  }
  std::sort(points.begin(), points.end());

  internal::RangeEncoder encoder;
  internal::CodePoints(encoder, image.width, image.height, points.size(),
                       points);
  const std::string payload = encoder.Finish();

  std::string out(internal::kMagic, sizeof(internal::kMagic));
  out.push_back(static_cast<char>(internal::kVersion));
  internal::PutLe(out, static_cast<uint64_t>(image.width), 2);
  internal::PutLe(out, static_cast<uint64_t>(image.height), 2);
  internal::PutLe(out, points.size(), 4);
  internal::PutLe(out, payload.size(), 4);
  out += payload;
  internal::PutLe(
      out,
      internal::Crc32(reinterpret_cast<const uint8_t*>(out.data()), out.size()),
      4);
  return out;
}

StatusOr<PointImage> DecodePointImage(const std::string& bytes,
                                      const std::string& name_for_messages) {
  using internal::kCrcBytes;
  using internal::kHeaderBytes;
  const std::string prefix =
      "cannot read .dpp file " + QuotePath(name_for_messages) + ": ";
  const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
  const size_t size = bytes.size();

  if (size == 0) {
    return DataLoss(prefix +
                    "the file is empty; pass a .dpp file written by "
                    "parsimony's DPP compression");
  }
  const size_t magic_bytes = std::min(size, sizeof(internal::kMagic));
  if (bytes.compare(0, magic_bytes, internal::kMagic, magic_bytes) != 0) {
    return DataLoss(prefix +
                    "not a .dpp file (it does not start with "
                    "\"PDPP\"); pass a file written by parsimony's "
                    "DPP compression");
  }
  if (size >= 5 && data[4] != internal::kVersion) {
    if (data[4] > internal::kVersion) {
      return InvalidArgument(
          prefix + "written by a newer parsimony (format version " +
          std::to_string(data[4]) +
          ", this build reads version 1); read it with a newer parsimony");
    }
    return DataLoss(prefix +
                    "format version 0 does not exist; the file is "
                    "corrupt, re-create it");
  }
  if (size < kHeaderBytes + kCrcBytes) {
    return DataLoss(prefix + "the file is truncated (" + std::to_string(size) +
                    " bytes, fewer than the " +
                    std::to_string(kHeaderBytes + kCrcBytes) +
                    " of an empty image); re-create or re-copy it");
  }
  const auto width = static_cast<int>(internal::GetLe(data + 5, 2));
  const auto height = static_cast<int>(internal::GetLe(data + 7, 2));
  const uint64_t count = internal::GetLe(data + 9, 4);
  const uint64_t payload_bytes = internal::GetLe(data + 13, 4);
  if (width == 0 || height == 0) {
    return DataLoss(prefix + "the header gives a size of " +
                    std::to_string(width) + " x " + std::to_string(height) +
                    " px; the file is corrupt, re-create it");
  }
  if (count > static_cast<uint64_t>(kMaxDppPoints)) {
    return DataLoss(prefix + "the header gives " + std::to_string(count) +
                    " points, more than the format's limit of 2^24; the file "
                    "is corrupt, re-create it");
  }
  const uint64_t expected = kHeaderBytes + payload_bytes + kCrcBytes;
  if (size != expected) {
    if (size < expected) {
      return DataLoss(prefix + "the file is truncated (" +
                      std::to_string(size) + " bytes, its header announces " +
                      std::to_string(expected) + "); re-create or re-copy it");
    }
    return DataLoss(prefix + "the file has " + std::to_string(size - expected) +
                    " unexpected bytes after its end at byte " +
                    std::to_string(expected) + "; re-create or re-copy it");
  }
  const uint32_t stored_crc =
      static_cast<uint32_t>(internal::GetLe(data + size - kCrcBytes, 4));
  const uint32_t crc = internal::Crc32(data, size - kCrcBytes);
  if (crc != stored_crc) {
    return DataLoss(prefix +
                    "the checksum does not match (the file is "
                    "corrupt); re-create or re-copy it");
  }
  if (count > internal::kMaxPointsPerPayloadByte * payload_bytes) {
    return DataLoss(prefix + "the header gives " + std::to_string(count) +
                    " points, more than " + std::to_string(payload_bytes) +
                    " bytes of point data can hold; the file is corrupt, "
                    "re-create it");
  }

  std::vector<internal::QuantizedPoint> points;
  // Grows as points decode: a crafted count costs memory only once the payload
  // actually yields the points.
  points.reserve(std::min<uint64_t>(count, 1u << 16));
  internal::RangeDecoder decoder(data + kHeaderBytes, payload_bytes);
  internal::CodePoints(decoder, width, height, count, points);
  if (decoder.failed() || !decoder.EndedCleanly()) {
    const std::string what = decoder.failed()
                                 ? decoder.error()
                                 : "it does not end where its length says";
    return DataLoss(prefix + "the point data is corrupt (" + what +
                    ", near point " + std::to_string(points.size()) + " of " +
                    std::to_string(count) + "); re-create the file");
  }

  PointImage image;
  image.width = width;
  image.height = height;
  image.points.reserve(points.size());
  for (const internal::QuantizedPoint& q : points) {
    image.points.push_back({q.qx / double{internal::kGridPerPx},
                            q.qy / double{internal::kGridPerPx}, q.rgb[0],
                            q.rgb[1], q.rgb[2]});
  }
  return image;
}

Status WritePointImage(const std::string& path, const PointImage& image) {
  const Status valid = internal::CheckPointImage(image);
  if (!valid.ok()) {
    return InvalidArgument("cannot write .dpp file " + QuotePath(path) + ": " +
                           valid.message());
  }
  return WriteFileAtomically(path, EncodePointImage(image));
}

StatusOr<PointImage> ReadPointImage(const std::string& path) {
  StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  return DecodePointImage(*bytes, path);
}

}  // namespace parsimony::io
