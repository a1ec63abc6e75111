// The residual layer of a .dpp file (format version 3, io/dpp_format.h):
// what the points' triangulation leaves of the image, as quantized 8 x 8 DCT
// blocks, added to the points' rendering by the decoder.
//
// Why a layer of another kind: a piecewise-linear triangulation at about two
// bytes a point cannot hold a photograph's texture at these budgets (8 KB buy
// about 3800 points for Kodak's 393,216 pixels; docs/BENCHMARKS.md). A few
// hundred points carry the smooth shading and the strongest edges, and the
// DCT blocks carry the rest, which is what transform codecs do well. The
// encoder (scheduler/dpp_sizing.h) only adds the layer where it scores
// better than more points: emoji and cliparts keep points only.
//
// The residual is in YCbCr (BT.601 full range, as JPEG): luma at full size,
// the two chroma planes (colour images only) at half size each way. Each
// plane is cut into 8 x 8 blocks (the last ones padded by repeating the edge);
// coefficient (u, v) of a block's orthonormal DCT-II is quantized with the
// step q (1 + kResidualFrequencySlope (u + v)), q the plane's step (below), and
// decodes to index x step; the decoder then smooths each plane across block
// borders (by more at coarser steps; dpp_residual.cc, Deblock). Coefficients
// are coded in zigzag order up to the block's last nonzero one (see
// dpp_residual.cc for the contexts).
#ifndef PARSIMONY_IO_DPP_RESIDUAL_H_
#define PARSIMONY_IO_DPP_RESIDUAL_H_

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/status.h"

namespace parsimony::io {

// How much coarser the quantizer is per unit of u + v: the eye (and SSIM)
// care less about fine detail, and at these rates it would cost most.
inline constexpr double kResidualFrequencySlope = 0.15;
// Quantizer steps are stored as one byte c each, the step being 2^(c / 32)
// levels (1 to 250): neighbouring steps 2.2 % apart, so that a layer can fill
// what a budget leaves to within about 2 % at any rate (integer steps were
// 20 % apart at step 5, and a 64 KB file could not land in its window).
inline constexpr int kMaxResidualCode = 255;
inline double ResidualStep(int code) { return std::exp2(code / 32.0); }
// The largest |index| a coefficient may take (a DCT-II of 8-bit differences
// stays below 8 x 255 x 2; the step is at least 1).
inline constexpr int kMaxResidualIndex = 4095;

struct ResidualPlane {
  int width = 0;  // px
  int height = 0;
  // Block b's coefficients (blocks in raster order, BlocksX() a row), in
  // zigzag order, are coefficients[start[b], start[b + 1]); those after the
  // block's last nonzero one are left out, so that memory follows what the
  // file codes rather than the image's size.
  std::vector<uint32_t> start;
  std::vector<int16_t> coefficients;

  int BlocksX() const { return (width + 7) / 8; }
  int BlocksY() const { return (height + 7) / 8; }
};

struct ResidualLayer {
  // The quantizer steps of luma and chroma, as codes in [0,
  // kMaxResidualCode] (ResidualStep).
  int luma_code = 0;
  int chroma_code = 0;
  // None (no layer), one (a gray image: luma) or three (Y, Cb, Cr).
  std::vector<ResidualPlane> planes;

  bool empty() const { return planes.empty(); }
};

// The layer's DCT before quantization, so that an encoder trying several
// steps transforms once.
struct ResidualTransform {
  struct Plane {
    int width = 0, height = 0;
    std::vector<float> coefficients;  // 64 a block, blocks in raster order, zigzag
  };
  std::vector<Plane> planes;  // as ResidualLayer.planes
};

// The transform of what takes `base` (the points as the decoder renders
// them at scale 1) toward `image`; both 8-bit, the same size, 1 (gray) or 3
// (BGR) channels alike. Deterministic.
ResidualTransform TransformResidual(const cv::Mat& image, const cv::Mat& base);

// The layer of `transform` at these step codes, each in [0, kMaxResidualCode].
ResidualLayer QuantizeResidual(const ResidualTransform& transform, int luma_code,
                               int chroma_code);

// QuantizeResidual(TransformResidual(image, base), luma_code, chroma_code).
ResidualLayer MakeResidualLayer(const cv::Mat& image, const cv::Mat& base, int luma_code,
                                int chroma_code);

// `base` (8-bit, 1 or 3 channels: the points rendered at any scale) with the
// layer of a width x height image added, resampled to base's size (bilinear)
// when the scale is not 1. A gray base with a colour layer comes back BGR.
// An empty layer returns `base` as it is.
cv::Mat AddResidual(const cv::Mat& base, const ResidualLayer& layer);

namespace internal {

// The layer's bytes in a version 3 file (after the points' payload): the two
// steps, the plane count, then the range-coded coefficients.
std::string EncodeResidual(const ResidualLayer& layer);

// Decodes what EncodeResidual wrote for a width x height image; an error
// string (empty on success) says what is wrong. Allocates at most about
// 4 KB per byte of `data`, whatever the size the header claims.
std::string DecodeResidual(const uint8_t* data, size_t size, int width, int height,
                           ResidualLayer* layer);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_DPP_RESIDUAL_H_
