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
#include "io/point_model.h"
#include "io/range_coder.h"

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
// Container.
// ---------------------------------------------------------------------------

constexpr char kMagic[4] = {'P', 'D', 'P', 'P'};
// Version 2 adds two header bytes, the colour step and the position grid,
// and colours that copy a neighbour's (io/point_model.h). Version 1 files
// still decode.
// Version 3 adds the residual layer (io/dpp_residual.h) and its length.
constexpr uint8_t kVersion = 3;
size_t HeaderBytes(int version) { return version >= 3 ? 23 : version >= 2 ? 19 : 17; }
bool ValidPositionsPerPx(int n) { return n == 1 || n == 2 || n == 4; }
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
  if (!ValidPositionsPerPx(image.positions_per_px)) {
    return InvalidArgument("PointImage.positions_per_px = " +
                           std::to_string(image.positions_per_px) + " is not 1, 2 or 4");
  }
  if (image.colour_step < 1 || image.colour_step > kMaxColourStep) {
    return InvalidArgument("PointImage.colour_step = " + std::to_string(image.colour_step) +
                           " is outside [1, " + std::to_string(kMaxColourStep) + "]");
  }
  if (static_cast<int64_t>(image.points.size()) > kMaxDppPoints) {
    return InvalidArgument("PointImage.points has " +
                           std::to_string(image.points.size()) +
                           " points, more than the format's limit of 2^24");
  }
  for (size_t i = 0; i < image.points.size(); ++i) {
    const ColoredPoint& p = image.points[i];
    // Rounds to [0, g size] on the grid of g positions per px.
    const int g = image.positions_per_px;
    const auto on_grid = [g](double v, int size) {
      return std::isfinite(v) && v * g > -0.5 && v * g < size * g + 0.5;
    };
    if (!on_grid(p.x, image.width) || !on_grid(p.y, image.height)) {
      return InvalidArgument(
          "PointImage.points[" + std::to_string(i) + "] = (" +
          std::to_string(p.x) + ", " + std::to_string(p.y) +
          ") lies outside the image [0, " + std::to_string(image.width) +
          "] x [0, " + std::to_string(image.height) + "]");
    }
  }
  const ResidualLayer& r = image.residual;
  if (!r.empty()) {
    if ((r.planes.size() != 1 && r.planes.size() != 3) || r.planes[0].width != image.width ||
        r.planes[0].height != image.height || r.luma_code < 0 ||
        r.luma_code > kMaxResidualCode || r.chroma_code < 0 ||
        r.chroma_code > kMaxResidualCode) {
      return InvalidArgument("PointImage.residual was not made for a " +
                             std::to_string(image.width) + " x " +
                             std::to_string(image.height) + " image by MakeResidualLayer");
    }
  }
  return Status::Ok();
}

}  // namespace
}  // namespace internal

using internal::QuotePath;

std::string EncodePointImage(const PointImage& image) {
  return internal::EncodePointImage(image, image.residual.empty() ? 2 : 3);
}

std::string internal::EncodePointImage(const PointImage& image, int version) {
  const Status valid = internal::CheckPointImage(image);
  CHECK(valid.ok()) << "EncodePointImage: " << valid.message();
  CHECK(version == 3 || (version == 2 && image.residual.empty()) ||
        (version == 1 && image.residual.empty() && image.colour_step == 1 &&
         image.positions_per_px == 4))
      << "EncodePointImage: version " << version << " cannot hold colour step "
      << image.colour_step << " and " << image.positions_per_px << " positions per px";
  const int g = image.positions_per_px;

  std::vector<internal::QuantizedPoint> points(image.points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const ColoredPoint& p = image.points[i];
    points[i].qx =
        static_cast<uint32_t>(std::llround(p.x * g));
    points[i].qy =
        static_cast<uint32_t>(std::llround(p.y * g));
    const int step = image.colour_step;
    points[i].rgb = {static_cast<uint8_t>(p.r / step), static_cast<uint8_t>(p.g / step),
                     static_cast<uint8_t>(p.b / step)};
  }
  std::sort(points.begin(), points.end());

  internal::RangeEncoder encoder;
  internal::CodePoints(encoder, image.width, image.height, points.size(),
                       ColourLevels(image.colour_step), g, /*copy_modes=*/version >= 2, points);
  const std::string payload = encoder.Finish();
  const std::string residual =
      version >= 3 ? internal::EncodeResidual(image.residual) : std::string();

  std::string out(internal::kMagic, sizeof(internal::kMagic));
  out.push_back(static_cast<char>(version));
  internal::PutLe(out, static_cast<uint64_t>(image.width), 2);
  internal::PutLe(out, static_cast<uint64_t>(image.height), 2);
  internal::PutLe(out, points.size(), 4);
  internal::PutLe(out, payload.size(), 4);
  if (version >= 2) {
    out.push_back(static_cast<char>(image.colour_step));
    out.push_back(static_cast<char>(g));
  }
  if (version >= 3) internal::PutLe(out, residual.size(), 4);
  out += payload;
  out += residual;
  internal::PutLe(
      out,
      internal::Crc32(reinterpret_cast<const uint8_t*>(out.data()), out.size()),
      4);
  return out;
}

