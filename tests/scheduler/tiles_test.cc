// The tiling facility (scheduler/tiles.h) and tiled `dpp compress`: cores
// partition the image, results follow tile order for any thread count, and a
// tiled compression matches an untiled one at the same bytes without seams.
#include "scheduler/tiles.h"

#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "scheduler/parallel.h"
#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/metrics.h"
#include "tests/support/photos.h"

namespace parsimony::scheduler {
namespace {

TEST(TileOptionsTest, DefaultsAreValid) { EXPECT_TRUE(TileOptions().Check().ok()); }

TEST(SplitIntoTilesTest, CoresPartitionTheImageAndPaddingHoldsThem) {
  for (const auto& [w, h, tile] : std::vector<std::array<int, 3>>{
           {1000, 700, 256}, {513, 1, 512}, {4096, 3072, 1024}, {100, 100, 1024}}) {
    TileOptions o;
    o.tile_px = tile;
    o.overlap_px = std::min(32, tile / 2);
    const std::vector<Tile> tiles = SplitIntoTiles(w, h, o);
    cv::Mat count(h, w, CV_32S, cv::Scalar(0));
    for (size_t i = 0; i < tiles.size(); ++i) {
      const Tile& t = tiles[i];
      EXPECT_EQ(t.index, static_cast<int>(i));
      EXPECT_LE(t.core.width, tile);
      EXPECT_LE(t.core.height, tile);
      EXPECT_EQ(t.padded & t.core, t.core);
      EXPECT_EQ(t.padded & cv::Rect(0, 0, w, h), t.padded);
      count(t.core) += 1;
    }
    EXPECT_EQ(cv::countNonZero(count != 1), 0) << w << "x" << h;
    EXPECT_EQ(tiles.size(), size_t((w + tile - 1) / tile) * ((h + tile - 1) / tile));
  }
}

TEST(RunTilesTest, ResultsInTileOrderAndTheFirstFailureWins) {
  TileOptions o;
  o.tile_px = 64;
  const std::vector<Tile> tiles = SplitIntoTiles(640, 640, o);
  OpenMpExecutor executor(2);
  auto ok = RunTiles<int>(tiles, executor, [](const Tile& t) -> StatusOr<int> { return t.index; });
  ASSERT_TRUE(ok.ok());
  for (size_t i = 0; i < ok->size(); ++i) EXPECT_EQ((*ok)[i], static_cast<int>(i));
  auto bad = RunTiles<int>(tiles, executor, [](const Tile& t) -> StatusOr<int> {
    if (t.index % 10 == 7) return InvalidArgument("tile " + std::to_string(t.index));
    return t.index;
  });
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "tile 7");
}

long FileSize(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 ? st.st_size : -1;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// SSIM of the 16-px bands of columns (or rows) centred on `at`.
double BandSsim(const cv::Mat& a, const cv::Mat& b, int at, bool columns) {
  const cv::Rect r = columns ? cv::Rect(at - 8, 0, 16, a.rows) : cv::Rect(0, at - 8, a.cols, 16);
  return testing::Ssim(a(r), b(r));
}

// `dpp compress image --bytes budget args` to dir/name.dpp, decoded to
// dir/name.png; returns the decoded image.
cv::Mat CompressAndDecode(const io::TempDir& dir, const std::string& image,
                          const std::string& budget, const std::string& name,
                          const std::string& args) {
  const std::string dpp = dir.File(name + ".dpp"), png = dir.File(name + ".png");
  const Outcome o = RunParsimony("dpp compress " + image + " -o " + dpp + " --bytes " + budget +
                                 " " + args + " --quiet");
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(RunParsimony("dpp decompress " + dpp + " -o " + png + " --quiet").code, 0);
  return cv::imread(png);
}

TEST(TiledCompressionTest, MatchesUntiledWithoutSeamsForAnyThreadCount) {
  io::TempDir dir;
  const std::string image = dir.File("photo.png");
  const cv::Mat original = testing::PhotoLike(640, 11);
  cv::imwrite(image, original);
  auto run = [&](const std::string& name, const std::string& args) {
    return CompressAndDecode(dir, image, "12K", name, args);
  };
  // Both choose their point share: the tiles by their own SSIMs, under one
  // residual layer for the whole image.
  const cv::Mat untiled = run("untiled", "--threads 2");
  const cv::Mat tiled = run("tiled", "--tile 320 --threads 2");
  const cv::Mat tiled1 = run("tiled1", "--tile 320 --threads 1");
  EXPECT_EQ(ReadBytes(dir.File("tiled.dpp")), ReadBytes(dir.File("tiled1.dpp")));
  const long bytes_tiled = FileSize(dir.File("tiled.dpp"));
  EXPECT_LE(bytes_tiled, 12 * 1024);
  EXPECT_GE(bytes_tiled, static_cast<long>(0.9 * 12 * 1024));
  const double ssim_untiled = testing::Ssim(original, untiled);
  const double ssim_tiled = testing::Ssim(original, tiled);
  // The border at 320 in both directions against bands inside the tiles.
  const double seam = (BandSsim(original, tiled, 320, true) + BandSsim(original, tiled, 320, false)) / 2;
  const double inner = (BandSsim(original, tiled, 160, true) + BandSsim(original, tiled, 480, true) +
                        BandSsim(original, tiled, 160, false) + BandSsim(original, tiled, 480, false)) / 4;
  std::printf("untiled SSIM %.4f (%ld B), tiled %.4f (%ld B); seam bands %.4f, inner bands %.4f\n",
              ssim_untiled, FileSize(dir.File("untiled.dpp")), ssim_tiled, bytes_tiled, seam, inner);
  EXPECT_GE(ssim_tiled, ssim_untiled - 0.01);
  EXPECT_GE(seam, inner - 0.01);
}

// Texture that points cannot hold: the tiles choose a residual layer as a
// whole image does, one layer for the whole image under the merged points,
// and a forced share is honoured in tiles too.
TEST(TiledCompressionTest, TexturedTilesTakeOneResidualLayer) {
  io::TempDir dir;
  const std::string image = dir.File("texture.png");
  const cv::Mat original = testing::TexturedScene(600, 480, 8);
  cv::imwrite(image, original);
  auto run = [&](const std::string& name, const std::string& args) {
    const cv::Mat decoded = CompressAndDecode(dir, image, "8K", name, args);
    const std::string bytes = ReadBytes(dir.File(name + ".dpp"));
    EXPECT_LE(bytes.size(), 8192u) << name;
    // Points alone stop short here (the tiles find no point that pays, and
    // say so); a layer fills what they leave.
    if (name != "points") EXPECT_GE(bytes.size(), static_cast<size_t>(0.9 * 8192)) << name;
    return std::pair<double, int>{testing::Ssim(original, decoded),
                                  bytes.size() > 4 ? bytes[4] : 0};  // the format's version
  };
  const auto [untiled, untiled_version] = run("untiled", "--threads 2");
  const auto [tiled, tiled_version] = run("tiled", "--tile 300 --threads 2");
  const auto [points, points_version] = run("points", "--tile 300 --threads 2 --point-share 1");
  const auto [forced, forced_version] = run("forced", "--tile 300 --threads 2 --point-share 0.3");
  std::printf("untiled SSIM %.4f (v%d), tiled %.4f (v%d), tiled points only %.4f (v%d), "
              "tiled --point-share 0.3 %.4f (v%d)\n", untiled, untiled_version, tiled,
              tiled_version, points, points_version, forced, forced_version);
  EXPECT_EQ(untiled_version, 3);  // with a layer
  EXPECT_EQ(tiled_version, 3);
  EXPECT_EQ(points_version, 2);
  EXPECT_EQ(forced_version, 3);
  EXPECT_GE(tiled, untiled - 0.01);
  EXPECT_GE(tiled, points + 0.02);
}

}  // namespace
}  // namespace parsimony::scheduler
