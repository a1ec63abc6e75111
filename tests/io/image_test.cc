#include "io/image.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "io/image_codecs.h"
#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

std::string Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes));
  return std::string(bytes.begin(), bytes.end());
}

// A 64 x 48 BGR image with structure and noise, so that its PNG has a
// sizeable IDAT and no two rows compress alike.
cv::Mat TestImage() {
  cv::Mat image(48, 64, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

// Asserts that `result` failed with `code` and a one-line message naming
// `file`.
template <typename T>
void ExpectError(const StatusOr<T>& result, StatusCode code,
                 const std::string& file) {
  ASSERT_FALSE(result.ok());
  const Status& s = result.status();
  EXPECT_EQ(s.code(), code) << s.ToString();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(file), std::string::npos) << s.message();
}

// The PNG signature and an IHDR chunk claiming `width` x `height`, 8-bit RGB,
// with a zero CRC and no image data: anything that decodes it fails.
std::string PngHeaderOnly(uint32_t width, uint32_t height) {
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0d", 4) + "IHDR";
  for (const uint32_t v : {width, height}) {
    for (int shift = 24; shift >= 0; shift -= 8)
      png += static_cast<char>((v >> shift) & 0xff);
  }
  png += std::string("\x08\x02\0\0\0", 5);
  png += std::string(4, '\0');  // CRC, deliberately wrong
  return png;
}

TEST(ImageLoadOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(ImageLoadOptions().Check().ok());
}

TEST(ImageLoadOptionsTest, NegativeMaxPixelsIsInvalid) {
  ImageLoadOptions options;
  options.max_pixels = -1;
  const Status status = options.Check();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("ImageLoadOptions.max_pixels = -1"),
            std::string::npos)
      << status.message();
}

TEST(ImageLoadOptionsTest, MaxFileBytesOutOfRangeIsInvalid) {
  ImageLoadOptions options;
  options.max_file_bytes = 0;
  EXPECT_EQ(options.Check().code(), StatusCode::kInvalidArgument);
  options.max_file_bytes = int64_t{1} << 40;
  EXPECT_EQ(options.Check().code(), StatusCode::kInvalidArgument);
}

TEST(LoadImageTest, InvalidOptionsAreReportedBeforeTheFile) {
  ImageLoadOptions options;
  options.max_pixels = 0;
  const auto result = LoadImage("/nonexistent.png", options);
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
}

TEST(LoadImageTest, MissingFileIsNotFound) {
  TempDir dir;
  const std::string path = dir.File("missing.png");
  ExpectError(LoadImage(path), StatusCode::kNotFound, path);
}

TEST(LoadImageTest, DirectoryIsInvalidArgument) {
  TempDir dir;
  ExpectError(LoadImage(dir.path()), StatusCode::kInvalidArgument, dir.path());
}

TEST(LoadImageTest, EmptyFileIsDataLoss) {
  TempDir dir;
  const std::string path = dir.Write("empty.png", "");
  ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
  EXPECT_NE(LoadImage(path).status().message().find("empty"),
            std::string::npos);
}

TEST(LoadImageTest, TextFileIsNotAnImageAndTheMessageListsFormats) {
  TempDir dir;
  const std::string path = dir.Write("x.png", "hello");
  const auto result = LoadImage(path);
  ExpectError(result, StatusCode::kDataLoss, path);
  const std::string& message = result.status().message();
  for (const char* format : {"PNG", "JPEG", "BMP", "TIFF", "WebP", "PNM"}) {
    EXPECT_NE(message.find(format), std::string::npos) << message;
  }
  EXPECT_NE(message.find("68 65 6c 6c 6f"), std::string::npos)
      << message;  // "hello"
}

TEST(LoadImageTest, TruncatedPngIsDataLoss) {
  TempDir dir;
  const std::string png = Encode(".png", TestImage());
  const std::string path =
      dir.Write("truncated.png", png.substr(0, png.size() / 2));
  ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
}

TEST(LoadImageTest, PngCutInsideItsHeaderIsDataLoss) {
  TempDir dir;
  const std::string path =
      dir.Write("stub.png", Encode(".png", TestImage()).substr(0, 12));
  ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
  EXPECT_NE(LoadImage(path).status().message().find("truncated"),
            std::string::npos);
}

