#include "io/image.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <mutex>
#include <sstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "io/file_util.h"
#include "io/image_codecs.h"

namespace parsimony::io {
namespace internal {
namespace {

uint32_t Be16(const uint8_t* p) { return (uint32_t{p[0]} << 8) | p[1]; }
uint32_t Be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
         (uint32_t{p[2]} << 8) | p[3];
}
uint32_t Le16(const uint8_t* p) { return (uint32_t{p[1]} << 8) | p[0]; }
uint32_t Le24(const uint8_t* p) {
  return (uint32_t{p[2]} << 16) | (uint32_t{p[1]} << 8) | p[0];
}
uint32_t Le32(const uint8_t* p) {
  return (uint32_t{p[3]} << 24) | (uint32_t{p[2]} << 16) |
         (uint32_t{p[1]} << 8) | p[0];
}

bool StartsWith(const uint8_t* data, size_t size, const char* magic, size_t n) {
  return size >= n && std::memcmp(data, magic, n) == 0;
}

// PNG: the IHDR chunk must come first (PNG spec 5.6), so its fields sit at
// fixed offsets.
void ParsePng(const uint8_t* d, size_t size, ImageHeader* h) {
  if (size < 24) {
    h->truncated = true;
    return;
  }
  if (std::memcmp(d + 12, "IHDR", 4) != 0)
    return;  // corrupt; the decoder says so
  h->width = Be32(d + 16);
  h->height = Be32(d + 20);
}

// JPEG: walk the marker segments up to the first SOFn (ITU T.81 B.2.2),
// which holds the frame size. A height of 0 means a DNL marker after the
// first scan defines it, so it is left to the decoder.
void ParseJpeg(const uint8_t* d, size_t size, ImageHeader* h) {
  size_t pos = 2;
  while (true) {
    if (pos >= size) {
      h->truncated = true;
      return;
    }
    if (d[pos] != 0xFF)
      return;  // not at a marker: corrupt, left to the decoder
    while (pos < size && d[pos] == 0xFF) ++pos;  // fill bytes
    if (pos >= size) {
      h->truncated = true;
      return;
    }
    const uint8_t marker = d[pos++];
    if (marker == 0xD8 || marker == 0x01 ||
        (marker >= 0xD0 && marker <= 0xD7)) {
      continue;  // stand-alone markers have no length
    }
    if (marker == 0xD9 || marker == 0xDA) return;  // EOI or scan before any SOF
    if (pos + 2 > size) {
      h->truncated = true;
      return;
    }
    const uint32_t length = Be16(d + pos);
    if (length < 2) return;
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 &&
                     marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (pos + 7 > size) {
        h->truncated = true;
        return;
      }
      const uint32_t height = Be16(d + pos + 3);
      h->width = Be16(d + pos + 5);
      if (height != 0) h->height = height;
      return;
    }
    pos += length;
  }
}

// BMP: BITMAPCOREHEADER (12 bytes, 16-bit sizes) or BITMAPINFOHEADER and
// later (32-bit signed sizes; a negative height means top-down rows).
void ParseBmp(const uint8_t* d, size_t size, ImageHeader* h) {
  if (size < 18) {
    h->truncated = true;
    return;
  }
  const uint32_t dib_size = Le32(d + 14);
  if (dib_size == 12) {
    if (size < 22) {
      h->truncated = true;
      return;
    }
    h->width = Le16(d + 18);
    h->height = Le16(d + 20);
    return;
  }
  if (size < 26) {
    h->truncated = true;
    return;
  }
  const auto width = static_cast<int32_t>(Le32(d + 18));
  const auto height = static_cast<int32_t>(Le32(d + 22));
  if (width >= 0) h->width = width;
  h->height = height < 0 ? -int64_t{height} : int64_t{height};
}

// Netpbm P1-P6 and PFM: whitespace-separated ASCII tokens after the magic,
// '#' comments to the end of the line; width then height. PAM (P7): header
// lines "WIDTH n" and "HEIGHT n" up to "ENDHDR".
void ParsePnm(const uint8_t* d, size_t size, ImageHeader* h) {
  const size_t end = std::min<size_t>(size, 4096);
  size_t pos = 2;
  auto next_token = [&](std::string* token) {
    token->clear();
    while (pos < end) {
      const char c = static_cast<char>(d[pos]);
      if (c == '#') {
        while (pos < end && d[pos] != '\n' && d[pos] != '\r') ++pos;
      } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' ||
                 c == '\f') {
        ++pos;
      } else {
        break;
      }
    }
    while (pos < end && !std::isspace(d[pos]) && d[pos] != '#') {
      if (token->size() < 32) *token += static_cast<char>(d[pos]);
      ++pos;
    }
    return !token->empty() && pos < size;  // a size must be followed by more
  };
  auto to_number = [](const std::string& t) -> std::optional<int64_t> {
    if (t.empty() || t.size() > 12) return std::nullopt;
    int64_t v = 0;
    for (const char c : t) {
      if (c < '0' || c > '9') return std::nullopt;
      v = v * 10 + (c - '0');
    }
    return v;
  };
  std::string token;
  if (d[1] == '7') {
    while (next_token(&token) && token != "ENDHDR") {
      if (token == "WIDTH" || token == "HEIGHT") {
        const bool is_width = token == "WIDTH";
        if (!next_token(&token)) break;
        (is_width ? h->width : h->height) = to_number(token);
      }
      if (h->width && h->height) return;
    }
    if (pos >= size) h->truncated = true;
    return;
  }
  if (!next_token(&token)) {
    h->truncated = pos >= size;
    return;
  }
  const std::optional<int64_t> width = to_number(token);
  if (!next_token(&token)) {
    h->truncated = pos >= size;
    return;
  }
  const std::optional<int64_t> height = to_number(token);
  if (width && height) {
    h->width = width;
    h->height = height;
  }
}

