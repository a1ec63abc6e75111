#include "io/dpp_residual.h"

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <utility>

#include "io/range_coder.h"

namespace parsimony::io {
namespace {

using internal::BitModel;
using internal::UintModel;

// Scan position -> row-major index in the 8 x 8 block (JPEG's zigzag).
const std::array<int, 64>& ZigZag() {
  static const std::array<int, 64> table = [] {
    std::array<int, 64> t{};
    int i = 0;
    for (int s = 0; s < 15; ++s) {
      for (int k = 0; k <= s; ++k) {
        const int u = s % 2 == 0 ? s - k : k;  // row
        const int v = s - u;
        if (u < 8 && v < 8) t[i++] = 8 * u + v;
      }
    }
    return t;
  }();
  return table;
}

// Contexts by frequency band: the antidiagonals u + v, the high ones merged
// (few coefficients there survive quantization).
constexpr int kBands = 9;
int BandOf(int scan) {
  const int natural = ZigZag()[scan];
  return std::min(kBands - 1, natural / 8 + natural % 8);
}

double StepOf(int code, int natural) {
  return ResidualStep(code) * (1 + kResidualFrequencySlope * (natural / 8 + natural % 8));
}

// BT.601 full range, as JPEG; differences only, so no offsets.
cv::Vec3f ToYcc(const cv::Vec3f& bgr) {
  const float b = bgr[0], g = bgr[1], r = bgr[2];
  return {0.299f * r + 0.587f * g + 0.114f * b, -0.168736f * r - 0.331264f * g + 0.5f * b,
          0.5f * r - 0.418688f * g - 0.081312f * b};
}
cv::Vec3f ToBgr(float y, float cb, float cr) {
  return {y + 1.772f * cb, y - 0.344136f * cb - 0.714136f * cr, y + 1.402f * cr};
}

// The DCT of each 8 x 8 block of `plane` (the last ones padded by repeating
// the edge), 64 coefficients a block in zigzag order.
ResidualTransform::Plane TransformPlane(const cv::Mat& plane) {
  ResidualTransform::Plane out;
  out.width = plane.cols;
  out.height = plane.rows;
  const int bx_count = (plane.cols + 7) / 8, by_count = (plane.rows + 7) / 8;
  cv::Mat padded;
  cv::copyMakeBorder(plane, padded, 0, by_count * 8 - plane.rows, 0, bx_count * 8 - plane.cols,
                     cv::BORDER_REPLICATE);
  const std::array<int, 64>& zz = ZigZag();
  out.coefficients.resize(size_t{64} * bx_count * by_count);
  cv::Mat block;
  float* o = out.coefficients.data();
  for (int by = 0; by < by_count; ++by) {
    for (int bx = 0; bx < bx_count; ++bx, o += 64) {
      cv::dct(padded(cv::Rect(8 * bx, 8 * by, 8, 8)), block);
      const float* d = block.ptr<float>();
      for (int i = 0; i < 64; ++i) o[i] = d[zz[i]];
    }
  }
  return out;
}

ResidualPlane QuantizePlane(const ResidualTransform::Plane& plane, int step) {
  ResidualPlane out;
  out.width = plane.width;
  out.height = plane.height;
  const std::array<int, 64>& zz = ZigZag();
  std::array<double, 64> inverse_step;
  for (int i = 0; i < 64; ++i) inverse_step[i] = 1 / StepOf(step, zz[i]);
  const size_t blocks = plane.coefficients.size() / 64;
  out.start.reserve(blocks + 1);
  out.start.push_back(0);
  std::array<int16_t, 64> scan{};
  for (size_t b = 0; b < blocks; ++b) {
    const float* d = plane.coefficients.data() + 64 * b;
    int end = 0;
    for (int i = 0; i < 64; ++i) {
      // Rounding toward zero by 0.18 of a step: a coefficient just past
      // half a step costs its bits and buys little.
      const double k = std::floor(std::abs(d[i]) * inverse_step[i] + 0.5 - 0.18);
      const int index = static_cast<int>(std::clamp(k, 0.0, double{kMaxResidualIndex}));
      scan[i] = static_cast<int16_t>(d[i] < 0 ? -index : index);
      if (index != 0) end = i + 1;
    }
    out.coefficients.insert(out.coefficients.end(), scan.begin(), scan.begin() + end);
    out.start.push_back(static_cast<uint32_t>(out.coefficients.size()));
  }
  return out;
}

cv::Mat ReconstructPlane(const ResidualPlane& plane, int step) {
  cv::Mat padded(plane.BlocksY() * 8, plane.BlocksX() * 8, CV_32F, cv::Scalar(0));
  const std::array<int, 64>& zz = ZigZag();
  std::array<double, 64> steps;  // by scan position
  for (int i = 0; i < 64; ++i) steps[i] = StepOf(step, zz[i]);
  cv::Mat block(8, 8, CV_32F);
  for (int by = 0; by < plane.BlocksY(); ++by) {
    for (int bx = 0; bx < plane.BlocksX(); ++bx) {
      const size_t b = static_cast<size_t>(by) * plane.BlocksX() + bx;
      if (plane.start[b] == plane.start[b + 1]) continue;
      block.setTo(0);
      for (uint32_t j = plane.start[b]; j < plane.start[b + 1]; ++j) {
        const int i = static_cast<int>(j - plane.start[b]);
        block.at<float>(zz[i] / 8, zz[i] % 8) =
            static_cast<float>(plane.coefficients[j] * steps[i]);
      }
      cv::idct(block, padded(cv::Rect(8 * bx, 8 * by, 8, 8)));
    }
  }
  return padded(cv::Rect(0, 0, plane.width, plane.height)).clone();
}

// Smooths a reconstructed plane across its block borders: coarse steps
// leave jumps there that are not in the image (the points carry the image's
// edges). Each border pair p0 | q0 moves toward (p1 + 2 p0 + q0) / 4 and
// (p0 + 2 q0 + q1) / 4 by step / 32, at most all the way: fine steps keep
// the texture that crosses borders.
// On Kodak 02, 07, 09 and 12 at 2, 4 and 16 KB: SSIM +0.002 to +0.03 (at
// 4 KB +0.005 to +0.030); a fixed full weight lost up to 0.004 at 16 KB,
// moving p1 and q1 too changed nothing.
void Deblock(cv::Mat& plane, double step) {
  const float w = static_cast<float>(std::min(step / 32, 1.0));
  const auto filter = [w](float p1, float& p0, float& q0, float q1) {
    const float a = (p1 + 2 * p0 + q0) / 4, b = (p0 + 2 * q0 + q1) / 4;
    p0 += w * (a - p0);
    q0 += w * (b - q0);
  };
  for (int y = 0; y < plane.rows; ++y) {
    float* r = plane.ptr<float>(y);
    for (int x = 8; x + 1 < plane.cols; x += 8) filter(r[x - 2], r[x - 1], r[x], r[x + 1]);
  }
  for (int y = 8; y + 1 < plane.rows; y += 8) {
    const float* p1 = plane.ptr<float>(y - 2);
    float* p0 = plane.ptr<float>(y - 1);
    float* q0 = plane.ptr<float>(y);
    const float* q1 = plane.ptr<float>(y + 1);
    for (int x = 0; x < plane.cols; ++x) filter(p1[x], p0[x], q0[x], q1[x]);
  }
}

cv::Size ChromaSize(int width, int height) { return {(width + 1) / 2, (height + 1) / 2}; }

// The contexts of one kind of plane (luma, or the two chroma planes).
struct PlaneModels {
  // By how many of the left and upper blocks code anything (0-2).
  std::array<BitModel, 3> nonempty;
  std::vector<UintModel> last = std::vector<UintModel>(3, UintModel(63));
  // By band and how many of the left and upper blocks' same coefficient are
  // nonzero.
  std::array<std::array<BitModel, 3>, kBands> significant;
  std::array<BitModel, kBands> sign;
  std::vector<UintModel> magnitude =
      std::vector<UintModel>(3 * kBands, UintModel(kMaxResidualIndex - 1));
};

// Codes (or decodes into) `plane`, whose width and height are set; written
// once for both directions as io/point_model.h's CodePoints is. `Plane` is
// const ResidualPlane when encoding.
template <typename Coder, typename Plane>
void CodePlane(Coder& coder, PlaneModels& m, Plane& plane) {
  const int bx_count = plane.BlocksX();
  // The previous and the current row of blocks, dense, in scan order.
  std::vector<std::array<int16_t, 64>> above(bx_count), row(bx_count);
  std::vector<uint8_t> above_nonempty(bx_count, 0), row_nonempty(bx_count, 0);
  if constexpr (Coder::kDecoding) plane.start.assign(1, 0);
  for (int by = 0; by < plane.BlocksY(); ++by) {
    for (int bx = 0; bx < bx_count; ++bx) {
      if constexpr (Coder::kDecoding) {
        if (coder.failed()) return;
      }
      const size_t b = static_cast<size_t>(by) * bx_count + bx;
      std::array<int16_t, 64>& scan = row[bx];
      scan.fill(0);
      int end = 0;
      if constexpr (!Coder::kDecoding) {
        end = static_cast<int>(plane.start[b + 1] - plane.start[b]);
        std::copy(plane.coefficients.begin() + plane.start[b],
                  plane.coefficients.begin() + plane.start[b + 1], scan.begin());
      }
      const bool has_left = bx > 0, has_up = by > 0;
      const int block_context =
          (has_left && row_nonempty[bx - 1]) + (has_up && above_nonempty[bx]);
      const int nonempty = coder.Bit(m.nonempty[block_context], end > 0 ? 1 : 0);
      row_nonempty[bx] = static_cast<uint8_t>(nonempty);
      if (nonempty) {
        const int last =
            static_cast<int>(m.last[block_context].Code(coder, static_cast<uint32_t>(end - 1)));
        for (int i = 0; i <= last; ++i) {
          const int band = BandOf(i);
          const int context = (has_left && row[bx - 1][i] != 0) + (has_up && above[bx][i] != 0);
          const int value = scan[i];
          const int significant =
              i == last ? 1 : coder.Bit(m.significant[band][context], value != 0 ? 1 : 0);
          if (!significant) {
            scan[i] = 0;
            continue;
          }
          const int negative = coder.Bit(m.sign[band], value < 0 ? 1 : 0);
          const int magnitude =
              1 + static_cast<int>(m.magnitude[3 * band + context].Code(
                      coder, static_cast<uint32_t>(std::abs(value) - 1)));
          scan[i] = static_cast<int16_t>(negative ? -magnitude : magnitude);
        }
        if constexpr (Coder::kDecoding) {
          plane.coefficients.insert(plane.coefficients.end(), scan.begin(),
                                    scan.begin() + last + 1);
        }
      }
      if constexpr (Coder::kDecoding) {
        plane.start.push_back(static_cast<uint32_t>(plane.coefficients.size()));
      }
    }
    std::swap(above, row);
    std::swap(above_nonempty, row_nonempty);
  }
}

template <typename Coder, typename Layer>
void CodePlanes(Coder& coder, Layer& layer) {
  PlaneModels luma, chroma;
  for (size_t p = 0; p < layer.planes.size(); ++p) {
    CodePlane(coder, p == 0 ? luma : chroma, layer.planes[p]);
  }
}

std::vector<ResidualPlane> EmptyPlanes(int width, int height, int count) {
  std::vector<ResidualPlane> planes(count);
  for (int p = 0; p < count; ++p) {
    const cv::Size size = p == 0 ? cv::Size(width, height) : ChromaSize(width, height);
    planes[p].width = size.width;
    planes[p].height = size.height;
  }
  return planes;
}

}  // namespace

ResidualTransform TransformResidual(const cv::Mat& image, const cv::Mat& base) {
  CHECK(image.size() == base.size() && image.type() == base.type() && image.depth() == CV_8U &&
        (image.channels() == 1 || image.channels() == 3));
  ResidualTransform t;
  cv::Mat a, b;
  image.convertTo(a, CV_32F);
  base.convertTo(b, CV_32F);
  const cv::Mat difference = a - b;
  if (image.channels() == 1) {
    t.planes.push_back(TransformPlane(difference));
    return t;
  }
  std::array<cv::Mat, 3> ycc;
  for (cv::Mat& m : ycc) m.create(image.size(), CV_32F);
  for (int y = 0; y < image.rows; ++y) {
    const cv::Vec3f* d = difference.ptr<cv::Vec3f>(y);
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3f v = ToYcc(d[x]);
      for (int c = 0; c < 3; ++c) ycc[c].ptr<float>(y)[x] = v[c];
    }
  }
  t.planes.push_back(TransformPlane(ycc[0]));
  for (int c = 1; c < 3; ++c) {
    cv::Mat half;
    cv::resize(ycc[c], half, ChromaSize(image.cols, image.rows), 0, 0, cv::INTER_AREA);
    t.planes.push_back(TransformPlane(half));
  }
  return t;
}

