#include "io/dpp_format.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

constexpr char kName[] = "points.dpp";

// A point as the decoder returns it: on the grid of `per_px` positions a
// pixel.
ColoredPoint Quantized(const ColoredPoint& p, int per_px = 4) {
  return {std::round(p.x * per_px) / per_px, std::round(p.y * per_px) / per_px, p.r, p.g, p.b};
}

auto Key(const ColoredPoint& p) {
  return std::make_tuple(p.y, p.x, p.r, p.g, p.b);
}

// `points` quantized and in the decoder's order.
std::vector<ColoredPoint> Expected(const std::vector<ColoredPoint>& points, int per_px = 4) {
  std::vector<ColoredPoint> q;
  for (const ColoredPoint& p : points) q.push_back(Quantized(p, per_px));
  std::sort(q.begin(), q.end(),
            [](const ColoredPoint& a, const ColoredPoint& b) {
              return Key(a) < Key(b);
            });
  return q;
}

uint8_t Clamp8(double v) {
  return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

// `n` uniform random positions on a width x height image.
std::vector<ColoredPoint> RandomPositions(int n, int width, int height,
                                          std::mt19937& rng) {
  std::uniform_real_distribution<double> ux(0, width), uy(0, height);
  std::vector<ColoredPoint> points(n);
  for (ColoredPoint& p : points) {
    p.x = ux(rng);
    p.y = uy(rng);
  }
  return points;
}

// Colours of a smooth image: a low-frequency field per channel plus a random
// walk of small steps along the points' raster order (what a fit leaves).
void SmoothColours(std::vector<ColoredPoint>& points, std::mt19937& rng) {
  std::sort(points.begin(), points.end(),
            [](const ColoredPoint& a, const ColoredPoint& b) {
              return Key(Quantized(a)) < Key(Quantized(b));
            });
  std::uniform_int_distribution<int> step(-1, 1);
  int walk[3] = {0, 0, 0};
  for (ColoredPoint& p : points) {
    double c[3];
    for (int k = 0; k < 3; ++k) {
      walk[k] = std::clamp(walk[k] + step(rng), -3, 3);
      c[k] = 128 + 70 * std::sin(p.x / 53 + k) * std::cos(p.y / 61 + 2 * k) +
             40 * std::sin((p.x - p.y) / 97 + k) + walk[k];
    }
    p.r = Clamp8(c[0]);
    p.g = Clamp8(c[1]);
    p.b = Clamp8(c[2]);
  }
  std::shuffle(points.begin(), points.end(), rng);
}

// Colours that follow the coding (raster) order rather than the position: a
// random walk with steps of up to 2 per channel.
void RandomWalkColours(std::vector<ColoredPoint>& points, std::mt19937& rng) {
  std::sort(points.begin(), points.end(),
            [](const ColoredPoint& a, const ColoredPoint& b) {
              return Key(Quantized(a)) < Key(Quantized(b));
            });
  std::uniform_int_distribution<int> step(-2, 2);
  int c[3] = {90, 128, 170};
  for (ColoredPoint& p : points) {
    for (int& v : c) v = std::clamp(v + step(rng), 0, 255);
    p.r = static_cast<uint8_t>(c[0]);
    p.g = static_cast<uint8_t>(c[1]);
    p.b = static_cast<uint8_t>(c[2]);
  }
  std::shuffle(points.begin(), points.end(), rng);
}

PointImage SmoothImage(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  PointImage image;
  image.width = 512;
  image.height = 512;
  image.points = RandomPositions(n, 512, 512, rng);
  SmoothColours(image.points, rng);
  return image;
}

// What a compression of a flat-colour image (a cartoon, an emoji) holds:
// points in pairs across the edges of discs of flat colour, one on each
// side with that side's colour, a few off by a level or two (a fit's
// noise), and a sparse scatter inside the regions.
PointImage FlatRegionImage(uint32_t seed) {
  std::mt19937 rng(seed);
  PointImage image;
  image.width = 512;
  image.height = 512;
  struct Disc {
    double x, y, r;
    std::array<uint8_t, 3> colour;
  };
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> level(0, 255);
  std::vector<Disc> discs;
  const std::array<uint8_t, 3> background = {250, 250, 250};
  for (int k = 0; k < 14; ++k) {
    discs.push_back({40 + 432 * u(rng), 40 + 432 * u(rng), 15 + 60 * u(rng),
                     {static_cast<uint8_t>(level(rng)), static_cast<uint8_t>(level(rng)),
                      static_cast<uint8_t>(level(rng))}});
  }
  const auto colour_at = [&](double x, double y) {
    std::array<uint8_t, 3> c = background;
    for (const Disc& d : discs) {  // later discs on top
      if ((x - d.x) * (x - d.x) + (y - d.y) * (y - d.y) < d.r * d.r) c = d.colour;
    }
    return c;
  };
  std::uniform_int_distribution<int> noise(-2, 2);
  const auto add = [&](double x, double y) {
    x = std::clamp(x, 0.0, 512.0);
    y = std::clamp(y, 0.0, 512.0);
    std::array<uint8_t, 3> c = colour_at(x, y);
    if (u(rng) < 0.3) {
      for (uint8_t& v : c) v = Clamp8(v + noise(rng));
    }
    image.points.push_back({x, y, c[0], c[1], c[2]});
  };
  for (const Disc& d : discs) {
    const int n = static_cast<int>(2 * M_PI * d.r / 9);
    for (int i = 0; i < n; ++i) {
      const double t = 2 * M_PI * (i + u(rng) * 0.3) / n;
      add(d.x + (d.r - 1.5) * std::cos(t), d.y + (d.r - 1.5) * std::sin(t));
      add(d.x + (d.r + 1.5) * std::cos(t), d.y + (d.r + 1.5) * std::sin(t));
    }
  }
  for (int i = 0; i < 200; ++i) add(512 * u(rng), 512 * u(rng));
  return image;
}

// Decodes `bytes` and checks it gives `image`'s points, quantized.
void ExpectRoundTrip(const PointImage& image, const std::string& bytes) {
  StatusOr<PointImage> decoded = DecodePointImage(bytes, kName);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->width, image.width);
  EXPECT_EQ(decoded->height, image.height);
  EXPECT_EQ(decoded->positions_per_px, image.positions_per_px);
  const std::vector<ColoredPoint> expected = Expected(image.points, image.positions_per_px);
  ASSERT_EQ(decoded->points.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    const ColoredPoint& a = decoded->points[i];
    const ColoredPoint& e = expected[i];
    ASSERT_EQ(a.x, e.x) << "point " << i;
    ASSERT_EQ(a.y, e.y) << "point " << i;
    ASSERT_EQ(a.r, e.r) << "point " << i;
    ASSERT_EQ(a.g, e.g) << "point " << i;
    ASSERT_EQ(a.b, e.b) << "point " << i;
  }
}