// TIFF: ImageWidth (256) and ImageLength (257) in the first IFD, SHORT or
// LONG (TIFF 6.0 section 2). BigTIFF is recognised but not parsed.
void ParseTiff(const uint8_t* d, size_t size, ImageHeader* h) {
  const bool le = d[0] == 'I';
  auto u16 = [&](size_t at) { return le ? Le16(d + at) : Be16(d + at); };
  auto u32 = [&](size_t at) { return le ? Le32(d + at) : Be32(d + at); };
  if (u16(2) != 42) return;  // BigTIFF (43)
  if (size < 8) {
    h->truncated = true;
    return;
  }
  const size_t ifd = u32(4);
  if (ifd + 2 > size) {
    h->truncated = true;
    return;
  }
  const uint32_t count = u16(ifd);
  for (uint32_t i = 0; i < count; ++i) {
    const size_t entry = ifd + 2 + 12 * size_t{i};
    if (entry + 12 > size) {
      h->truncated = true;
      return;
    }
    const uint32_t tag = u16(entry);
    const uint32_t type = u16(entry + 2);
    if (tag != 256 && tag != 257) continue;
    std::optional<int64_t> value;
    if (type == 3) value = u16(entry + 8);
    if (type == 4) value = u32(entry + 8);
    (tag == 256 ? h->width : h->height) = value;
    if (h->width && h->height) return;
  }
}

// WebP: the first chunk is VP8 (lossy, RFC 6386 9.1), VP8L (lossless,
// 14-bit sizes minus one) or VP8X (extended, 24-bit canvas size minus one).
void ParseWebp(const uint8_t* d, size_t size, ImageHeader* h) {
  if (size < 30) {
    h->truncated = true;
    return;
  }
  const uint8_t* chunk = d + 12;
  const uint8_t* data = d + 20;
  if (std::memcmp(chunk, "VP8 ", 4) == 0) {
    if (data[3] != 0x9D || data[4] != 0x01 || data[5] != 0x2A) return;
    h->width = Le16(data + 6) & 0x3FFF;
    h->height = Le16(data + 8) & 0x3FFF;
  } else if (std::memcmp(chunk, "VP8L", 4) == 0) {
    if (data[0] != 0x2F) return;
    const uint32_t bits = Le32(data + 1);
    h->width = (bits & 0x3FFF) + 1;
    h->height = ((bits >> 14) & 0x3FFF) + 1;
  } else if (std::memcmp(chunk, "VP8X", 4) == 0) {
    h->width = Le24(data + 4) + 1;
    h->height = Le24(data + 7) + 1;
  }
}

