// The entropy coder of the .dpp format (io/dpp_format.h): an adaptive
// binary range coder and the binarizations its fields use. Internal to io/.
#ifndef PARSIMONY_IO_RANGE_CODER_H_
#define PARSIMONY_IO_RANGE_CODER_H_

#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace parsimony::io::internal {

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
// So every decision costs at least -log2(1 - 2^-7) = 0.0113 bits, and a
// payload that ends cleanly holds at most 8 / 0.0113 decisions a byte: what
// a decoder checks a claimed count against before it allocates.
constexpr uint64_t kMaxDecisionsPerByte = 708;
constexpr uint32_t kTopValue = 1u << 24;
// Adaptation slows from 1/2 to 1/2^kMaxShift as a context sees more bits:
// roughly the Krichevsky-Trofimov estimate while a context is young (most are,
// in a file of a few thousand points), then an exponential forgetting window
// that follows the statistics across the image.
constexpr int kMaxShift = 7;

inline int FloorLog2(uint64_t v) {  // v >= 1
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

// A coder that writes nothing: it adds up what each decision would cost under
// its model's probability now, in 1/16 bit, and leaves the model as it is.
// An encoder prices its alternatives with it; the decoder never needs it.
class CostCoder {
 public:
  static constexpr bool kDecoding = false;

  int Bit(const BitModel& model, int bit) {
    static const std::array<uint16_t, 256> kCost = [] {
      std::array<uint16_t, 256> cost{};
      for (int i = 0; i < 256; ++i) {
        cost[i] = static_cast<uint16_t>(std::lround(-16 * std::log2((i + 0.5) / 256)));
      }
      return cost;
    }();
    const uint32_t p = bit == 0 ? model.p0 : kProbOne - model.p0;
    bits += kCost[p >> 8];
    return bit;
  }
  void Fail(const char* /*what*/) {}

  uint32_t bits = 0;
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


}  // namespace parsimony::io::internal

#endif  // PARSIMONY_IO_RANGE_CODER_H_
