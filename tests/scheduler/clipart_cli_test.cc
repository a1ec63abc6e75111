// `parsimony clipart` as a user runs it: the SVG and report it writes, the
// same file for any thread count, the same picture in rsvg-convert and in
// headless Chromium, and one-line errors for bad input.
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/cliparts.h"
#include "tests/support/metrics.h"

namespace parsimony::scheduler {
namespace {

using io::TempDir;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

bool Shell(const std::string& command) { return std::system(command.c_str()) == 0; }

// A generated clipart written as PNG.
std::string WriteClipart(const TempDir& dir, const std::string& name, uint64_t seed) {
  const testing::Clipart c = testing::MakeClipart({224, 2, 1}, seed);
  const std::string path = dir.File(name);
  cv::imwrite(path, c.image);
  return path;
}

TEST(ClipartCliTest, WritesLayersAndAReport) {
  TempDir dir;
  const std::string in = WriteClipart(dir, "in.png", 21);
  const Outcome o = RunParsimony("clipart " + in + " -o " + dir.File("out.svg") + " --report " +
                                 dir.File("r.json") + " --threads 1");
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json r = nlohmann::json::parse(ReadAll(dir.File("r.json")))["result"];
  const int layers = r["num_layers"];
  EXPECT_GE(layers, 3);
  EXPECT_GE(r["semi_transparent_layers"].get<int>(), 1);
  EXPECT_EQ(static_cast<int>(r["layers"].size()), layers);
  EXPECT_GT(r["search"]["nodes"].get<int>(), 0);
  EXPECT_TRUE(r["timings_s"].contains("search"));
  const std::string svg = ReadAll(dir.File("out.svg"));
  EXPECT_EQ(Count(svg, "<path"), layers);
  EXPECT_EQ(Count(svg, "<linearGradient"), layers);
  EXPECT_NE(o.out.find("semi-transparent"), std::string::npos) << o.out;
}

TEST(ClipartCliTest, SameFileForAnyThreadCount) {
  TempDir dir;
  const std::string in = WriteClipart(dir, "in.png", 22);
  for (const char* t : {"1", "2"}) {
    const Outcome o = RunParsimony("clipart " + in + " -o " + dir.File(std::string("t") + t + ".svg") +
                                   " --quiet --threads " + t);
    ASSERT_EQ(o.code, 0) << o.err;
  }
  EXPECT_EQ(ReadAll(dir.File("t1.svg")), ReadAll(dir.File("t2.svg")));
}

TEST(ClipartCliTest, RendersTheSameInRsvgAndChromium) {
  TempDir dir;
  const std::string in = WriteClipart(dir, "in.png", 23);
  ASSERT_EQ(RunParsimony("clipart " + in + " -o " + dir.File("c.svg") + " --quiet").code, 0);
  ASSERT_TRUE(Shell(std::string("'") + PARSIMONY_RSVG_CONVERT + "' -b white -o '" +
                  dir.File("rsvg.png") + "' '" + dir.File("c.svg") + "'"));
  ASSERT_TRUE(Shell(std::string("'") + PARSIMONY_CHROMIUM +
                  "' --headless=new --no-sandbox --disable-gpu --hide-scrollbars "
                  "--force-device-scale-factor=1 --window-size=224,224 --screenshot='" +
                  dir.File("chromium.png") + "' 'file://" + dir.File("c.svg") + "' >/dev/null 2>&1"));
  const cv::Mat a = cv::imread(dir.File("rsvg.png"), cv::IMREAD_COLOR);
  const cv::Mat b = cv::imread(dir.File("chromium.png"), cv::IMREAD_COLOR);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_GE(testing::Ssim(a, b), 0.99);
}

TEST(ClipartCliTest, FullyTransparentImageGivesOneWhiteLayer) {
  TempDir dir;
  cv::Mat clear(40, 60, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  cv::imwrite(dir.File("clear.png"), clear);
  const Outcome o = RunParsimony("clipart " + dir.File("clear.png") + " -o " + dir.File("c.svg") +
                                 " --report " + dir.File("r.json") + " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json r = nlohmann::json::parse(ReadAll(dir.File("r.json")))["result"];
  EXPECT_EQ(r["num_layers"], 1);
  EXPECT_NE(ReadAll(dir.File("c.svg")).find("#ffffff"), std::string::npos);
}

TEST(ClipartCliTest, BadInputsAreOneLineErrors) {
  TempDir dir;
  const std::string in = WriteClipart(dir, "in.png", 24);
  cv::imwrite(dir.File("small.png"), cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(9)));
  struct Case {
    std::string args;
    int code;
    std::string says;
  };
  const Case cases[] = {
      {"--segmentation " + dir.File("small.png"), 1, "of the image's size"},
      {"--opaque 12", 2, "expected a point as x,y"},
      {"--opaque 9999,3", 1, "outside the 224x224 image"},
      {"--lambda 2", 2, "--lambda"},
      {"--max-regions 2", 1, "--max-regions 2"},
  };
  for (const Case& c : cases) {
    const Outcome o = RunParsimony("clipart " + in + " -o " + dir.File("x.svg") + " " + c.args);
    EXPECT_EQ(o.code, c.code) << c.args << ": " << o.err;
    EXPECT_NE(o.err.find(c.says), std::string::npos) << c.args << ": " << o.err;
    EXPECT_EQ(Count(o.err, "\n"), 1) << c.args << ": " << o.err;
    EXPECT_FALSE(std::ifstream(dir.File("x.svg")).good()) << c.args;
  }
}

TEST(ClipartCliTest, BatchRunsClipartOnADirectory) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  WriteClipart(dir, "in/a.png", 25);
  WriteClipart(dir, "in/b.png", 26);
  const Outcome o = RunParsimony("batch clipart " + dir.File("in") + " -o " + dir.File("out") +
                                 " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(ReadAll(dir.File("out/a.svg")).find("<linearGradient"), std::string::npos);
  EXPECT_NE(ReadAll(dir.File("out/b.svg")).find("<linearGradient"), std::string::npos);
}

}  // namespace
}  // namespace parsimony::scheduler