void ParseGif(const uint8_t* d, size_t size, ImageHeader* h) {
  if (size < 10) {
    h->truncated = true;
    return;
  }
  h->width = Le16(d + 6);
  h->height = Le16(d + 8);
}

bool IsPnmMagic(const uint8_t* d, size_t size) {
  if (size < 3 || d[0] != 'P') return false;
  const bool netpbm = d[1] >= '1' && d[1] <= '7';
  const bool pfm = d[1] == 'F' || d[1] == 'f';
  return (netpbm || pfm) && std::isspace(d[2]);
}

}  // namespace

ImageHeader ReadImageHeader(const uint8_t* d, size_t size) {
  ImageHeader h;
  if (StartsWith(d, size, "\x89PNG\r\n\x1a\n", 8)) {
    h.format = "PNG";
    ParsePng(d, size, &h);
  } else if (StartsWith(d, size, "\xFF\xD8\xFF", 3)) {
    h.format = "JPEG";
    ParseJpeg(d, size, &h);
  } else if (StartsWith(d, size, "BM", 2)) {
    h.format = "BMP";
    ParseBmp(d, size, &h);
  } else if (IsPnmMagic(d, size)) {
    h.format = d[1] == 'F' || d[1] == 'f' ? "PFM" : "PNM";
    ParsePnm(d, size, &h);
  } else if (StartsWith(d, size, "II*\0", 4) ||
             StartsWith(d, size, "MM\0*", 4) ||
             StartsWith(d, size, "II+\0", 4) ||
             StartsWith(d, size, "MM\0+", 4)) {
    h.format = "TIFF";
    ParseTiff(d, size, &h);
  } else if (size >= 12 && StartsWith(d, size, "RIFF", 4) &&
             std::memcmp(d + 8, "WEBP", 4) == 0) {
    h.format = "WebP";
    ParseWebp(d, size, &h);
  } else if (StartsWith(d, size, "GIF87a", 6) ||
             StartsWith(d, size, "GIF89a", 6)) {
    h.format = "GIF";
    ParseGif(d, size, &h);
  } else if (StartsWith(d, size, "\0\0\0\x0cjP  \r\n\x87\n", 12) ||
             StartsWith(d, size, "\xFF\x4F\xFF\x51", 4)) {
    h.format = "JPEG 2000";
  } else if (StartsWith(d, size, "\x59\xA6\x6A\x95", 4)) {
    h.format = "Sun raster";
  } else if (StartsWith(d, size, "#?RADIANCE", 10) ||
             StartsWith(d, size, "#?RGBE", 6)) {
    h.format = "Radiance HDR";
  } else if (StartsWith(d, size, "\x76\x2F\x31\x01", 4)) {
    h.format = "OpenEXR";
  }
  return h;
}

}  // namespace internal

