// The residual layer of .dpp files (io/dpp_residual.h): it brings a rendering
// toward the image, survives the file round trip exactly, and a damaged or
// crafted layer is refused with one line, before anything large is allocated.
#include "io/dpp_residual.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>
#include <string>

#include "io/dpp_format.h"

namespace parsimony::io {
namespace {

constexpr char kName[] = "layer.dpp";

// Texture over coloured gradients, and `base`: the same blurred hard, as a
// few points would render it. The texture is in luma, as a photograph's
// mostly is (chroma is stored at half size).
cv::Mat Textured(int width, int height, int channels, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 18);
  cv::Mat image(height, width, CV_MAKETYPE(CV_8U, channels));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float texture = noise(rng);
      for (int c = 0; c < channels; ++c) {
        const float v = 60 + 120.0f * x / width + 40 * std::sin(0.05f * y + c) + texture;
        image.ptr<uint8_t>(y)[x * channels + c] = cv::saturate_cast<uint8_t>(v);
      }
    }
  }
  return image;
}

cv::Mat Base(const cv::Mat& image) {
  cv::Mat base;
  cv::GaussianBlur(image, base, cv::Size(0, 0), 6);
  return base;
}

PointImage WithCorners(int width, int height) {
  PointImage p;
  p.width = width;
  p.height = height;
  for (const auto& [x, y] : {std::pair{0, 0}, {width, 0}, {0, height}, {width, height}}) {
    ColoredPoint c;
    c.x = x;
    c.y = y;
    c.r = c.g = c.b = 128;
    p.points.push_back(c);
  }
  return p;
}

void ExpectSameLayer(const ResidualLayer& a, const ResidualLayer& b) {
  EXPECT_EQ(a.luma_code, b.luma_code);
  EXPECT_EQ(a.chroma_code, b.chroma_code);
  ASSERT_EQ(a.planes.size(), b.planes.size());
  for (size_t p = 0; p < a.planes.size(); ++p) {
    EXPECT_EQ(a.planes[p].width, b.planes[p].width);
    EXPECT_EQ(a.planes[p].height, b.planes[p].height);
    EXPECT_EQ(a.planes[p].start, b.planes[p].start) << "plane " << p;
    EXPECT_EQ(a.planes[p].coefficients, b.planes[p].coefficients) << "plane " << p;
  }
}

TEST(DppResidualTest, BringsTheRenderingCloserAndRoundTripsExactly) {
  // Odd sizes: the last blocks are partial, chroma halves round up.
  for (const int channels : {3, 1}) {
    const cv::Mat image = Textured(101, 67, channels, 5);
    const cv::Mat base = Base(image);
    const double before = cv::PSNR(image, base);
    double previous_psnr = 0;
    size_t previous_bytes = 0;
    // Steps 24, 8 and 2 (2^(code / 32)); chroma twice that.
    for (const int step : {147, 96, 32}) {
      const ResidualLayer layer = MakeResidualLayer(image, base, step, step + 32);
      ASSERT_EQ(layer.planes.size(), static_cast<size_t>(channels));
      const cv::Mat decoded = AddResidual(base, layer);
      const double psnr = cv::PSNR(image, decoded);
      const size_t bytes = internal::EncodeResidual(layer).size();
      std::printf("%d channels, step %.0f: PSNR %.2f dB (base %.2f) in %zu bytes\n", channels,
                  ResidualStep(step), psnr, before, bytes);
      // Finer steps cost more and come closer.
      EXPECT_GT(psnr, previous_psnr);
      EXPECT_GT(bytes, previous_bytes);
      previous_psnr = psnr;
      previous_bytes = bytes;

      PointImage file = WithCorners(image.cols, image.rows);
      file.residual = layer;
      const std::string encoded = EncodePointImage(file);
      EXPECT_EQ(encoded[4], 3);
      StatusOr<PointImage> read = DecodePointImage(encoded, kName);
      ASSERT_TRUE(read.ok()) << read.status().ToString();
      ExpectSameLayer(read->residual, layer);
      const cv::Mat again = AddResidual(base, read->residual);
      EXPECT_EQ(cv::norm(again, decoded, cv::NORM_INF), 0);
    }
    // At step 2 the error left is about the quantizer's.
    EXPECT_GT(previous_psnr, before + 12);
  }
}