TEST(LoadImageTest, CorruptIdatIsDataLoss) {
  TempDir dir;
  std::string png = Encode(".png", TestImage());
  const size_t idat = png.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  ASSERT_GT(png.size(), idat + 200);
  for (size_t i = idat + 4; i < idat + 200; ++i)
    png[i] = static_cast<char>(png[i] ^ 0x5a);
  const std::string path = dir.Write("corrupt.png", png);
  ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
}

// The header claims 400 megapixels and holds no pixel data: only a check of
// the header before decoding can say kResourceExhausted (decoding would fail
// with kDataLoss).
TEST(LoadImageTest, HugePngHeaderIsRefusedBeforeDecoding) {
  TempDir dir;
  const std::string path = dir.Write("bomb.png", PngHeaderOnly(20000, 20000));
  const auto result = LoadImage(path);
  ExpectError(result, StatusCode::kResourceExhausted, path);
  EXPECT_NE(result.status().message().find("20000 x 20000"), std::string::npos)
      << result.status().message();
}

TEST(LoadImageTest, ZeroWidthPngIsDataLoss) {
  TempDir dir;
  const std::string path = dir.Write("zero.png", PngHeaderOnly(0, 10));
  ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
}

TEST(LoadImageTest, MaxPixelsSmallerThanARealImage) {
  TempDir dir;
  ImageLoadOptions options;
  options.max_pixels = 64 * 48 - 1;
  for (const char* ext : {".png", ".jpg", ".bmp", ".ppm", ".tif", ".webp"}) {
    const std::string path =
        dir.Write(std::string("real") + ext, Encode(ext, TestImage()));
    ExpectError(LoadImage(path, options), StatusCode::kResourceExhausted, path);
  }
  options.max_pixels = 64 * 48;
  EXPECT_TRUE(LoadImage(dir.File("real.png"), options).ok());
}

TEST(LoadImageTest, MaxFileBytes) {
  TempDir dir;
  const std::string path = dir.Write("real.png", Encode(".png", TestImage()));
  ImageLoadOptions options;
  options.max_file_bytes = 100;
  ExpectError(LoadImage(path, options), StatusCode::kResourceExhausted, path);
}

TEST(LoadImageTest, BgrPngRoundTripsThroughWritePng) {
  TempDir dir;
  const cv::Mat image = TestImage();
  const std::string path = dir.File("out.png");
  ASSERT_TRUE(WritePng(path, image).ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp." +
                                       std::to_string(::getpid()) + ".0"));
  const auto loaded = LoadImage(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->format, "PNG");
  EXPECT_EQ(loaded->width, 64);
  EXPECT_EQ(loaded->height, 48);
  EXPECT_EQ(loaded->channels, 3);
  EXPECT_EQ(loaded->bit_depth, 8);
  ASSERT_EQ(loaded->pixels.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(loaded->pixels, image, cv::NORM_INF), 0);
}

TEST(LoadImageTest, SixteenBitGrayIsScaledToEightBits) {
  TempDir dir;
  cv::Mat gray16(1, 5, CV_16UC1);
  const uint16_t values[] = {0, 257, 1000, 32896, 65535};
  for (int i = 0; i < 5; ++i) gray16.at<uint16_t>(0, i) = values[i];
  const std::string path = dir.File("gray16.png");
  ASSERT_TRUE(WritePng(path, gray16).ok());
  const auto loaded = LoadImage(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->bit_depth, 16);
  EXPECT_EQ(loaded->channels, 1);
  ASSERT_EQ(loaded->pixels.type(), CV_8UC1);
  const int expected[] = {0, 1, 4, 128, 255};  // round(v / 257)
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(loaded->pixels.at<uint8_t>(0, i), expected[i]) << i;
}