namespace {

using internal::QuotePath;

// OpenCV's decoders refuse more pixels than this (CV_IO_MAX_IMAGE_PIXELS),
// and would then call the file corrupt.
constexpr int64_t kOpenCvMaxPixels = int64_t{1} << 30;

constexpr char kAcceptedFormats[] =
    "PNG, JPEG, BMP, TIFF, WebP, PNM (PBM/PGM/PPM/PAM), PFM, JPEG 2000, "
    "Sun raster, Radiance HDR";

// A file extension OpenCV knows each format by; used to ask the build
// whether it has the codec (cv::haveImageWriter: OpenCV has no reader query
// that works on a buffer, and its readers and writers come in pairs).
const char* ExtensionOf(const std::string& format) {
  if (format == "PNG") return ".png";
  if (format == "JPEG") return ".jpg";
  if (format == "BMP") return ".bmp";
  if (format == "PNM") return ".pnm";
  if (format == "PFM") return ".pfm";
  if (format == "TIFF") return ".tif";
  if (format == "WebP") return ".webp";
  if (format == "GIF") return ".gif";
  if (format == "JPEG 2000") return ".jp2";
  if (format == "Sun raster") return ".ras";
  if (format == "Radiance HDR") return ".hdr";
  if (format == "OpenEXR") return ".exr";
  return ".unknown";
}

std::string HexPrefix(const uint8_t* data, size_t size) {
  std::string out;
  for (size_t i = 0; i < std::min<size_t>(size, 8); ++i) {
    char buf[4];
    std::snprintf(buf, sizeof(buf), "%s%02x", i ? " " : "", data[i]);
    out += buf;
  }
  return out;
}

// Zero-size and pixel-limit checks shared by the header and the decoded
// image, so a format without a parsed header gets the same messages.
Status CheckSize(const std::string& prefix, const std::string& format,
                 int64_t width, int64_t height,
                 const ImageLoadOptions& options) {
  const std::string size =
      std::to_string(width) + " x " + std::to_string(height);
  if (width <= 0 || height <= 0) {
    return DataLoss(
        prefix + "the " + format + " image is " + size +
        " pixels, it has no pixels; the file is damaged, re-export it");
  }
  // Header sizes are below 2^32 each, so the product fits in 64 unsigned
  // bits but not always in int64_t.
  const uint64_t pixels =
      static_cast<uint64_t>(width) * static_cast<uint64_t>(height);
  if (pixels > static_cast<uint64_t>(options.max_pixels)) {
    return ResourceExhausted(
        prefix + "the " + format + " image is " + size + " = " +
        std::to_string(pixels) +
        " pixels, more than ImageLoadOptions.max_pixels (" +
        std::to_string(options.max_pixels) + "); downscale it" +
        (options.max_pixels < kOpenCvMaxPixels ? " or raise ImageLoadOptions.max_pixels"
                                               : " (OpenCV decodes at most 2^30 pixels)"));
  }
  if (width > INT_MAX || height > INT_MAX) {
    return ResourceExhausted(prefix + "the " + format + " image is " + size +
                             " pixels, wider or taller than OpenCV can hold (" +
                             std::to_string(INT_MAX) + "); downscale it");
  }
  return Status::Ok();
}

// Any depth to 8 bits as documented on LoadedImage::pixels.
StatusOr<cv::Mat> ToEightBit(const cv::Mat& m, const std::string& prefix) {
  cv::Mat out;
  switch (m.depth()) {
    case CV_8U:
      return m;
    case CV_16U:
      m.convertTo(out, CV_8U, 255.0 / 65535.0);  // rounds to nearest
      return out;
    case CV_32F:
    case CV_64F:
      m.convertTo(out, CV_8U, 255.0);  // saturates: clamps to [0, 1]
      return out;
    default:
      return InvalidArgument(
          prefix + "its samples are signed or 32-bit integers, " +
          "which Parsimony does not read; convert it to 8- or " + "16-bit PNG");
  }
}

// Composites the last channel as alpha over white, in integer arithmetic
// rounded to nearest: c' = (c a + 255 (255 - a)) / 255.
cv::Mat CompositeOnWhite(const cv::Mat& m) {
  const int colour_channels = m.channels() - 1;
  cv::Mat out(m.rows, m.cols, CV_8UC(colour_channels));
  for (int y = 0; y < m.rows; ++y) {
    const uint8_t* src = m.ptr<uint8_t>(y);
    uint8_t* dst = out.ptr<uint8_t>(y);
    for (int x = 0; x < m.cols; ++x) {
      const uint32_t a = src[colour_channels];
      for (int c = 0; c < colour_channels; ++c) {
        dst[c] =
            static_cast<uint8_t>((src[c] * a + 255 * (255 - a) + 127) / 255);
      }
      src += m.channels();
      dst += colour_channels;
    }
  }
  return out;
}

// One line of what a library printed, folded into a message.
std::string Folded(std::string text, size_t max_chars = 240) {
  for (char& c : text) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  }
  std::string out;
  for (const char c : text) {
    if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
    out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  if (out.size() > max_chars) out = out.substr(0, max_chars) + "...";
  return out;
}

// OpenCV's imdecode prints what its readers throw on std::cerr
// ("imdecode_(''): can't read data: ...", then a blank line) and returns an
// empty Mat. std::cerr is redirected into a buffer while it runs, under a
// mutex since the redirection is process-wide; what it caught becomes
// `*detail`. (C stdio, which parsimony's own messages use, is untouched.)
StatusOr<cv::Mat> DecodeWithOpenCv(const uint8_t* data, size_t size, const std::string& format,
                                   const std::string& prefix, std::string* detail) {
  // JPEG has no alpha, and without IMREAD_UNCHANGED OpenCV applies the EXIF
  // orientation, which is what the photographer saw.
  const int flags = format == "JPEG" ? cv::IMREAD_ANYCOLOR | cv::IMREAD_ANYDEPTH
                                     : cv::IMREAD_UNCHANGED;
  static std::mutex cerr_mutex;
  std::lock_guard<std::mutex> lock(cerr_mutex);
  std::ostringstream captured;
  // Restored on every way out, exceptions included: a std::cerr left on a
  // destroyed buffer would be undefined behaviour for every later write.
  struct Redirect {
    explicit Redirect(std::streambuf* to) : saved(std::cerr.rdbuf(to)) {}
    ~Redirect() { std::cerr.rdbuf(saved); }
    std::streambuf* saved;
  };
  cv::Mat decoded;
  std::string exception_text;
  {
    Redirect redirect(captured.rdbuf());
    try {
      // imdecode only reads the buffer; the const_cast is for cv::Mat's API.
      const cv::Mat buffer(1, static_cast<int>(size), CV_8U, const_cast<uint8_t*>(data));
      decoded = cv::imdecode(buffer, flags);
    } catch (const cv::Exception& e) {
      exception_text = e.err;
    } catch (const std::bad_alloc&) {
      return ResourceExhausted(prefix + "out of memory while decoding the " + format +
                               " image; lower ImageLoadOptions.max_pixels or free memory");
    } catch (const std::exception& e) {
      exception_text = e.what();
    } catch (...) {
      exception_text = "an unknown exception";
    }
  }
  std::string said = captured.str();
  // OpenCV's wrapper around the reader's own words.
  for (const char* noise : {"imdecode_(''): ", "can't read data: ", "can't read header: "}) {
    const size_t at = said.find(noise);
    if (at != std::string::npos) said.erase(at, std::strlen(noise));
  }
  // OpenCV's log lines, "[ERROR:0@0.009] global file.cpp (299) function What".
  for (size_t at; (at = said.find("] global ")) != std::string::npos;) {
    const size_t open = said.rfind('[', at);
    size_t end = at + 9;
    for (int token = 0; token < 3 && end < said.size(); ++token) {
      end = said.find(' ', end);
      end = end == std::string::npos ? said.size() : end + 1;
    }
    said.erase(open == std::string::npos ? at : open, end - (open == std::string::npos ? at : open));
  }
  // "OpenCV(4.6.0) file.cpp:102: error: (-2:Unspecified error) What" says What.
  const size_t error_at = said.find("error: (");
  if (error_at != std::string::npos) {
    const size_t close = said.find(") ", error_at);
    if (close != std::string::npos) said = said.substr(close + 2);
  }
  const std::string text = Folded(exception_text.empty() ? said : exception_text);
  if (!text.empty()) *detail = " (OpenCV: " + text + ")";
  return decoded;
}

StatusOr<LoadedImage> Decode(const uint8_t* data, size_t size,
                             const std::string& name,
                             const ImageLoadOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  const std::string prefix = "cannot load image " + QuotePath(name) + ": ";
  if (size == 0) {
    return DataLoss(prefix + "the file is empty (0 bytes); pass a " +
                    "complete image file");
  }
  if (static_cast<uint64_t>(size) >
      static_cast<uint64_t>(options.max_file_bytes)) {
    return ResourceExhausted(
        prefix + "the file has " + std::to_string(size) +
        " bytes, more than the limit of " +
        std::to_string(options.max_file_bytes) + " bytes; recompress it");
  }

  // The header is read before decoding so that the pixel limit protects the
  // allocation the decoder would make.
  const internal::ImageHeader header = internal::ReadImageHeader(data, size);
  if (header.format.empty()) {
    return DataLoss(
        prefix + "not a recognised image format (the file starts with bytes " +
        HexPrefix(data, size) + "); accepted formats: " + kAcceptedFormats);
  }
  if (header.truncated) {
    return DataLoss(prefix + "the " + header.format + " file is truncated (" +
                    std::to_string(size) + " bytes end inside its header); " +
                    "re-export or re-download it");
  }
  if (header.width && header.height) {
    PARSIMONY_RETURN_IF_ERROR(CheckSize(prefix, header.format, *header.width,
                                        *header.height, options));
  }

  std::vector<std::string> warnings;
  cv::Mat decoded;
  std::string detail;
  if (header.format == "PNG") {
    std::string error;
    decoded = internal::DecodePng(data, size, &error);
    if (decoded.empty()) detail = " (libpng: " + error + ")";
  } else {
    if (header.format == "JPEG") {
      const internal::JpegCheck check = internal::CheckJpeg(data, size);
      if (check.fatal) {
        return DataLoss(prefix + "the JPEG data is corrupt and cannot be decoded (libjpeg: " +
                        check.message + "); re-export or re-download it");
      }
      if (check.warnings > 0) {
        const std::string what = "the JPEG data is damaged (libjpeg: " + check.message +
                                 (check.warnings > 1
                                      ? "; " + std::to_string(check.warnings) + " warnings"
                                      : std::string()) +
                                 ")";
        if (!options.accept_damaged) {
          return DataLoss(prefix + what +
                          "; re-export or re-download it, or pass "
                          "ImageLoadOptions.accept_damaged to use what decodes");
        }
        std::string error;
        decoded = internal::DecodeDamagedJpeg(data, size, &error);
        if (decoded.empty()) {
          return DataLoss(prefix + "the JPEG data is corrupt and cannot be decoded (libjpeg: " +
                          error + "); re-export or re-download it");
        }
        warnings.push_back(QuotePath(name) + ": " + what +
                           "; using what decodes, the missing part grey");
      }
    }
    if (decoded.empty()) {
      StatusOr<cv::Mat> m = DecodeWithOpenCv(data, size, header.format, prefix, &detail);
      if (!m.ok()) return m.status();
      decoded = std::move(m).value();
    }
  }
  if (decoded.empty()) {
    if (header.format == "OpenEXR") {
      return InvalidArgument(
          prefix + "OpenCV reads OpenEXR only when the environment " +
          "sets OPENCV_IO_ENABLE_OPENEXR=1; set it or convert the " +
          "image to 16-bit PNG or TIFF");
    }
    if (!cv::haveImageWriter(std::string("x") + ExtensionOf(header.format))) {
      return InvalidArgument(
          prefix + "this build of OpenCV cannot decode " + header.format +
          " images; convert it to PNG (accepted: " + kAcceptedFormats + ")");
    }
    return DataLoss(prefix + "the " + header.format +
                    " data is corrupt or truncated and cannot be decoded" +
                    detail + "; re-export or re-download it");
  }
  PARSIMONY_RETURN_IF_ERROR(
      CheckSize(prefix, header.format, decoded.cols, decoded.rows, options));

  LoadedImage image;
  image.width = decoded.cols;
  image.height = decoded.rows;
  image.channels = decoded.channels();
  image.format = header.format;
  switch (decoded.depth()) {
    case CV_16U:
      image.bit_depth = 16;
      break;
    case CV_32F:
      image.bit_depth = 32;
      break;
    case CV_64F:
      image.bit_depth = 64;
      break;
    default:
      image.bit_depth = 8;
      break;
  }

  StatusOr<cv::Mat> eight = ToEightBit(decoded, prefix);
  if (!eight.ok()) return eight.status();
  cv::Mat pixels = std::move(eight).value();
  decoded.release();
  if (pixels.channels() == 2 || pixels.channels() == 4)
    pixels = CompositeOnWhite(pixels);
  if (pixels.channels() != 1 && pixels.channels() != 3) {
    return InvalidArgument(
        prefix + "it has " + std::to_string(image.channels) +
        " channels; Parsimony reads 1 to 4, convert it to PNG");
  }
  try {
    if (options.color == ImageLoadOptions::Color::kGray &&
        pixels.channels() == 3) {
      cv::cvtColor(pixels, pixels, cv::COLOR_BGR2GRAY);
    } else if (options.color == ImageLoadOptions::Color::kBgr &&
               pixels.channels() == 1) {
      cv::cvtColor(pixels, pixels, cv::COLOR_GRAY2BGR);
    }
  } catch (const cv::Exception& e) {
    return Internal(prefix + "colour conversion failed: " + e.err);
  }
  image.pixels = std::move(pixels);
  image.warnings = std::move(warnings);
  return image;
}

}  // namespace