void ExpectOneLineNaming(const Status& status, const std::string& name) {
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.message().find('\n'), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(name), std::string::npos) << status.message();
}

// `bytes` with the trailing CRC recomputed, so that a test reaches the
// checks behind it.
std::string WithValidCrc(std::string bytes) {
  bytes.resize(bytes.size() - 4);
  const uint32_t crc = internal::Crc32(
      reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  for (int i = 0; i < 4; ++i)
    bytes.push_back(static_cast<char>((crc >> (8 * i)) & 0xFF));
  return bytes;
}

TEST(Crc32Test, MatchesTheStandardCheckValue) {
  const std::string text = "123456789";
  const auto* data = reinterpret_cast<const uint8_t*>(text.data());
  EXPECT_EQ(internal::Crc32(data, text.size()), 0xCBF43926u);
  EXPECT_EQ(internal::Crc32(data, 0), 0u);
  EXPECT_EQ(internal::Crc32(data + 4, 5, internal::Crc32(data, 4)),
            0xCBF43926u);
}

TEST(DppFormatTest, RoundTripsSmoothImageCompactly) {
  const PointImage image = SmoothImage(3000, 1);
  const std::string bytes = EncodePointImage(image);
  const double per_point =
      static_cast<double>(bytes.size()) / image.points.size();
  std::printf(
      "smooth image: 3000 points on 512 x 512 -> %zu bytes, %.3f bytes/point\n",
      bytes.size(), per_point);
  EXPECT_LE(per_point, 4.0);
  ExpectRoundTrip(image, bytes);

  // Decoded positions are within 1/8 px of the originals.
  StatusOr<PointImage> decoded = DecodePointImage(bytes, kName);
  ASSERT_TRUE(decoded.ok());
  std::vector<ColoredPoint> originals = image.points;
  std::sort(originals.begin(), originals.end(),
            [](const ColoredPoint& a, const ColoredPoint& b) {
              return Key(Quantized(a)) < Key(Quantized(b));
            });
  for (size_t i = 0; i < originals.size(); ++i) {
    EXPECT_LE(std::abs(decoded->points[i].x - originals[i].x), 0.125);
    EXPECT_LE(std::abs(decoded->points[i].y - originals[i].y), 0.125);
  }
}

TEST(DppFormatTest, RoundTripsRandomWalkColoursCompactly) {
  std::mt19937 rng(2);
  PointImage image;
  image.width = 512;
  image.height = 512;
  image.points = RandomPositions(3000, 512, 512, rng);
  RandomWalkColours(image.points, rng);
  const std::string bytes = EncodePointImage(image);
  const double per_point =
      static_cast<double>(bytes.size()) / image.points.size();
  std::printf(
      "random-walk colours: 3000 points on 512 x 512 -> %zu bytes, %.3f "
      "bytes/point\n",
      bytes.size(), per_point);
  EXPECT_LE(per_point, 6.0);
  ExpectRoundTrip(image, bytes);
}

TEST(DppFormatTest, RoundTripsArbitraryColoursAndClusters) {
  // Uniform random colours and points piled on a few spots, duplicates
  // included: the worst case for the predictors, still exact.
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> byte(0, 255);
  std::normal_distribution<double> spread(0, 2);
  PointImage image;
  image.width = 300;
  image.height = 200;
  for (int i = 0; i < 2000; ++i) {
    const double cx = 50 + 100 * (i % 3), cy = 100;
    ColoredPoint p;
    p.x = std::clamp(cx + spread(rng), 0.0, 300.0);
    p.y = std::clamp(cy + spread(rng), 0.0, 200.0);
    p.r = static_cast<uint8_t>(byte(rng));
    p.g = static_cast<uint8_t>(byte(rng));
    p.b = static_cast<uint8_t>(byte(rng));
    image.points.push_back(p);
    if (i % 10 == 0) image.points.push_back(p);
  }
  ExpectRoundTrip(image, EncodePointImage(image));
}

TEST(DppFormatTest, RoundTripsEmptyPointList) {
  PointImage image;
  image.width = 640;
  image.height = 480;
  const std::string bytes = EncodePointImage(image);
  EXPECT_LE(bytes.size(), 27u);
  ExpectRoundTrip(image, bytes);
}

TEST(DppFormatTest, RoundTripsCornersEdgesAndExtremeSizes) {
  for (const auto& [width, height] :
       {std::pair<int, int>{1, 1}, {1, 65535}, {65535, 65535}, {7, 3}}) {
    PointImage image;
    image.width = width;
    image.height = height;
    const double w = width, h = height;
    image.points = {{0, 0, 0, 0, 0},
                    {w, 0, 255, 255, 255},
                    {0, h, 1, 2, 3},
                    {w, h, 255, 0, 128},
                    {w / 2, h / 2, 9, 9, 9},
                    {w + 0.12, -0.12, 7, 7, 7}};  // rounds onto the corner
    SCOPED_TRACE(std::to_string(width) + " x " + std::to_string(height));
    ExpectRoundTrip(image, EncodePointImage(image));
  }
}

TEST(DppFormatTest, BytesDoNotDependOnPointOrder) {
  PointImage image = SmoothImage(500, 4);
  const std::string bytes = EncodePointImage(image);
  std::mt19937 rng(5);
  std::shuffle(image.points.begin(), image.points.end(), rng);
  EXPECT_EQ(EncodePointImage(image), bytes);
}

TEST(DppFormatTest, WritesAndReadsAFile) {
  TempDir dir;
  const std::string path = dir.File("image.dpp");
  const PointImage image = SmoothImage(1000, 6);
  ASSERT_TRUE(WritePointImage(path, image).ok());
  StatusOr<PointImage> read = ReadPointImage(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ExpectRoundTrip(image, EncodePointImage(*read));
  EXPECT_EQ(EncodePointImage(*read), EncodePointImage(image));

  const Status missing = ReadPointImage(dir.File("missing.dpp")).status();
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  const Status foreign =
      ReadPointImage(dir.Write("foreign.dpp", "GIF89a....")).status();
  EXPECT_EQ(foreign.code(), StatusCode::kDataLoss);
  ExpectOneLineNaming(foreign, "foreign.dpp");
}

TEST(DppFormatTest, WriteRejectsInvalidImagesNamingTheField) {
  TempDir dir;
  const std::string path = dir.File("bad.dpp");
  PointImage good;
  good.width = 10;
  good.height = 10;
  good.points = {{5, 5, 1, 2, 3}};
  struct Case {
    PointImage image;
    const char* expect;
  };
  std::vector<Case> cases;
  cases.push_back({good, "PointImage.width = 0"});
  cases.back().image.width = 0;
  cases.push_back({good, "PointImage.height = 65536"});
  cases.back().image.height = 65536;
  cases.push_back({good, "PointImage.points[0]"});
  cases.back().image.points[0].x = 10.2;
  cases.push_back({good, "PointImage.points[0]"});
  cases.back().image.points[0].y = -0.2;
  cases.push_back({good, "PointImage.points[0]"});
  cases.back().image.points[0].x = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({good, "PointImage.positions_per_px = 3"});
  cases.back().image.positions_per_px = 3;
  cases.push_back({good, "PointImage.colour_step = 0"});
  cases.back().image.colour_step = 0;
  cases.push_back({good, "PointImage.colour_step = 65"});
  cases.back().image.colour_step = 65;
  for (const Case& c : cases) {
    const Status status = WritePointImage(path, c.image);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << c.expect;
    EXPECT_NE(status.message().find(c.expect), std::string::npos)
        << status.message();
    ExpectOneLineNaming(status, "bad.dpp");
  }
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(DppFormatTest, EveryTruncationFailsCleanly) {
  const std::string bytes = EncodePointImage(SmoothImage(3000, 7));
  for (size_t n = 0; n < bytes.size(); ++n) {
    const Status status = DecodePointImage(bytes.substr(0, n), kName).status();
    ASSERT_EQ(status.code(), StatusCode::kDataLoss)
        << n << ": " << status.message();
    ExpectOneLineNaming(status, kName);
    if (n > 0) {
      EXPECT_NE(status.message().find("truncated"), std::string::npos)
          << status.message();
    }
  }
}

TEST(DppFormatTest, EverySingleByteChangeIsDetected) {
  const std::string bytes = EncodePointImage(SmoothImage(400, 8));
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (const int mask : {0x01, 0x80, 0xFF}) {
      std::string corrupt = bytes;
      corrupt[i] = static_cast<char>(corrupt[i] ^ mask);
      const Status status = DecodePointImage(corrupt, kName).status();
      ASSERT_FALSE(status.ok()) << "byte " << i << " ^ " << mask;
      ExpectOneLineNaming(status, kName);
    }
  }
}

TEST(DppFormatTest, TrailingBytesAreRejected) {
  const std::string bytes = EncodePointImage(SmoothImage(100, 9));
  const Status status = DecodePointImage(bytes + "x", kName).status();
  EXPECT_EQ(status.code(), StatusCode::kDataLoss);
  EXPECT_NE(status.message().find("unexpected bytes"), std::string::npos)
      << status.message();
  ExpectOneLineNaming(status, kName);
}

TEST(DppFormatTest, WrongMagicAndNewerVersionGiveTheDocumentedMessages) {
  std::string bytes = EncodePointImage(SmoothImage(100, 10));
  std::string png = bytes;
  png.replace(0, 4, "\x89PNG");
  const Status not_dpp = DecodePointImage(png, kName).status();
  EXPECT_EQ(not_dpp.code(), StatusCode::kDataLoss);
  EXPECT_NE(not_dpp.message().find("not a .dpp file"), std::string::npos)
      << not_dpp.message();
  ExpectOneLineNaming(not_dpp, kName);

  std::string newer = bytes;
  newer[4] = 99;
  const Status version = DecodePointImage(WithValidCrc(newer), kName).status();
  EXPECT_EQ(version.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(version.message().find("written by a newer parsimony"),
            std::string::npos)
      << version.message();
  EXPECT_NE(version.message().find("version 99"), std::string::npos)
      << version.message();
  ExpectOneLineNaming(version, kName);
}

TEST(DppFormatTest, AbsurdHeadersAreRejectedBeforeAllocating) {
  const std::string bytes = EncodePointImage(SmoothImage(100, 11));
  struct Case {
    size_t offset;
    std::string field;  // little-endian bytes written at `offset`
    const char* expect;
  } cases[] = {
      {5, std::string("\0\0", 2), "0 x 512"},
      {9, std::string("\x01\x00\x00\x01", 4), "limit of 2^24"},
      {9, std::string("\x00\x00\x00\x01", 4), "bytes of point data can hold"},
      {13, std::string("\xff\xff\xff\xff", 4), "truncated"},
  };
  for (const Case& c : cases) {
    std::string crafted = bytes;
    crafted.replace(c.offset, c.field.size(), c.field);
    const Status status =
        DecodePointImage(WithValidCrc(crafted), kName).status();
    EXPECT_EQ(status.code(), StatusCode::kDataLoss) << c.expect;
    EXPECT_NE(status.message().find(c.expect), std::string::npos)
        << status.message();
    ExpectOneLineNaming(status, kName);
  }
}

TEST(DppFormatTest, CheapestValidFilesPassTheCountCheck) {
  // Identical points are the cheapest to code; the decoder's bound on points
  // per payload byte must still admit them.
  PointImage image;
  image.width = 64;
  image.height = 64;
  image.points.assign(200000, ColoredPoint{0, 0, 0, 0, 0});
  const std::string bytes = EncodePointImage(image);
  std::printf("200000 identical points -> %zu bytes (%.1f points/byte)\n",
              bytes.size(), 200000.0 / (bytes.size() - 21));
  ExpectRoundTrip(image, bytes);
}

TEST(DppFormatTest, GarbagePayloadWithValidChecksumFailsCleanly) {
  // What the checksum cannot catch: a crafted file. Decoding must stop with a
  // Status or yield points inside the image, never crash or overrun.
  const std::string bytes = EncodePointImage(SmoothImage(200, 12));
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> byte(0, 255);
  int failures = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string crafted = bytes;
    const size_t first = 19 + static_cast<size_t>(trial) % (bytes.size() - 23);
    for (size_t i = first; i < bytes.size() - 4; ++i) {
      if (trial % 2 == 0 || i == first)
        crafted[i] = static_cast<char>(byte(rng));
    }
    StatusOr<PointImage> decoded =
        DecodePointImage(WithValidCrc(crafted), kName);
    if (!decoded.ok()) {
      ++failures;
      EXPECT_EQ(decoded.status().code(), StatusCode::kDataLoss);
      ExpectOneLineNaming(decoded.status(), kName);
      continue;
    }
    for (const ColoredPoint& p : decoded->points) {
      ASSERT_TRUE(p.x >= 0 && p.x <= 512 && p.y >= 0 && p.y <= 512);
    }
  }
  EXPECT_GT(failures, 250);
}

TEST(DppFormatTest, FlatRegionsCostLessWithColourCopies) {
  // Version 2's colour copies against version 1's blend alone, on points
  // that line both sides of edges between flat colours: the blend of
  // neighbours from both sides predicts neither side.
  for (const uint32_t seed : {1u, 2u, 3u}) {
    const PointImage image = FlatRegionImage(seed);
    const std::string v2 = EncodePointImage(image);
    const std::string v1 = internal::EncodePointImage(image, 1);
    std::printf("flat regions (seed %u): %zu points, version 1 %zu bytes, version 2 %zu bytes\n",
                seed, image.points.size(), v1.size(), v2.size());
    EXPECT_LE(static_cast<double>(v2.size()), 0.85 * static_cast<double>(v1.size()));
    ExpectRoundTrip(image, v2);
    ExpectRoundTrip(image, v1);
  }
  // Where the blend predicts well, the choice costs next to nothing.
  const PointImage smooth = SmoothImage(3000, 1);
  const size_t v2 = EncodePointImage(smooth).size();
  const size_t v1 = internal::EncodePointImage(smooth, 1).size();
  std::printf("smooth: version 1 %zu bytes, version 2 %zu bytes\n", v1, v2);
  EXPECT_LE(static_cast<double>(v2), 1.01 * static_cast<double>(v1));
}

TEST(DppFormatTest, ColourStepsDecodeToTheMiddleOfTheirStep) {
  const PointImage exact = FlatRegionImage(4);
  size_t previous = EncodePointImage(exact).size();
  for (const int step : {2, 3, 4, 8, 64}) {
    PointImage image = exact;
    image.colour_step = step;
    const std::string bytes = EncodePointImage(image);
    StatusOr<PointImage> decoded = DecodePointImage(bytes, kName);
    ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
    EXPECT_EQ(decoded->colour_step, step);
    // Every decoded channel is its original's step's middle, at most half a
    // step away.
    std::vector<ColoredPoint> expected = image.points;
    for (ColoredPoint& p : expected) {
      p.r = ColourOfIndex(p.r / step, step);
      p.g = ColourOfIndex(p.g / step, step);
      p.b = ColourOfIndex(p.b / step, step);
    }
    PointImage expected_image = image;
    expected_image.points = expected;
    ExpectRoundTrip(expected_image, bytes);
    for (size_t i = 0; i < exact.points.size(); ++i) {
      EXPECT_LE(std::abs(int{expected[i].g} - int{exact.points[i].g}), step / 2 + 1);
    }
    // Decoded colours are on the step already: encoding them again gives
    // the same file.
    EXPECT_EQ(EncodePointImage(*decoded), bytes);
    std::printf("colour step %d: %zu bytes\n", step, bytes.size());
    EXPECT_LT(bytes.size(), previous);
    previous = bytes.size();
  }
}

TEST(DppFormatTest, CoarserPositionGridsCostLessAndRoundTrip) {
  // Duplicates after rounding are kept, as at any grid.
  size_t previous = std::numeric_limits<size_t>::max();
  for (const int per_px : {4, 2, 1}) {
    PointImage image = FlatRegionImage(6);
    image.positions_per_px = per_px;
    const std::string bytes = EncodePointImage(image);
    std::printf("%d positions per px: %zu bytes\n", per_px, bytes.size());
    ExpectRoundTrip(image, bytes);
    EXPECT_LT(bytes.size(), previous);
    previous = bytes.size();
  }
  PointImage edge;
  edge.width = 3;
  edge.height = 2;
  edge.positions_per_px = 1;
  edge.points = {{0, 0, 1, 2, 3}, {3, 2, 4, 5, 6}, {3.4, 1.6, 7, 8, 9}};
  ExpectRoundTrip(edge, EncodePointImage(edge));
}

TEST(DppFormatTest, ReadsVersion1Files) {
  // A 16 x 12 image of 14 points written by parsimony before version 2
  // (format version 1: no colour step, no colour copies).
  const unsigned char file[] = {
      0x50, 0x44, 0x50, 0x50, 0x01, 0x10, 0x00, 0x0c, 0x00, 0x0e, 0x00, 0x00,
      0x00, 0x4b, 0x00, 0x00, 0x00, 0x00, 0xff, 0x01, 0x3d, 0xf8, 0xbc, 0x0f,
      0xca, 0xef, 0xc2, 0x7b, 0x75, 0x02, 0x32, 0x34, 0x52, 0xec, 0x17, 0x7e,
      0x88, 0x94, 0xc5, 0x6c, 0x06, 0x17, 0x25, 0xe4, 0x59, 0xf5, 0xa2, 0x35,
      0xe6, 0xca, 0xb9, 0x27, 0x3a, 0x9a, 0xec, 0x94, 0x90, 0x44, 0xa6, 0xa7,
      0xdb, 0x78, 0xfd, 0x46, 0xf5, 0x3b, 0x0f, 0x60, 0x5e, 0x4f, 0xa5, 0x39,
      0xe9, 0xa8, 0x4c, 0x84, 0x47, 0x33, 0x53, 0xbc, 0x0c, 0xdc, 0x44, 0xb1,
      0xeb, 0xb3, 0x33, 0x5a, 0x29, 0x05, 0x00, 0x00, 0x12, 0x4e, 0x2c, 0x61};
  // What that build decoded it to.
  const std::vector<ColoredPoint> points = {
      {0, 0, 18, 0, 0},          {16, 0, 220, 0, 233},     {12.25, 0.75, 12, 5, 176},
      {12.5, 0.75, 220, 5, 180}, {10.5, 3.25, 220, 55, 150}, {10, 3.5, 106, 60, 143},
      {7, 6, 17, 110, 98},       {7.25, 6, 159, 100, 106},  {7, 7, 255, 130, 98},
      {6.5, 7.25, 214, 135, 90}, {3.5, 9.5, 38, 180, 45},   {2.75, 11.5, 218, 220, 34},
      {0, 12, 20, 230, 0},       {16, 12, 230, 230, 233}};
  const std::string bytes(reinterpret_cast<const char*>(file), sizeof(file));
  PointImage image;
  image.width = 16;
  image.height = 12;
  image.points = points;
  ExpectRoundTrip(image, bytes);
  EXPECT_EQ(internal::EncodePointImage(image, 1), bytes);
}

TEST(DppFormatTest, BadGridsInTheHeaderAreRejected) {
  PointImage image = FlatRegionImage(5);
  image.colour_step = 4;
  std::string bytes = EncodePointImage(image);
  for (const int step : {0, 65, 255}) {
    std::string crafted = bytes;
    crafted[17] = static_cast<char>(step);
    const Status status = DecodePointImage(WithValidCrc(crafted), kName).status();
    EXPECT_EQ(status.code(), StatusCode::kDataLoss);
    EXPECT_NE(status.message().find("colour step of " + std::to_string(step)),
              std::string::npos)
        << status.message();
    ExpectOneLineNaming(status, kName);
  }
  for (const int per_px : {0, 3, 8}) {
    std::string crafted = bytes;
    crafted[18] = static_cast<char>(per_px);
    const Status status = DecodePointImage(WithValidCrc(crafted), kName).status();
    EXPECT_EQ(status.code(), StatusCode::kDataLoss);
    EXPECT_NE(status.message().find(std::to_string(per_px) + " positions per px"),
              std::string::npos)
        << status.message();
    ExpectOneLineNaming(status, kName);
  }
}

}  // namespace
}  // namespace parsimony::io