TEST(LoadImageTest, AlphaIsCompositedOnWhite) {
  TempDir dir;
  cv::Mat bgra(1, 3, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = {0, 0, 0, 0};       // transparent black
  bgra.at<cv::Vec4b>(0, 1) = {0, 0, 255, 128};   // half-transparent red
  bgra.at<cv::Vec4b>(0, 2) = {10, 20, 30, 255};  // opaque
  const std::string path = dir.File("rgba.png");
  ASSERT_TRUE(WritePng(path, bgra).ok());
  const auto loaded = LoadImage(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->channels, 4);
  ASSERT_EQ(loaded->pixels.type(), CV_8UC3);
  EXPECT_EQ(loaded->pixels.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
  const cv::Vec3b pink = loaded->pixels.at<cv::Vec3b>(0, 1);
  EXPECT_NEAR(pink[0], 127, 2);
  EXPECT_NEAR(pink[1], 127, 2);
  EXPECT_EQ(pink[2], 255);
  EXPECT_EQ(loaded->pixels.at<cv::Vec3b>(0, 2), cv::Vec3b(10, 20, 30));
}

TEST(LoadImageTest, ColorOptions) {
  TempDir dir;
  const cv::Mat gray(4, 6, CV_8UC1, cv::Scalar(77));
  const std::string gray_path = dir.Write("gray.png", Encode(".png", gray));
  ImageLoadOptions options;
  options.color = ImageLoadOptions::Color::kBgr;
  auto loaded = LoadImage(gray_path, options);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->channels, 1);
  ASSERT_EQ(loaded->pixels.type(), CV_8UC3);
  EXPECT_EQ(loaded->pixels.at<cv::Vec3b>(2, 3), cv::Vec3b(77, 77, 77));

  options.color = ImageLoadOptions::Color::kKeep;
  loaded = LoadImage(gray_path, options);
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->pixels.type(), CV_8UC1);

  const std::string colour_path =
      dir.Write("colour.png", Encode(".png", TestImage()));
  options.color = ImageLoadOptions::Color::kGray;
  loaded = LoadImage(colour_path, options);
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->pixels.type(), CV_8UC1);
  EXPECT_EQ(loaded->channels, 3);
}

TEST(DecodeImageTest, DecodesFromMemoryAndNamesTheSource) {
  const std::string png = Encode(".png", TestImage());
  const std::vector<uint8_t> bytes(png.begin(), png.end());
  const auto decoded = DecodeImage(bytes, "upload #3");
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->width, 64);

  const std::vector<uint8_t> junk = {'G', 'I', 'F', '8'};
  ExpectError(DecodeImage(junk, "upload #4"), StatusCode::kDataLoss,
              "upload #4");
}

TEST(DecodeImageTest, GifIsRecognisedButNotDecodable) {
  const std::string gif =
      std::string("GIF89a") + std::string("\x0a\0\x0a\0\0\0\0", 7) + ";";
  const std::vector<uint8_t> bytes(gif.begin(), gif.end());
  const auto result = DecodeImage(bytes, "anim.gif");
  if (cv::haveImageWriter("x.gif")) GTEST_SKIP() << "this OpenCV decodes GIF";
  ExpectError(result, StatusCode::kInvalidArgument, "anim.gif");
  EXPECT_NE(result.status().message().find("GIF"), std::string::npos);
}

