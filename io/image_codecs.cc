#include "io/image_codecs.h"

#include <jpeglib.h>
// After jpeglib.h, which it needs: the message codes (JWRN_...).
#include <jerror.h>
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <opencv2/core.hpp>

// libpng and libjpeg report errors by longjmp, which skips C++ destructors.
// So every function below that calls setjmp holds no C++ object with a
// destructor in its frame: the images are allocated between the phases,
// outside those frames.

namespace parsimony::io::internal {
namespace {

// ---------------------------------------------------------------------------
// PNG
// ---------------------------------------------------------------------------

struct PngSource {
  const uint8_t* data = nullptr;
  size_t size = 0;
  size_t pos = 0;
  char error[256] = {0};
};

void PngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > s->size - s->pos) png_error(png, "the file ends before the image data does");
  std::memcpy(out, s->data + s->pos, n);
  s->pos += n;
}

void PngError(png_structp png, png_const_charp message) {
  auto* s = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(s->error, sizeof(s->error), "%s", message);
  png_longjmp(png, 1);
}

// Warnings are about ancillary data (colour profiles, text chunks) that
// Parsimony does not use.
void PngWarning(png_structp, png_const_charp) {}

bool LittleEndian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// The transforms that give OpenCV's IMREAD_UNCHANGED layout.
bool PngReadInfo(png_structp png, png_infop info) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  const int color = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  const bool trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (trns) png_set_tRNS_to_alpha(png);
  if (color == PNG_COLOR_TYPE_GRAY_ALPHA || (color == PNG_COLOR_TYPE_GRAY && trns)) {
    png_set_gray_to_rgb(png);
  }
  if (depth == 16 && LittleEndian()) png_set_swap(png);
  png_set_bgr(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return true;
}

bool PngReadRows(png_structp png, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  // Reads up to IEND, so a file cut after its last image byte is caught.
  png_read_end(png, nullptr);
  return true;
}

// ---------------------------------------------------------------------------
// JPEG
// ---------------------------------------------------------------------------

