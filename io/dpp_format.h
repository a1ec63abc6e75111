// The compressed point format (.dpp) of the DPP image-compression model
// (models/dpp): an image as coloured points whose Delaunay triangulation, each
// triangle interpolating its vertices' colours, reproduces it. The decoder
// re-triangulates, so only the points and their colours are stored.
//
// Layout (integers little-endian):
//   offset  size  field
//        0     4  magic "PDPP"
//        4     1  format version V, 1, 2 or 3
//        5     2  width in pixels, 1 to 65535
//        7     2  height in pixels, 1 to 65535
//        9     4  point count, 0 to 2^24
//       13     4  payload length L in bytes
//       17     1  (V = 2 only) colour step s, 1 to 64; version 1 means s = 1
//       18     1  (V = 2 only) positions per px g: 1, 2 or 4; version 1: 4
//       19     4  (V = 3 only) residual layer length R in bytes
//        H     L  payload: the points, entropy coded (see below); H = 17, 19
//                 or 23
//    H + L     R  (V = 3 only) the residual layer (io/dpp_residual.h)
//  H + L + R   4  CRC-32 (IEEE 802.3, as zlib's crc32) of bytes [0, H + L + R)
//
// Version 3 is version 2 with a residual layer: DCT blocks that the decoder
// adds to the points' rendering, for photographs (io/dpp_residual.h). A file
// without one is written as version 2, byte for byte as before.
//
// Payload. Coordinates are quantized to a grid of 1/g px: qx = round(g x) in
// [0, g width], qy = round(g y) in [0, g height]; each halving of g saves
// about two bits a point. Each 8-bit colour channel c
// is stored as its index floor(c / s), and decodes to the middle of its step,
// min(255, s index + s / 2): exact for s = 1. A coarser step is for small
// files: an emoji at 2 KB spends about 60 % of its bytes on colours, and
// errors of a few levels are far below what so few points leave.
// Points are coded in raster order of (qy, qx): the row step qy - qy_prev,
// then qx - qx_prev within the same row or qx itself on a new row, then the
// colour channels (green, red, blue), each as its difference (mod 256) from a
// prediction made from the points already coded: a blend of the previous
// point's colour, an inverse-distance average of the 3 nearest coded points
// and a least-squares plane through the 6 nearest, weighted by how well each
// has predicted lately; red and blue may add green's residual. Numbers are
// binarized Exp-Golomb style and every binary decision is coded by an
// adaptive binary range coder, with a probability per field, bit position and
// local colour activity. Sizes measured for 3000 points on 512 x 512: about
// 1.54 bytes per point for the positions; about 3.0 bytes per point in all for
// a smooth image, 4.1 for colours sampled from a photograph.
#ifndef PARSIMONY_IO_DPP_FORMAT_H_
#define PARSIMONY_IO_DPP_FORMAT_H_

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/status.h"
#include "io/dpp_residual.h"

namespace parsimony::io {

// One vertex of the triangulation: a position in pixel units (engine/README.md
// conventions: x right, y down, the image spans [0, width] x [0, height]) and
// an 8-bit RGB colour.
struct ColoredPoint {
  double x = 0;  // in [0, width], px
  double y = 0;  // in [0, height], px
  uint8_t r = 0, g = 0, b = 0;
};

// The largest colour step.
inline constexpr int kMaxColourStep = 64;

// Index and colour for a colour step (see the layout above).
inline int ColourLevels(int step) { return 255 / step + 1; }
inline uint8_t ColourOfIndex(int index, int step) {
  return static_cast<uint8_t>(std::min(255, index * step + step / 2));
}

struct PointImage {
  // Image size in pixels, each 1 to 65535.
  int width = 0;
  int height = 0;
  // Colours are stored on steps of this many levels, 1 (exact) to
  // kMaxColourStep; see the layout above.
  int colour_step = 1;
  // Positions are stored on a grid of 1 / positions_per_px px: 4, 2 or 1.
  int positions_per_px = 4;
  // At most kMaxDppPoints points, in any order; duplicates are kept.
  std::vector<ColoredPoint> points;
  // Added to the points' rendering (io/dpp_residual.h); empty in most files.
  ResidualLayer residual;
};

// The largest point count a .dpp file may hold (2^24).
inline constexpr int64_t kMaxDppPoints = int64_t{1} << 24;

// Encodes `image` as the bytes of a .dpp file, colours on its colour step
// (floor(c / s)). Positions are rounded to the nearest multiple of
// 1 / positions_per_px px (at 4, an error of at most 1/8 px per coordinate).
// Preconditions (CHECKed; WritePointImage reports them as a Status instead):
// width and height in [1, 65535], positions_per_px 1, 2 or 4, colour_step in
// [1, 64], at most kMaxDppPoints points, every x finite and rounding into
// [0, width] (at 4 positions per px, x in (-1/8, width + 1/8)), likewise y.
// Deterministic: the bytes do not depend on the order of `image.points`.
// Thread-safe.
std::string EncodePointImage(const PointImage& image);

// Decodes the bytes of a .dpp file; `name_for_messages` stands for the file in
// error messages. The points come back in raster order (by y, then x, then
// colour) at their quantized positions (multiples of 1 / positions_per_px).
// Errors, each a one-line message naming the file and saying what to do:
//   kDataLoss         not a .dpp file (wrong magic), truncated, trailing
//                     bytes after the checksum, a checksum mismatch, or a
//                     header or payload that breaks the format's rules (zero
//                     or absurd size, a count above 2^24 or more points than
//                     the payload can hold, coordinates outside the image, a
//                     residual layer too short for the image's blocks);
//   kInvalidArgument  a format version this build does not read (a file
//                     written by a newer parsimony).
// Never reads outside `bytes`. Memory is O(point count), and the count is
// checked against the payload length before anything is allocated (a payload
// byte holds at most 256 points), so a corrupt or crafted count cannot make
// it allocate more than about 12 KB per byte of input; a residual layer
// allocates at most about 4 KB per byte of it (io/dpp_residual.h).
// Thread-safe.
StatusOr<PointImage> DecodePointImage(const std::string& bytes,
                                      const std::string& name_for_messages);

// Checks `image` against EncodePointImage's preconditions (kInvalidArgument
// naming `path`, the field and the rule), encodes it and writes it with
// WriteFileAtomically (whose errors it returns). Thread-safe.
Status WritePointImage(const std::string& path, const PointImage& image);

// Reads the .dpp file at `path`: ReadFile's errors, then DecodePointImage's.
// Thread-safe.
StatusOr<PointImage> ReadPointImage(const std::string& path);

namespace internal {

// EncodePointImage in format `version`: 3 (what EncodePointImage writes with
// a residual layer), 2 (without one) or 1 (colour step 1 only, no colour
// copies), for tests of reading old files.
std::string EncodePointImage(const PointImage& image, int version);

// CRC-32 of `size` bytes at `data`: reflected polynomial 0xEDB88320, initial
// value and final XOR 0xFFFFFFFF (zlib's crc32; "123456789" -> 0xCBF43926).
// `crc` continues a previous call's result.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_DPP_FORMAT_H_
