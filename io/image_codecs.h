// PNG and JPEG read with libpng and libjpeg directly, so that nothing the
// libraries say reaches stderr and every problem they see becomes part of
// one Status message. OpenCV's readers install the libraries' default
// handlers, which print "libpng error: ..." and libjpeg's warnings, and
// OpenCV decodes a truncated JPEG as grey rows without a word (its buffer
// source fakes the end of the file silently). Internal to io/image.cc.
#ifndef PARSIMONY_IO_IMAGE_CODECS_H_
#define PARSIMONY_IO_IMAGE_CODECS_H_

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace parsimony::io::internal {

// The PNG in `data` as cv::imdecode(IMREAD_UNCHANGED) gives it: CV_8U or
// CV_16U; 1 channel (gray), 3 (BGR) or 4 (BGRA: alpha, a tRNS chunk, or gray
// with alpha); palettes and 1/2/4-bit samples expanded to 8 bits. On failure
// an empty Mat and `*error` says what libpng found ("the file ends before
// the image data does" for a truncation). Warnings (such as a known sRGB
// profile quirk) are ignored.
cv::Mat DecodePng(const uint8_t* data, size_t size, std::string* error);

// What libjpeg says of the JPEG in `data` when it decodes every coefficient
// (at 1/8 scale, which skips most of the inverse DCT but not the entropy
// decoding, so it costs a fraction of a decode).
struct JpegCheck {
  bool fatal = false;    // libjpeg gave up: `message` says why
  int warnings = 0;      // truncation, corrupt scan data, a missing end marker
  std::string message;   // libjpeg's first error or warning text
};
JpegCheck CheckJpeg(const uint8_t* data, size_t size);

// The JPEG in `data` decoded as far as it goes (a truncated scan ends in
// grey), as CV_8UC1 or CV_8UC3 (BGR), with the EXIF orientation applied as
// OpenCV does; empty on a fatal error, with `*error` saying why. For users
// who accept damaged files; silent like CheckJpeg.
cv::Mat DecodeDamagedJpeg(const uint8_t* data, size_t size, std::string* error);

}  // namespace parsimony::io::internal

#endif  // PARSIMONY_IO_IMAGE_CODECS_H_
