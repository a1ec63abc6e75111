// Raster input and output with limits. Every image Parsimony reads comes
// through LoadImage or DecodeImage, which turn anything a file can do wrong
// into a one-line Status and hand the models an 8-bit cv::Mat they need not
// question: 1 or 3 channels, no alpha, no 16-bit, no zero-size.
#ifndef PARSIMONY_IO_IMAGE_H_
#define PARSIMONY_IO_IMAGE_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/status.h"

namespace parsimony::io {

struct ImageLoadOptions {
  // Largest accepted width * height. Checked from the file header before
  // decoding for PNG, JPEG, BMP, PNM/PAM, TIFF, WebP and GIF (so a small
  // "decompression bomb" never allocates its pixels) and after decoding for
  // the other formats. Range: > 0. The default is 100 megapixels (~300 MB as
  // 8-bit BGR). At most 2^30, the most OpenCV's decoders allocate.
  int64_t max_pixels = 100'000'000;
  // Largest accepted file size in bytes, checked before the file is read.
  // Range: 1 to 2^31 - 1 (OpenCV decodes from an int-indexed buffer).
  int64_t max_file_bytes = int64_t{1} << 30;
  // Channel layout of LoadedImage::pixels.
  enum class Color {
    kKeep,  // CV_8UC1 for gray sources, CV_8UC3 (BGR) for colour ones
    kGray,  // always CV_8UC1 (colour converted with ITU-R BT.601 weights)
    kBgr,   // always CV_8UC3 (gray replicated)
  };
  // See Color.
  Color color = Color::kKeep;
  // A JPEG that libjpeg decodes only with warnings (truncated, corrupt scan
  // data, no end marker) is refused as damaged unless this is set; then what
  // decodes is used (the missing part grey) and LoadedImage::warnings says so.
  bool accept_damaged = false;

  // OK, or kInvalidArgument naming the field, its value and the rule.
  Status Check() const;
};

struct LoadedImage {
  // CV_8UC1 or CV_8UC3 (BGR), as asked for by ImageLoadOptions::color.
  // Transparent pixels are composited over white (what a viewer shows);
  // 16-bit samples are scaled by 255 / 65535 and rounded; floating-point
  // samples (PFM, HDR, float TIFF) are clamped to [0, 1] and scaled by 255.
  cv::Mat pixels;
  // Size of the image in pixels (after the EXIF orientation of a JPEG is
  // applied); equal to pixels.cols and pixels.rows.
  int width = 0;
  int height = 0;
  // Channels as decoded, before conversion: 1 gray, 3 colour, 4 with alpha
  // (OpenCV decodes gray + alpha as 4 channels).
  int channels = 0;
  // Bits per sample as decoded, before conversion: 8, 16 or 32 (float).
  // Palette and 1/2/4-bit PNGs decode to 8.
  int bit_depth = 0;
  // Container format recognised from the signature: "PNG", "JPEG", "BMP",
  // "TIFF", "WebP", "PNM", "PFM", "JPEG 2000", "Sun raster", "Radiance HDR".
  std::string format;
  // What the caller should tell the user although the image loaded (a
  // damaged JPEG accepted by ImageLoadOptions::accept_damaged); each names
  // the file.
  std::vector<std::string> warnings;
};

// Reads and decodes the image file at `path`; `options` is checked first.
// Errors (each message names the file and says what to do):
//   kNotFound           no such file;
//   kInvalidArgument    invalid options, `path` is a directory, or a format
//                       this build cannot decode (GIF, OpenEXR);
//   kDataLoss           an empty file, an unrecognised signature (the message
//                       lists the accepted formats), zero width or height,
//                       data that cannot be decoded (corrupt or truncated),
//                       a damaged JPEG (unless accept_damaged);
//   kResourceExhausted  more than max_pixels pixels or max_file_bytes bytes;
//   kFailedPrecondition the file cannot be opened (permissions).
// Nothing is printed: what the image libraries say is part of the message.
// Thread-safe.
StatusOr<LoadedImage> LoadImage(const std::string& path,
                                const ImageLoadOptions& options = {});

// As LoadImage, from the bytes of an image file held in memory;
// `name_for_messages` stands for the file in error messages.
StatusOr<LoadedImage> DecodeImage(const std::vector<uint8_t>& bytes,
                                  const std::string& name_for_messages,
                                  const ImageLoadOptions& options = {});

// Encodes `image` as PNG and writes it with WriteFileAtomically. `image` must
// be non-empty, CV_8U or CV_16U, with 1 (gray), 3 (BGR) or 4 (BGRA) channels;
// otherwise kInvalidArgument. Write errors as in WriteFileAtomically.
Status WritePng(const std::string& path, const cv::Mat& image);

namespace internal {

// What the first bytes of an image file say, without decoding it.
struct ImageHeader {
  // Format name as in LoadedImage::format, plus "GIF" and "OpenEXR"; empty
  // when the signature is not recognised.
  std::string format;
  // Width and height from the header; unset when this format's header is not
  // parsed or does not state them (e.g. a JPEG whose height comes from a DNL
  // marker). `truncated` is set when the header ends before its size fields.
  std::optional<int64_t> width;
  std::optional<int64_t> height;
  bool truncated = false;
};

// Recognises the format of `size` bytes at `data` and, for PNG, JPEG, BMP,
// PNM/PAM, TIFF, WebP and GIF, reads the image size from the header. Reads
// only within [data, data + size).
ImageHeader ReadImageHeader(const uint8_t* data, size_t size);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_IMAGE_H_