StatusOr<PointImage> DecodePointImage(const std::string& bytes,
                                      const std::string& name_for_messages) {
  using internal::kCrcBytes;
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
  if (size >= 5 && (data[4] == 0 || data[4] > internal::kVersion)) {
    if (data[4] > internal::kVersion) {
      return InvalidArgument(
          prefix + "written by a newer parsimony (format version " +
          std::to_string(data[4]) +
          ", this build reads versions 1 to 3); read it with a newer parsimony");
    }
    return DataLoss(prefix +
                    "format version 0 does not exist; the file is "
                    "corrupt, re-create it");
  }
  const int version = size >= 5 ? data[4] : 1;
  const size_t header_bytes = internal::HeaderBytes(version);
  if (size < header_bytes + kCrcBytes) {
    return DataLoss(prefix + "the file is truncated (" + std::to_string(size) +
                    " bytes, fewer than the " +
                    std::to_string(header_bytes + kCrcBytes) +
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
  const uint64_t residual_bytes = version >= 3 ? internal::GetLe(data + 19, 4) : 0;
  const uint64_t expected = header_bytes + payload_bytes + residual_bytes + kCrcBytes;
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

  const int colour_step = version >= 2 ? data[17] : 1;
  if (colour_step < 1 || colour_step > kMaxColourStep) {
    return DataLoss(prefix + "the header gives a colour step of " + std::to_string(colour_step) +
                    ", outside [1, " + std::to_string(kMaxColourStep) +
                    "]; the file is corrupt, re-create it");
  }
  const int per_px = version >= 2 ? data[18] : 4;
  if (!internal::ValidPositionsPerPx(per_px)) {
    return DataLoss(prefix + "the header gives " + std::to_string(per_px) +
                    " positions per px, not 1, 2 or 4; the file is corrupt, re-create it");
  }
  std::vector<internal::QuantizedPoint> points;
  // Grows as points decode: a crafted count costs memory only once the payload
  // actually yields the points.
  points.reserve(std::min<uint64_t>(count, 1u << 16));
  internal::RangeDecoder decoder(data + header_bytes, payload_bytes);
  internal::CodePoints(decoder, width, height, count, ColourLevels(colour_step), per_px,
                       /*copy_modes=*/version >= 2, points);
  if (decoder.failed() || !decoder.EndedCleanly()) {
    const std::string what = decoder.failed()
                                 ? decoder.error()
                                 : "it does not end where its length says";
    return DataLoss(prefix + "the point data is corrupt (" + what +
                    ", near point " + std::to_string(points.size()) + " of " +
                    std::to_string(count) + "); re-create the file");
  }

  PointImage image;
  if (version >= 3) {
    const std::string problem = internal::DecodeResidual(
        data + header_bytes + payload_bytes, residual_bytes, width, height, &image.residual);
    if (!problem.empty()) {
      return DataLoss(prefix + problem + "; the file is corrupt, re-create it");
    }
  }
  image.width = width;
  image.height = height;
  image.colour_step = colour_step;
  image.positions_per_px = per_px;
  image.points.reserve(points.size());
  for (const internal::QuantizedPoint& q : points) {
    image.points.push_back({q.qx / double(per_px), q.qy / double(per_px),
                            ColourOfIndex(q.rgb[0], colour_step),
                            ColourOfIndex(q.rgb[1], colour_step),
                            ColourOfIndex(q.rgb[2], colour_step)});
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