ResidualLayer QuantizeResidual(const ResidualTransform& transform, int luma_code,
                               int chroma_code) {
  CHECK(luma_code >= 0 && luma_code <= kMaxResidualCode && chroma_code >= 0 &&
        chroma_code <= kMaxResidualCode);
  ResidualLayer layer;
  layer.luma_code = luma_code;
  layer.chroma_code = chroma_code;
  for (size_t p = 0; p < transform.planes.size(); ++p) {
    layer.planes.push_back(QuantizePlane(transform.planes[p], p == 0 ? luma_code : chroma_code));
  }
  return layer;
}

ResidualLayer MakeResidualLayer(const cv::Mat& image, const cv::Mat& base, int luma_code,
                                int chroma_code) {
  return QuantizeResidual(TransformResidual(image, base), luma_code, chroma_code);
}

cv::Mat AddResidual(const cv::Mat& base, const ResidualLayer& layer) {
  if (layer.empty()) return base;
  CHECK(base.depth() == CV_8U && (base.channels() == 1 || base.channels() == 3));
  const int width = layer.planes[0].width, height = layer.planes[0].height;
  std::vector<cv::Mat> planes;
  for (size_t p = 0; p < layer.planes.size(); ++p) {
    const int code = p == 0 ? layer.luma_code : layer.chroma_code;
    cv::Mat plane = ReconstructPlane(layer.planes[p], code);
    Deblock(plane, ResidualStep(code));
    if (plane.size() != cv::Size(width, height)) {
      cv::resize(plane, plane, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    }
    if (plane.size() != base.size()) {
      cv::resize(plane, plane, base.size(), 0, 0, cv::INTER_LINEAR);
    }
    planes.push_back(std::move(plane));
  }
  if (planes.size() == 1 && base.channels() == 1) {
    cv::Mat b, out;
    base.convertTo(b, CV_32F);
    const cv::Mat sum = b + planes[0];
    sum.convertTo(out, CV_8U);  // rounds and saturates
    return out;
  }
  cv::Mat colour = base;
  if (base.channels() == 1) cv::cvtColor(base, colour, cv::COLOR_GRAY2BGR);
  cv::Mat out(base.size(), CV_8UC3);
  const bool chroma = planes.size() == 3;
  for (int y = 0; y < out.rows; ++y) {
    const float* luma = planes[0].ptr<float>(y);
    const float* cb = chroma ? planes[1].ptr<float>(y) : nullptr;
    const float* cr = chroma ? planes[2].ptr<float>(y) : nullptr;
    const cv::Vec3b* in = colour.ptr<cv::Vec3b>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x) {
      const cv::Vec3f d =
          chroma ? ToBgr(luma[x], cb[x], cr[x]) : cv::Vec3f(luma[x], luma[x], luma[x]);
      for (int k = 0; k < 3; ++k) o[x][k] = cv::saturate_cast<uint8_t>(in[x][k] + d[k]);
    }
  }
  return out;
}