TEST(DppResidualTest, ResamplesToTheBasesScale) {
  const cv::Mat image = Textured(64, 48, 3, 6);
  const cv::Mat base = Base(image);
  const ResidualLayer layer = MakeResidualLayer(image, base, 64, 96);
  cv::Mat big_base;
  cv::resize(base, big_base, cv::Size(128, 96), 0, 0, cv::INTER_LINEAR);
  const cv::Mat big = AddResidual(big_base, layer);
  EXPECT_EQ(big.size(), cv::Size(128, 96));
  cv::Mat big_image;
  cv::resize(image, big_image, big.size(), 0, 0, cv::INTER_LINEAR);
  EXPECT_GT(cv::PSNR(big_image, big), cv::PSNR(big_image, big_base) + 3);
  // A gray base under a colour layer comes back in colour.
  cv::Mat gray;
  cv::cvtColor(base, gray, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(AddResidual(gray, layer).channels(), 3);
}

TEST(DppResidualTest, DamagedLayersAreRefusedWithOneLine) {
  const cv::Mat image = Textured(40, 24, 3, 7);
  PointImage file = WithCorners(40, 24);
  file.residual = MakeResidualLayer(image, Base(image), 83, 115);
  const std::string bytes = EncodePointImage(file);
  for (size_t n = 0; n < bytes.size(); ++n) {
    const Status status = DecodePointImage(bytes.substr(0, n), kName).status();
    ASSERT_EQ(status.code(), StatusCode::kDataLoss) << n;
    EXPECT_EQ(status.message().find('\n'), std::string::npos);
  }
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::string corrupt = bytes;
    corrupt[i] = static_cast<char>(corrupt[i] ^ 0x10);
    const Status status = DecodePointImage(corrupt, kName).status();
    ASSERT_FALSE(status.ok()) << "byte " << i;
    EXPECT_NE(status.message().find(kName), std::string::npos) << status.message();
  }
}

std::string WithValidCrc(std::string bytes) {
  bytes.resize(bytes.size() - 4);
  const uint32_t crc =
      internal::Crc32(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((crc >> (8 * i)) & 0xFF));
  return bytes;
}

// A crafted header that claims a 65535 x 65535 image over a small layer
// (a valid checksum, so that only the layer's own check stands in the way)
// is refused before the decoder allocates its 100 million blocks.
TEST(DppResidualTest, AHugeImageOverATinyLayerIsRefusedBeforeAllocating) {
  // Version 2 bytes of the corners, made version 3 by hand.
  const std::string points = EncodePointImage(WithCorners(65535, 65535));
  const std::string layer("\x53\x73\x03\x00\x00\x00\x00\x00", 8);
  std::string bytes = points.substr(0, 19);
  bytes[4] = 3;
  bytes += std::string("\x08\x00\x00\x00", 4);
  bytes += points.substr(19, points.size() - 23) + layer + "CRC!";
  const Status status = DecodePointImage(WithValidCrc(bytes), kName).status();
  EXPECT_EQ(status.code(), StatusCode::kDataLoss);
  EXPECT_NE(status.message().find("too short for the image's"), std::string::npos)
      << status.message();

  // And a layer that names 2 planes is no layer of this format.
  const cv::Mat image = Textured(40, 24, 3, 8);
  PointImage file = WithCorners(40, 24);
  file.residual = MakeResidualLayer(image, Base(image), 83, 115);
  std::string planes = EncodePointImage(file);
  const size_t layer_at = 23 + planes[13] + 256 * static_cast<uint8_t>(planes[14]);
  planes[layer_at + 2] = 2;
  const Status bad = DecodePointImage(WithValidCrc(planes), kName).status();
  EXPECT_EQ(bad.code(), StatusCode::kDataLoss);
  EXPECT_NE(bad.message().find("2 planes"), std::string::npos) << bad.message();
}

TEST(DppResidualTest, FilesWithoutALayerStayVersion2) {
  const std::string bytes = EncodePointImage(WithCorners(40, 24));
  EXPECT_EQ(bytes[4], 2);
  StatusOr<PointImage> read = DecodePointImage(bytes, kName);
  ASSERT_TRUE(read.ok());
  EXPECT_TRUE(read->residual.empty());
}

}  // namespace
}  // namespace parsimony::io
