// `parsimony dpp compress` / `dpp decompress` (and `dpp contour`, `dpp lines`,
// `dpp sketch`, `batch dpp lines`) through the real binary: the
// SVG output rendered back to pixels, and bad options and bad files, which
// must give the documented exit code, one line on stderr and no output
// (nor a temporary) left behind.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/drawings.h"
#include "tests/support/metrics.h"
#include "tests/support/networks.h"

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;
using io::TempDir;

// A smooth two-way ramp with an antialiased flat disc, 128 x 96: gradients
// that the triangles interpolate and an edge that needs many small ones.
std::string WriteImage(const TempDir& dir, const std::string& name) {
  cv::Mat image(96, 128, CV_8UC3);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(40 + x, 30 + 2 * y, 160 - y / 2);
    }
  }
  cv::circle(image, {70, 45}, 25, cv::Scalar(200, 60, 40), -1, cv::LINE_AA);
  const std::string path = dir.File(name);
  cv::imwrite(path, image);
  return path;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Compresses `image` into `dpp` with a budget that keeps the test quick.
void Compress(const std::string& image, const std::string& dpp) {
  const Outcome o =
      RunParsimony("dpp compress " + image + " -o " + dpp + " --proposals 30000 --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
}

// `svg` rendered by rsvg-convert at width x height over white, as BGR.
cv::Mat RenderSvg(const std::string& svg, int width, int height, const std::string& png) {
  const std::string command = std::string("'") + PARSIMONY_RSVG_CONVERT + "' -w " +
                              std::to_string(width) + " -h " + std::to_string(height) +
                              " -b white -o '" + png + "' '" + svg + "'";
  if (std::system(command.c_str()) != 0) {
    ADD_FAILURE() << "failed: " << command;
    return cv::Mat();
  }
  return cv::imread(png, cv::IMREAD_COLOR);
}

std::set<std::string> FilesIn(const TempDir& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

TEST(DppCliTest, SvgOfTheTrianglesRendersLikeThePngDecode) {
  TempDir dir;
  const std::string in = WriteImage(dir, "img.png");
  Compress(in, dir.File("img.dpp"));

  Outcome o = RunParsimony("dpp decompress " + dir.File("img.dpp") + " -o " + dir.File("d.png") +
                           " --svg " + dir.File("d.svg") + " --report " + dir.File("r.json") +
                           " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string svg = ReadText(dir.File("d.svg"));
  EXPECT_NE(svg.find("width=\"128\" height=\"96\" viewBox=\"0 0 128 96\""), std::string::npos);
  EXPECT_NE(svg.find("gradientUnits=\"userSpaceOnUse\""), std::string::npos);
  const nlohmann::json report = nlohmann::json::parse(ReadText(dir.File("r.json")));
  const int triangles = report["result"]["triangles"].get<int>();
  // One path per triangle; n points, h of them on the hull (3 <= h <= n),
  // make 2n - h - 2 triangles.
  const int points = report["result"]["points"].get<int>();
  EXPECT_EQ(Count(svg, "<path"), triangles);
  EXPECT_GE(triangles, points - 2);
  EXPECT_LE(triangles, 2 * points - 5);
  EXPECT_LE(Count(svg, "<linearGradient"), triangles);
  // Without it, antialiasing leaves seams between the triangles.
  EXPECT_NE(svg.find("shape-rendering=\"crispEdges\""), std::string::npos);

  const cv::Mat decoded = cv::imread(dir.File("d.png"), cv::IMREAD_COLOR);
  const cv::Mat rendered = RenderSvg(dir.File("d.svg"), 128, 96, dir.File("svg.png"));
  ASSERT_FALSE(rendered.empty());
  ASSERT_EQ(rendered.size(), decoded.size());
  const double ssim = testing::Ssim(rendered, decoded);
  std::printf("%d triangles, %zu SVG bytes; SVG vs PNG decode: SSIM %.4f, PSNR %.2f dB\n",
              triangles, svg.size(), ssim, testing::Psnr(rendered, decoded));
  RecordProperty("ssim", std::to_string(ssim));
  EXPECT_GE(ssim, 0.9);

  // --svg alone, at --scale 2: the SVG has the decoded size and no PNG
  // appears; it matches the PNG decoded at that scale.
  const std::set<std::string> before = FilesIn(dir);
  o = RunParsimony("dpp decompress " + dir.File("img.dpp") + " --scale 2 --svg " +
                   dir.File("big.svg") + " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  std::set<std::string> after = FilesIn(dir);
  after.erase("big.svg");
  EXPECT_EQ(after, before);
  EXPECT_NE(ReadText(dir.File("big.svg")).find("viewBox=\"0 0 256 192\""), std::string::npos);
  o = RunParsimony("dpp decompress " + dir.File("img.dpp") + " --scale 2 -o " +
                   dir.File("big.png") + " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const cv::Mat big = RenderSvg(dir.File("big.svg"), 256, 192, dir.File("big_svg.png"));
  ASSERT_FALSE(big.empty());
  const double big_ssim = testing::Ssim(big, cv::imread(dir.File("big.png"), cv::IMREAD_COLOR));
  std::printf("at --scale 2: SSIM %.4f\n", big_ssim);
  EXPECT_GE(big_ssim, 0.9);
}

// A sized run splits its proposals in two runs around the colour step's
// choice; the fewest a user may give still make two valid runs (they once
// made two of 500, which the chain refused).
TEST(DppCliTest, TheFewestProposalsStillFitABudget) {
  TempDir dir;
  const std::string in = WriteImage(dir, "img.png");
  const Outcome o = RunParsimony("dpp compress " + in + " -o " + dir.File("img.dpp") +
                                 " --bytes 400 --proposals 1000 --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const auto bytes = fs::file_size(dir.File("img.dpp"));
  EXPECT_LE(bytes, 400u);
  EXPECT_EQ(o.err, "");
}

TEST(DppCliTest, BadAlphaIsAUsageErrorNamingTheOption) {
  TempDir dir;
  const std::string in = WriteImage(dir, "img.png");
  for (const char* alpha : {"0", "1", "-3", "abc"}) {
    const Outcome o =
        RunParsimony("dpp compress " + in + " -o " + dir.File("x.dpp") + " --alpha " + alpha);
    EXPECT_EQ(o.code, 2) << "--alpha " << alpha;
    EXPECT_EQ(Lines(o.err), 1) << "--alpha " << alpha << ": " << o.err;
    EXPECT_NE(o.err.find("--alpha"), std::string::npos) << o.err;
    EXPECT_FALSE(fs::exists(dir.File("x.dpp")));
  }
}

TEST(DppCliTest, MissingInputFailsTheJobWithOneLine) {
  TempDir dir;
  const std::string missing = dir.File("missing.png");
  const Outcome o = RunParsimony("dpp compress " + missing + " -o " + dir.File("x.dpp"));
  EXPECT_EQ(o.code, 1);
  EXPECT_EQ(Lines(o.err), 1) << o.err;
  EXPECT_NE(o.err.find(missing), std::string::npos) << o.err;
  EXPECT_TRUE(FilesIn(dir).empty());
}

TEST(DppCliTest, BadDppFilesFailWithOneLineAndLeaveNothingBehind) {
  TempDir dir;
  const std::string in = WriteImage(dir, "img.png");
  Compress(in, dir.File("img.dpp"));
  const std::string bytes = ReadText(dir.File("img.dpp"));
  ASSERT_GT(bytes.size(), 20u);
  dir.Write("cut.dpp", bytes.substr(0, bytes.size() / 2));
  dir.Write("foreign.dpp", ReadText(in));  // a PNG under a .dpp name
  dir.Write("empty.dpp", "");
  const std::set<std::string> files = FilesIn(dir);
  for (const char* name : {"cut.dpp", "foreign.dpp", "empty.dpp"}) {
    const Outcome o = RunParsimony("dpp decompress " + dir.File(name) + " -o " +
                                   dir.File("out.png") + " --svg " + dir.File("out.svg"));
    EXPECT_EQ(o.code, 1) << name;
    EXPECT_EQ(Lines(o.err), 1) << name << ": " << o.err;
    EXPECT_NE(o.err.find(name), std::string::npos) << o.err;
    EXPECT_FALSE(fs::exists(dir.File("out.png"))) << name;
    EXPECT_FALSE(fs::exists(dir.File("out.svg"))) << name;
    // Nothing else either: no temporary of an atomic write.
    EXPECT_EQ(FilesIn(dir), files) << name;
  }
}

// `dpp contour`: a generated scene (a polygon with one blue and one red
// scribble) at a small size, so that a run takes about a second.
struct ContourFiles {
  std::string image, scribbles;
  cv::Mat mask;  // the true object
};

ContourFiles WriteContourScene(const TempDir& dir) {
  testing::ContourSceneOptions o;
  o.width = 128;
  o.height = 96;
  const testing::ContourScene scene = testing::GenerateContourScene(o);
  ContourFiles f{dir.File("scene.png"), dir.File("scribbles.png"), scene.mask};
  cv::imwrite(f.image, scene.image);
  cv::imwrite(f.scribbles, scene.scribbles);
  return f;
}

TEST(DppContourCliTest, SvgOutlineCoversTheObject) {
  TempDir dir;
  const ContourFiles f = WriteContourScene(dir);
  const Outcome o = RunParsimony("dpp contour " + f.image + " --scribbles " + f.scribbles +
                                 " -o " + dir.File("out.svg") + " --report " +
                                 dir.File("r.json") + " --proposals 40000 --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  ASSERT_TRUE(fs::exists(dir.File("out.svg")));
  const std::string svg = ReadText(dir.File("out.svg"));
  EXPECT_EQ(Count(svg, "<path"), 1);
  EXPECT_NE(svg.find("fill-rule=\"evenodd\""), std::string::npos);
  const nlohmann::json report = nlohmann::json::parse(ReadText(dir.File("r.json")));
  EXPECT_GE(report["result"]["polygons"].get<int>(), 1);
  EXPECT_GE(report["result"]["vertices"].get<int>(), 3);
  // Rendered over white, the translucent fill tints the object.
  const cv::Mat rendered = RenderSvg(dir.File("out.svg"), 128, 96, dir.File("out.png"));
  ASSERT_FALSE(rendered.empty());
  cv::Mat tinted;
  cv::inRange(rendered, cv::Scalar(0, 0, 0), cv::Scalar(255, 240, 240), tinted);
  const double iou = testing::MaskIoU(tinted, f.mask);
  std::printf("dpp contour at 128 x 96: %d vertices, rendered IoU %.3f\n",
              report["result"]["vertices"].get<int>(), iou);
  EXPECT_GE(iou, 0.85);
}

TEST(DppContourCliTest, MissingScribblesOptionIsAUsageError) {
  TempDir dir;
  const ContourFiles f = WriteContourScene(dir);
  const Outcome o = RunParsimony("dpp contour " + f.image + " -o " + dir.File("out.svg"));
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.err), 1) << o.err;
  EXPECT_NE(o.err.find("--scribbles"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir.File("out.svg")));
}

TEST(DppContourCliTest, BadAlphaIsAUsageErrorNamingTheOption) {
  TempDir dir;
  const ContourFiles f = WriteContourScene(dir);
  const Outcome o = RunParsimony("dpp contour " + f.image + " --scribbles " + f.scribbles +
                                 " -o " + dir.File("out.svg") + " --alpha 1");
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.err), 1) << o.err;
  EXPECT_NE(o.err.find("--alpha"), std::string::npos) << o.err;
}

TEST(DppLinesCliTest, BadPolarityOrCoarseFactorIsAUsageErrorNamingTheOption) {
  TempDir dir;
  const std::string in = dir.File("in.png");
  cv::imwrite(in, cv::Mat(64, 64, CV_8UC1, cv::Scalar(255)));
  for (const std::string bad : {"--polarity purple", "--coarse 100", "--coarse -1"}) {
    const Outcome o = RunParsimony("dpp lines " + in + " -o " + dir.File("out.svg") + " " + bad);
    EXPECT_EQ(o.code, 2) << bad;
    EXPECT_EQ(Lines(o.err), 1) << bad << ": " << o.err;
    EXPECT_NE(o.err.find(bad.substr(0, bad.find(' '))), std::string::npos) << o.err;
    EXPECT_FALSE(fs::exists(dir.File("out.svg"))) << bad;
  }
}

TEST(DppContourCliTest, BadScribblesFailWithOneLineThatSaysWhatToDo) {
  TempDir dir;
  const ContourFiles f = WriteContourScene(dir);
  const cv::Mat scribbles = cv::imread(f.scribbles, cv::IMREAD_COLOR);
  cv::Mat small;
  cv::resize(scribbles, small, cv::Size(64, 48), 0, 0, cv::INTER_NEAREST);
  cv::imwrite(dir.File("small.png"), small);
  cv::Mat blue, no_blue = scribbles.clone();
  cv::inRange(scribbles, cv::Scalar(255, 0, 0), cv::Scalar(255, 0, 0), blue);
  no_blue.setTo(cv::Scalar(255, 255, 255), blue);
  cv::imwrite(dir.File("no_blue.png"), no_blue);
  const struct {
    std::string file, expected;
  } cases[] = {
      {"small.png",
       "scribbles are 64x48 but the image is 128x96: draw them on a copy of the image"},
      {"no_blue.png", "draw at least one blue (object) and one red (background) stroke"},
      {"missing.png", "missing.png"},
  };
  for (const auto& c : cases) {
    const Outcome o = RunParsimony("dpp contour " + f.image + " --scribbles " + dir.File(c.file) +
                                   " -o " + dir.File("out.svg"));
    EXPECT_EQ(o.code, 1) << c.file;
    EXPECT_EQ(Lines(o.err), 1) << c.file << ": " << o.err;
    EXPECT_NE(o.err.find(c.expected), std::string::npos) << o.err;
    EXPECT_FALSE(fs::exists(dir.File("out.svg"))) << c.file;
  }
}

// `dpp lines` and `dpp sketch`: small generated images (a 200 x 160 tile
// grid, a 192 x 192 clean drawing) and --proposals 40000, so that a run
// takes about a second.
std::string WriteTileGrid(const TempDir& dir, const std::string& name, uint64_t seed = 1) {
  testing::TileGridOptions o;
  o.width = 200;
  o.height = 160;
  o.tile_px = 56;
  o.seed = seed;
  const std::string path = dir.File(name);
  fs::create_directories(fs::path(path).parent_path());
  cv::imwrite(path, testing::GenerateTileGrid(o).image);
  return path;
}

std::string WriteCleanDrawing(const TempDir& dir, const std::string& name) {
  testing::DrawingOptions o;
  o.width = 192;
  o.height = 192;
  o.num_curves = 4;
  o.margin = 16;
  o.seed = 3;
  const std::string path = dir.File(name);
  cv::imwrite(path, testing::GenerateDrawing(o).image);
  return path;
}

constexpr const char* kQuick = " --proposals 40000 --quiet";

TEST(DppLinesCliTest, TileGridGivesPolylinesInSvgAndReport) {
  TempDir dir;
  const std::string in = WriteTileGrid(dir, "tiles.png");
  const Outcome o = RunParsimony("dpp lines " + in + " -o " + dir.File("out.svg") + " --report " +
                                 dir.File("r.json") + kQuick);
  ASSERT_EQ(o.code, 0) << o.err;
  ASSERT_TRUE(fs::exists(dir.File("out.svg")));
  const std::string svg = ReadText(dir.File("out.svg"));
  EXPECT_NE(svg.find("viewBox=\"0 0 200 160\""), std::string::npos);
  // All polylines go into one stroked path; at least one subpath in it.
  EXPECT_EQ(Count(svg, "<path"), 1);
  EXPECT_GE(Count(svg, " d=\"M"), 1) << svg;
  const nlohmann::json report = nlohmann::json::parse(ReadText(dir.File("r.json")));
  EXPECT_EQ(report["status"], "ok");
  const int polylines = report["result"]["polylines"].get<int>();
  EXPECT_GE(polylines, 1);
  EXPECT_GE(report["result"]["active_edges"].get<int>(), polylines);
  EXPECT_GT(report["result"]["length_px"].get<double>(), 0);
  EXPECT_EQ(report["options"]["proposals"], 40000);
  std::printf("dpp lines at 200 x 160: %d polylines, %.0f px, %.2f s\n", polylines,
              report["result"]["length_px"].get<double>(), report["seconds"].get<double>());
  // Without --quiet stdout is the brief line, which says the same.
  const Outcome loud = RunParsimony("dpp lines " + in + " -o " + dir.File("loud.svg") +
                                    " --proposals 40000");
  ASSERT_EQ(loud.code, 0) << loud.err;
  EXPECT_EQ(Lines(loud.out), 1) << loud.out;
  EXPECT_NE(loud.out.find(std::to_string(polylines) + " polylines"), std::string::npos)
      << loud.out;
}

TEST(DppLinesCliTest, BadOptionsAreUsageErrorsNamingTheOption) {
  TempDir dir;
  const std::string in = WriteTileGrid(dir, "tiles.png");
  const struct {
    std::string args, option;
  } cases[] = {
      {"--alpha 0", "--alpha"},
      {"--alpha 1.5", "--alpha"},
      {"--band 0.1", "--band"},
      {"--proposals 10", "--proposals"},
  };
  for (const auto& c : cases) {
    const Outcome o =
        RunParsimony("dpp lines " + in + " -o " + dir.File("out.svg") + " " + c.args);
    EXPECT_EQ(o.code, 2) << c.args;
    EXPECT_EQ(Lines(o.err), 1) << c.args << ": " << o.err;
    EXPECT_NE(o.err.find(c.option), std::string::npos) << c.args << ": " << o.err;
    EXPECT_FALSE(fs::exists(dir.File("out.svg"))) << c.args;
  }
}

std::string RunLines(const std::string& in, const std::string& out, const std::string& extra,
                     const std::string& env) {
  const Outcome o =
      RunParsimony("dpp lines " + in + " -o " + out + " --chains 2" + kQuick + extra, env);
  EXPECT_EQ(o.code, 0) << extra << " " << env << ": " << o.err;
  return ReadText(out);
}

TEST(DppLinesCliTest, SameSeedSameSvgForOneAndTwoThreadsAndOtherSeedDiffers) {
  TempDir dir;
  const std::string in = WriteTileGrid(dir, "tiles.png");
  // Default --threads (all cores): only OMP_NUM_THREADS differs.
  const std::string one = RunLines(in, dir.File("t1.svg"), "", "OMP_NUM_THREADS=1");
  const std::string two = RunLines(in, dir.File("t2.svg"), "", "OMP_NUM_THREADS=2");
  ASSERT_FALSE(one.empty());
  EXPECT_TRUE(one == two) << "dpp lines --chains 2: SVGs differ between OMP_NUM_THREADS=1 ("
                          << one.size() << " bytes) and OMP_NUM_THREADS=2 (" << two.size()
                          << " bytes)";
  // --seed is a flag of every job command (not a top-level one).
  const std::string other =
      RunLines(in, dir.File("s2.svg"), " --seed 2", "OMP_NUM_THREADS=2");
  ASSERT_FALSE(other.empty());
  EXPECT_TRUE(other != two) << "dpp lines: --seed 2 gives the same SVG as --seed 1";
}

TEST(DppLinesCliTest, BatchRecordsTheCorruptFileAndWritesTheOthers) {
  TempDir dir;
  WriteTileGrid(dir, "in/a.png", 1);
  WriteTileGrid(dir, "in/b.png", 2);
  dir.Write("in/bad.png", "not a png");
  const std::string out = dir.File("out");
  const Outcome o = RunParsimony("batch dpp lines " + dir.File("in") + " -o " + out +
                                 " --proposals 40000");
  // A batch with a failed job finishes and exits 1 (scheduler/cli.cc).
  EXPECT_EQ(o.code, 1) << o.err;
  EXPECT_NE(o.err.find("bad.png"), std::string::npos) << o.err;
  EXPECT_NE(o.out.find("3 input(s), 2 done now, 0 already done, 1 failed"), std::string::npos)
      << o.out;
  for (const char* stem : {"a", "b"}) {
    const std::string svg = out + "/" + stem + ".svg";
    ASSERT_TRUE(fs::exists(svg)) << svg;
    EXPECT_GE(Count(ReadText(svg), " d=\"M"), 1) << svg;
    const nlohmann::json report = nlohmann::json::parse(ReadText(out + "/" + stem + ".json"));
    EXPECT_EQ(report["status"], "ok") << stem;
    EXPECT_GE(report["result"]["polylines"].get<int>(), 1) << stem;
  }
  EXPECT_FALSE(fs::exists(out + "/bad.svg"));
  // The failure is in the journal and in the job's own report.
  std::ifstream journal(out + "/journal.jsonl");
  std::string line;
  std::vector<nlohmann::json> entries;
  while (std::getline(journal, line)) entries.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(entries.size(), 3u);
  int failed = 0;
  for (const nlohmann::json& e : entries) {
    const bool bad = fs::path(e["input"].get<std::string>()).filename() == "bad.png";
    EXPECT_EQ(e["status"], bad ? "failed" : "ok") << e.dump();
    if (bad) {
      ++failed;
      ASSERT_TRUE(e.contains("message")) << e.dump();
      EXPECT_NE(e["message"].get<std::string>().find("bad.png"), std::string::npos) << e.dump();
    }
  }
  EXPECT_EQ(failed, 1);
  const nlohmann::json bad_report = nlohmann::json::parse(ReadText(out + "/bad.json"));
  EXPECT_EQ(bad_report["status"], "failed");
  for (const auto& f : fs::directory_iterator(out)) {
    EXPECT_EQ(f.path().string().find(".tmp."), std::string::npos) << f.path();
  }
}

TEST(DppSketchCliTest, CleanDrawingGivesCurvesInSvg) {
  TempDir dir;
  const std::string in = WriteCleanDrawing(dir, "drawing.png");
  const Outcome o = RunParsimony("dpp sketch " + in + " -o " + dir.File("out.svg") +
                                 " --report " + dir.File("r.json") + kQuick);
  ASSERT_EQ(o.code, 0) << o.err;
  ASSERT_TRUE(fs::exists(dir.File("out.svg")));
  const std::string svg = ReadText(dir.File("out.svg"));
  EXPECT_NE(svg.find("viewBox=\"0 0 192 192\""), std::string::npos);
  const nlohmann::json report = nlohmann::json::parse(ReadText(dir.File("r.json")));
  const int curves = report["result"]["curves"].get<int>();
  EXPECT_GE(curves, 1);
  // One path per cubic curve.
  EXPECT_EQ(Count(svg, "<path id=\"curve-"), curves);
  EXPECT_GE(Count(svg, " C"), 1) << svg;
  std::printf("dpp sketch at 192 x 192: %d curves, %.2f s\n", curves,
              report["seconds"].get<double>());
}

TEST(DppSketchCliTest, LambdaOneIsAUsageError) {
  TempDir dir;
  const std::string in = WriteCleanDrawing(dir, "drawing.png");
  const Outcome o = RunParsimony("dpp sketch " + in + " -o " + dir.File("out.svg") + " --lambda 1");
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.err), 1) << o.err;
  EXPECT_NE(o.err.find("--lambda"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir.File("out.svg")));
}

}  // namespace
}  // namespace parsimony::scheduler