namespace internal {

std::string EncodeResidual(const ResidualLayer& layer) {
  CHECK(layer.planes.size() == 1 || layer.planes.size() == 3);
  std::string out;
  out.push_back(static_cast<char>(layer.luma_code));
  out.push_back(static_cast<char>(layer.chroma_code));
  out.push_back(static_cast<char>(layer.planes.size()));
  RangeEncoder encoder;
  CodePlanes(encoder, layer);
  return out + encoder.Finish();
}

std::string DecodeResidual(const uint8_t* data, size_t size, int width, int height,
                           ResidualLayer* layer) {
  if (size < 3) return "the residual layer is shorter than its 3-byte header";
  layer->luma_code = data[0];
  layer->chroma_code = data[1];
  const int count = data[2];
  if (count != 1 && count != 3) {
    return "the residual layer has " + std::to_string(count) + " planes, not 1 or 3";
  }
  layer->planes = EmptyPlanes(width, height, count);
  // Each block costs at least one coded decision.
  uint64_t blocks = 0;
  for (const ResidualPlane& p : layer->planes) blocks += uint64_t(p.BlocksX()) * p.BlocksY();
  if (blocks > internal::kMaxDecisionsPerByte * uint64_t{size}) {
    return "the residual layer is too short for the image's " + std::to_string(blocks) +
           " blocks";
  }
  RangeDecoder decoder(data + 3, size - 3);
  CodePlanes(decoder, *layer);
  if (decoder.failed()) {
    return std::string("the residual layer is corrupt (") + decoder.error() + ")";
  }
  if (!decoder.EndedCleanly()) return "the residual layer does not end where its length says";
  return "";
}

}  // namespace internal
}  // namespace parsimony::io