Status ImageLoadOptions::Check() const {
  if (max_pixels <= 0 || max_pixels > kOpenCvMaxPixels) {
    return InvalidArgument("ImageLoadOptions.max_pixels = " + std::to_string(max_pixels) +
                           " must be in [1, " + std::to_string(kOpenCvMaxPixels) +
                           "] (OpenCV decodes at most 2^30 pixels)");
  }
  if (max_file_bytes <= 0 || max_file_bytes > INT_MAX) {
    return InvalidArgument(
        "ImageLoadOptions.max_file_bytes = " + std::to_string(max_file_bytes) +
        " is invalid: it must be in [1, 2147483647]");
  }
  if (color != Color::kKeep && color != Color::kGray && color != Color::kBgr) {
    return InvalidArgument(
        "ImageLoadOptions.color = " + std::to_string(static_cast<int>(color)) +
        " is invalid: it must be kKeep, kGray or kBgr");
  }
  return Status::Ok();
}

StatusOr<LoadedImage> LoadImage(const std::string& path,
                                const ImageLoadOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  const std::string prefix = "cannot load image " + QuotePath(path) + ": ";
  // stat first: the size limit must hold before the file is read, and the
  // common mistakes (typo, directory) get messages of their own.
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    const int errnum = errno;
    if (errnum == ENOENT || errnum == ENOTDIR) {
      return NotFound(prefix + "no such file; check the path");
    }
    return FailedPrecondition(prefix + internal::ErrnoMessage(errnum));
  }
  if (S_ISDIR(st.st_mode)) {
    return InvalidArgument(prefix + "it is a directory; pass an image file");
  }
  if (S_ISREG(st.st_mode) && st.st_size > options.max_file_bytes) {
    return ResourceExhausted(
        prefix + "the file has " + std::to_string(st.st_size) +
        " bytes, more than the limit of " +
        std::to_string(options.max_file_bytes) + " bytes; recompress it");
  }
  StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  return Decode(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size(),
                path, options);
}