struct JpegErrors {
  jpeg_error_mgr pub;
  jmp_buf jump;
  int warnings = 0;
  char message[JMSG_LENGTH_MAX] = {0};
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegErrors*>(cinfo->err);
  cinfo->err->format_message(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// Level < 0 is a warning, >= 0 a trace. Only the warnings that mean lost
// pixels count as damage: an unknown JFIF revision or Adobe transform, a
// bad ICC marker or padding before a marker ("extraneous bytes") decode
// whole, as they did through OpenCV.
bool LosesData(int code) {
  switch (code) {
    case JWRN_JPEG_EOF:
    case JWRN_HIT_MARKER:
    case JWRN_MUST_RESYNC:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_ARITH_BAD_CODE:
    case JWRN_BOGUS_PROGRESSION:
    case JWRN_NOT_SEQUENTIAL:
      return true;
    default:
      return false;
  }
}

void JpegEmit(j_common_ptr cinfo, int level) {
  if (level >= 0 || !LosesData(cinfo->err->msg_code)) return;
  auto* e = reinterpret_cast<JpegErrors*>(cinfo->err);
  if (e->warnings++ == 0) cinfo->err->format_message(cinfo, e->message);
}

void JpegSilent(j_common_ptr) {}

void InitJpeg(jpeg_decompress_struct* cinfo, JpegErrors* errors) {
  std::memset(cinfo, 0, sizeof(*cinfo));
  cinfo->err = jpeg_std_error(&errors->pub);
  errors->pub.error_exit = JpegErrorExit;
  errors->pub.emit_message = JpegEmit;
  errors->pub.output_message = JpegSilent;
}

bool JpegCheckAll(jpeg_decompress_struct* cinfo, JpegErrors* errors, const uint8_t* data,
                  size_t size) {
  if (setjmp(errors->jump)) return false;
  jpeg_create_decompress(cinfo);
  jpeg_mem_src(cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(cinfo, TRUE);
  cinfo->scale_num = 1;
  cinfo->scale_denom = 8;
  cinfo->dct_method = JDCT_IFAST;
  cinfo->do_fancy_upsampling = FALSE;
  cinfo->do_block_smoothing = FALSE;
  jpeg_start_decompress(cinfo);
  JSAMPARRAY row = (*cinfo->mem->alloc_sarray)(reinterpret_cast<j_common_ptr>(cinfo),
                                               JPOOL_IMAGE,
                                               cinfo->output_width * cinfo->output_components, 1);
  while (cinfo->output_scanline < cinfo->output_height) jpeg_read_scanlines(cinfo, row, 1);
  jpeg_finish_decompress(cinfo);
  return true;
}

bool JpegStart(jpeg_decompress_struct* cinfo, JpegErrors* errors, const uint8_t* data,
               size_t size) {
  if (setjmp(errors->jump)) return false;
  jpeg_create_decompress(cinfo);
  jpeg_mem_src(cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(cinfo, TRUE);
  if (cinfo->jpeg_color_space == JCS_GRAYSCALE) {
    cinfo->out_color_space = JCS_GRAYSCALE;
  } else if (cinfo->jpeg_color_space == JCS_CMYK || cinfo->jpeg_color_space == JCS_YCCK) {
    cinfo->out_color_space = JCS_CMYK;
  } else {
    cinfo->out_color_space = JCS_EXT_BGR;
  }
  jpeg_start_decompress(cinfo);
  return true;
}

bool JpegRows(jpeg_decompress_struct* cinfo, JpegErrors* errors, uint8_t* pixels,
              size_t step) {
  if (setjmp(errors->jump)) return false;
  while (cinfo->output_scanline < cinfo->output_height) {
    JSAMPROW row[1] = {pixels + step * cinfo->output_scanline};
    if (jpeg_read_scanlines(cinfo, row, 1) != 1) break;
  }
  jpeg_finish_decompress(cinfo);
  return true;
}

// The EXIF orientation tag (1-8) of the first APP1 "Exif" segment; 1 when
// there is none.
int ExifOrientation(const uint8_t* d, size_t size) {
  size_t pos = 2;
  while (pos + 4 <= size && d[pos] == 0xFF) {
    const uint8_t marker = d[pos + 1];
    if (marker == 0xDA || marker == 0xD9) break;
    const size_t length = (size_t{d[pos + 2]} << 8) | d[pos + 3];
    if (length < 2 || pos + 2 + length > size) break;
    const uint8_t* seg = d + pos + 4;
    const size_t n = length - 2;
    if (marker == 0xE1 && n >= 14 && std::memcmp(seg, "Exif\0\0", 6) == 0) {
      const uint8_t* t = seg + 6;
      const size_t tn = n - 6;
      const bool le = t[0] == 'I';
      auto u16 = [&](size_t at) -> uint32_t {
        return le ? (t[at] | (t[at + 1] << 8)) : ((t[at] << 8) | t[at + 1]);
      };
      auto u32 = [&](size_t at) -> uint32_t {
        return le ? (u16(at) | (u16(at + 2) << 16)) : ((u16(at) << 16) | u16(at + 2));
      };
      const size_t ifd = u32(4);
      if (ifd + 2 > tn) return 1;
      const uint32_t count = u16(ifd);
      for (uint32_t i = 0; i < count; ++i) {
        const size_t e = ifd + 2 + 12 * size_t{i};
        if (e + 12 > tn) return 1;
        if (u16(e) == 0x0112) {
          const uint32_t v = u16(e + 8);
          return v >= 1 && v <= 8 ? static_cast<int>(v) : 1;
        }
      }
      return 1;
    }
    pos += 2 + length;
  }
  return 1;
}

// As OpenCV's ExifTransform.
void ApplyOrientation(int orientation, cv::Mat* m) {
  switch (orientation) {
    case 2: cv::flip(*m, *m, 1); break;
    case 3: cv::flip(*m, *m, -1); break;
    case 4: cv::flip(*m, *m, 0); break;
    case 5: cv::transpose(*m, *m); break;
    case 6: cv::transpose(*m, *m); cv::flip(*m, *m, 1); break;
    case 7: cv::transpose(*m, *m); cv::flip(*m, *m, -1); break;
    case 8: cv::transpose(*m, *m); cv::flip(*m, *m, 0); break;
    default: break;
  }
}

}  // namespace

cv::Mat DecodePng(const uint8_t* data, size_t size, std::string* error) {
  PngSource source;
  source.data = data;
  source.size = size;
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &source, PngError, PngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    *error = "libpng could not start (out of memory)";
    return {};
  }
  png_set_read_fn(png, &source, PngRead);
  // LoadImage's pixel limit, checked from the header before this, is the
  // limit; libpng's own default (10^6 per side) would call a long strip
  // corrupt.
  png_set_user_limits(png, 0x7fffffff, 0x7fffffff);
  cv::Mat image;
  if (PngReadInfo(png, info)) {
    const int width = static_cast<int>(png_get_image_width(png, info));
    const int height = static_cast<int>(png_get_image_height(png, info));
    const int channels = png_get_channels(png, info);
    const int depth = png_get_bit_depth(png, info) == 16 ? CV_16U : CV_8U;
    // An allocation that throws must not skip png_destroy_read_struct.
    std::vector<png_bytep> rows;
    try {
      image.create(height, width, CV_MAKETYPE(depth, channels));
      rows.resize(static_cast<size_t>(height));
    } catch (const std::exception&) {
      image.release();
      std::snprintf(source.error, sizeof(source.error), "out of memory for %d x %d pixels",
                    width, height);
    }
    if (!image.empty()) {
      for (int y = 0; y < height; ++y) rows[y] = image.ptr<png_byte>(y);
      if (!PngReadRows(png, rows.data())) image.release();
    }
  }
  png_destroy_read_struct(&png, &info, nullptr);
  if (image.empty()) *error = source.error[0] ? source.error : "libpng failed";
  return image;
}

JpegCheck CheckJpeg(const uint8_t* data, size_t size) {
  jpeg_decompress_struct cinfo;
  JpegErrors errors;
  InitJpeg(&cinfo, &errors);
  JpegCheck check;
  check.fatal = !JpegCheckAll(&cinfo, &errors, data, size);
  jpeg_destroy_decompress(&cinfo);
  check.warnings = errors.warnings;
  check.message = errors.message;
  return check;
}

cv::Mat DecodeDamagedJpeg(const uint8_t* data, size_t size, std::string* error) {
  jpeg_decompress_struct cinfo;
  JpegErrors errors;
  InitJpeg(&cinfo, &errors);
  cv::Mat image;
  if (JpegStart(&cinfo, &errors, data, size)) {
    const int channels = cinfo.output_components;
    // An allocation that throws must not skip jpeg_destroy_decompress.
    try {
      image.create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width),
                   CV_8UC(channels));
      // What a truncated scan leaves undecoded shows as mid grey, as
      // libjpeg fills it.
      image.setTo(cv::Scalar::all(128));
    } catch (const std::exception&) {
      image.release();
      std::snprintf(errors.message, sizeof(errors.message), "out of memory");
    }
    if (!image.empty() && !JpegRows(&cinfo, &errors, image.data, image.step)) image.release();
  }
  jpeg_destroy_decompress(&cinfo);
  if (image.empty()) {
    *error = errors.message[0] ? errors.message : "libjpeg failed";
    return image;
  }
  if (image.channels() == 4) {
    // Adobe's inverted CMYK, converted as OpenCV does.
    cv::Mat bgr(image.rows, image.cols, CV_8UC3);
    for (int y = 0; y < image.rows; ++y) {
      const uint8_t* s = image.ptr<uint8_t>(y);
      uint8_t* d = bgr.ptr<uint8_t>(y);
      for (int x = 0; x < image.cols; ++x, s += 4, d += 3) {
        const int k = s[3];
        d[2] = static_cast<uint8_t>(k - ((255 - s[0]) * k >> 8));
        d[1] = static_cast<uint8_t>(k - ((255 - s[1]) * k >> 8));
        d[0] = static_cast<uint8_t>(k - ((255 - s[2]) * k >> 8));
      }
    }
    image = bgr;
  }
  ApplyOrientation(ExifOrientation(data, size), &image);
  return image;
}

}  // namespace parsimony::io::internal