// The header sizes that the pixel limit relies on, for every parsed format.
TEST(ReadImageHeaderTest, SizesOfEncodedImages) {
  const cv::Mat image(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  struct Case {
    const char* ext;
    const char* format;
  };
  for (const Case& c :
       {Case{".png", "PNG"}, Case{".jpg", "JPEG"}, Case{".bmp", "BMP"},
        Case{".ppm", "PNM"}, Case{".pam", "PNM"}, Case{".pfm", "PFM"},
        Case{".tif", "TIFF"}, Case{".webp", "WebP"}}) {
    cv::Mat input = image;
    if (std::string(c.ext) == ".pfm")
      image.convertTo(input, CV_32FC3, 1 / 255.0);
    const std::string bytes = Encode(c.ext, input);
    const internal::ImageHeader header = internal::ReadImageHeader(
        reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    EXPECT_EQ(header.format, c.format) << c.ext;
    EXPECT_FALSE(header.truncated) << c.ext;
    EXPECT_EQ(header.width.value_or(-1), 40) << c.ext;
    EXPECT_EQ(header.height.value_or(-1), 30) << c.ext;
  }
}

// Every prefix of every encoded format: the parser stays inside the buffer
// (run under PARSIMONY_SANITIZE=address to see it) and never reports a size
// other than the true one.
TEST(ReadImageHeaderTest, PrefixesNeverReadOutOfBoundsOrLie) {
  const cv::Mat image(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  for (const char* ext :
       {".png", ".jpg", ".bmp", ".ppm", ".pam", ".tif", ".webp"}) {
    const std::string bytes = Encode(ext, image);
    for (size_t n = 0; n <= std::min<size_t>(bytes.size(), 2048); ++n) {
      // A copy of exactly n bytes, so that ASan catches a read past it.
      const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + n);
      const internal::ImageHeader header =
          internal::ReadImageHeader(prefix.data(), n);
      EXPECT_EQ(header.width.value_or(40), 40) << ext << " prefix " << n;
      EXPECT_EQ(header.height.value_or(30), 30) << ext << " prefix " << n;
    }
  }
}

TEST(ReadImageHeaderTest, LosslessWebpAndGif) {
  std::vector<int> params = {cv::IMWRITE_WEBP_QUALITY, 101};  // > 100: lossless
  std::vector<uint8_t> webp;
  ASSERT_TRUE(cv::imencode(".webp", cv::Mat(30, 40, CV_8UC3, cv::Scalar(9)),
                           webp, params));
  auto header = internal::ReadImageHeader(webp.data(), webp.size());
  EXPECT_EQ(header.format, "WebP");
  EXPECT_EQ(header.width.value_or(-1), 40);
  EXPECT_EQ(header.height.value_or(-1), 30);

  const std::string gif =
      std::string("GIF87a") + std::string("\x2c\x01\x10\x00", 4);
  header = internal::ReadImageHeader(
      reinterpret_cast<const uint8_t*>(gif.data()), gif.size());
  EXPECT_EQ(header.format, "GIF");
  EXPECT_EQ(header.width.value_or(-1), 300);
  EXPECT_EQ(header.height.value_or(-1), 16);
}

TEST(ReadImageHeaderTest, JpegWithLargeExifSegmentBeforeSof) {
  const std::string jpeg =
      Encode(".jpg", cv::Mat(30, 40, CV_8UC1, cv::Scalar(5)));
  // An APP1 segment of 60000 bytes after SOI.
  std::string app1 = "\xFF\xE1";
  app1 += static_cast<char>(60000 >> 8);
  app1 += static_cast<char>(60000 & 0xff);
  app1 += std::string(60000 - 2, 'e');
  const std::string bytes = jpeg.substr(0, 2) + app1 + jpeg.substr(2);
  auto header = internal::ReadImageHeader(
      reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  EXPECT_EQ(header.width.value_or(-1), 40);
  EXPECT_EQ(header.height.value_or(-1), 30);

  header = internal::ReadImageHeader(
      reinterpret_cast<const uint8_t*>(bytes.data()), 1000);
  EXPECT_TRUE(header.truncated);
}

// libpng read directly gives what OpenCV's reader gave (the models saw those
// pixels before): every PNG layout OpenCV writes, bit for bit.
TEST(DecodePngTest, SameMatAsOpenCvForEveryLayout) {
  const cv::Mat bgr = TestImage();
  cv::Mat gray, bgra, gray16, bgr16, bgra16;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  for (int y = 0; y < bgra.rows; ++y) bgra.at<cv::Vec4b>(y, y % bgra.cols)[3] = 17;
  gray.convertTo(gray16, CV_16U, 257);
  bgr.convertTo(bgr16, CV_16U, 251);
  bgra.convertTo(bgra16, CV_16U, 257);
  struct Layout {
    const char* name;
    cv::Mat image;
    std::vector<int> params;
  };
  const std::vector<Layout> layouts = {
      {"gray", gray, {}},
      {"bgr", bgr, {}},
      {"bgra", bgra, {}},
      {"gray16", gray16, {}},
      {"bgr16", bgr16, {}},
      {"bgra16", bgra16, {}},
      {"bilevel", gray > 128, {cv::IMWRITE_PNG_BILEVEL, 1}},
  };
  for (const Layout& l : layouts) {
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(cv::imencode(".png", l.image, bytes, l.params)) << l.name;
    const cv::Mat expected = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    std::string error;
    const cv::Mat got = internal::DecodePng(bytes.data(), bytes.size(), &error);
    ASSERT_FALSE(got.empty()) << l.name << ": " << error;
    ASSERT_EQ(got.type(), expected.type()) << l.name;
    ASSERT_EQ(got.size(), expected.size()) << l.name;
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0) << l.name;
  }
}

// A JPEG cut anywhere, even by the two bytes of its end marker, decodes as
// far as it goes with libjpeg's warning and OpenCV's silence: it must be
// refused, naming the file, unless damage is accepted.
TEST(LoadImageTest, TruncatedOrCorruptJpegIsRefusedUnlessAccepted) {
  TempDir dir;
  const std::string jpeg = Encode(".jpg", TestImage());
  ASSERT_TRUE(LoadImage(dir.Write("whole.jpg", jpeg)).ok());
  std::string corrupt = jpeg;
  // A restart marker in the middle of the entropy-coded data.
  corrupt[corrupt.size() / 2] = static_cast<char>(0xFF);
  corrupt[corrupt.size() / 2 + 1] = static_cast<char>(0xD3);
  const std::vector<std::pair<std::string, std::string>> damaged = {
      {"quarter.jpg", jpeg.substr(0, jpeg.size() / 4)},
      {"half.jpg", jpeg.substr(0, jpeg.size() / 2)},
      {"no_eoi.jpg", jpeg.substr(0, jpeg.size() - 2)},
      {"corrupt.jpg", corrupt},
  };
  for (const auto& [name, bytes] : damaged) {
    const std::string path = dir.Write(name, bytes);
    ExpectError(LoadImage(path), StatusCode::kDataLoss, path);
    EXPECT_NE(LoadImage(path).status().message().find("damaged"), std::string::npos)
        << LoadImage(path).status().message();
    ImageLoadOptions accept;
    accept.accept_damaged = true;
    StatusOr<LoadedImage> image = LoadImage(path, accept);
    ASSERT_TRUE(image.ok()) << image.status().ToString();
    EXPECT_EQ(image->width, 64);
    EXPECT_EQ(image->height, 48);
    ASSERT_EQ(image->warnings.size(), 1u) << name;
    EXPECT_NE(image->warnings[0].find(path), std::string::npos);
  }
}

// The damaged-JPEG decoder is libjpeg with OpenCV's settings: on a whole
// file it gives OpenCV's pixels, and it turns by the EXIF orientation.
TEST(DecodeDamagedJpegTest, MatchesOpenCvOnAWholeFile) {
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(cv::imencode(".jpg", TestImage(), bytes));
  const cv::Mat expected = cv::imdecode(bytes, cv::IMREAD_COLOR);
  std::string error;
  const cv::Mat got = internal::DecodeDamagedJpeg(bytes.data(), bytes.size(), &error);
  ASSERT_FALSE(got.empty()) << error;
  ASSERT_EQ(got.type(), expected.type());
  EXPECT_LE(cv::norm(got, expected, cv::NORM_INF), 1);
  cv::Mat gray;
  cv::cvtColor(TestImage(), gray, cv::COLOR_BGR2GRAY);
  ASSERT_TRUE(cv::imencode(".jpg", gray, bytes));
  EXPECT_EQ(internal::DecodeDamagedJpeg(bytes.data(), bytes.size(), &error).channels(), 1);
}

TEST(WritePngTest, RejectsUnsupportedImages) {
  TempDir dir;
  const std::string path = dir.File("bad.png");
  EXPECT_EQ(WritePng(path, cv::Mat()).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(WritePng(path, cv::Mat(2, 2, CV_32FC1)).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WritePng(path, cv::Mat(2, 2, CV_8UC2)).code(),
            StatusCode::kInvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace parsimony::io