StatusOr<LoadedImage> DecodeImage(const std::vector<uint8_t>& bytes,
                                  const std::string& name_for_messages,
                                  const ImageLoadOptions& options) {
  return Decode(bytes.data(), bytes.size(), name_for_messages, options);
}

Status WritePng(const std::string& path, const cv::Mat& image) {
  const std::string prefix = "cannot write PNG " + QuotePath(path) + ": ";
  if (image.empty()) return InvalidArgument(prefix + "the image is empty");
  if (image.depth() != CV_8U && image.depth() != CV_16U) {
    return InvalidArgument(prefix +
                           "PNG holds 8- or 16-bit unsigned samples; " +
                           "convert the image with cv::Mat::convertTo");
  }
  if (image.channels() != 1 && image.channels() != 3 && image.channels() != 4) {
    return InvalidArgument(
        prefix + "the image has " + std::to_string(image.channels()) +
        " channels; PNG takes 1 (gray), 3 (BGR) or 4 (BGRA)");
  }
  std::vector<uint8_t> encoded;
  try {
    if (!cv::imencode(".png", image, encoded)) {
      return Internal(prefix + "OpenCV failed to encode the image");
    }
  } catch (const cv::Exception& e) {
    return Internal(prefix + "OpenCV failed to encode the image: " + e.err);
  }
  return WriteFileAtomically(
      path, std::string(reinterpret_cast<const char*>(encoded.data()),
                        encoded.size()));
}

}  // namespace parsimony::io
