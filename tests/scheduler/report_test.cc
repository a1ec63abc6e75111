// `parsimony report`: real batches (sketch with a corrupt input, dpp
// compress) run by the binary, their page written by RunReportCommand and
// opened in headless Chromium, which must decode every picture, log no
// console error and draw something; and hand-written batch directories for
// what a real one rarely holds (shards, superseded and torn journal lines,
// names that need escaping, a broken output, reports without a trace).
#include "scheduler/report_command.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/drawings.h"
#include "tests/support/photos.h"

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;
using io::TempDir;

void WriteText(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

// What headless Chromium made of a page.
struct Browsed {
  std::string dom;                            // --dump-dom, after the load event
  std::vector<std::string> console;           // console messages and uncaught errors
  int images_loaded = -1, images_total = -1;  // <body data-images-*>; -1: not set
};

Browsed Browse(const std::string& page) {
  const std::string err = page + ".chromium.err";
  const std::string dom = page + ".dom";
  const std::string cmd = Quoted(PARSIMONY_CHROMIUM) +
                          " --headless --no-sandbox --disable-gpu --enable-logging=stderr --v=0 "
                          "--virtual-time-budget=5000 --dump-dom " +
                          Quoted("file://" + fs::absolute(page).string()) + " >" + Quoted(dom) +
                          " 2>" + Quoted(err);
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  Browsed b;
  b.dom = ReadAll(dom);
  std::istringstream lines(ReadAll(err));
  for (std::string line; std::getline(lines, line);) {
    if (line.find(":CONSOLE") != std::string::npos || line.find("Uncaught") != std::string::npos) {
      b.console.push_back(line);
    }
  }
  std::smatch m;
  if (std::regex_search(b.dom, m, std::regex("<body[^>]*"))) {
    const std::string body = m[0];
    if (std::regex_search(body, m, std::regex("data-images-loaded=\"(\\d+)\""))) {
      b.images_loaded = std::stoi(m[1]);
    }
    if (std::regex_search(body, m, std::regex("data-images-total=\"(\\d+)\""))) {
      b.images_total = std::stoi(m[1]);
    }
  }
  return b;
}

cv::Mat Screenshot(const std::string& page, const std::string& png) {
  const std::string cmd = Quoted(PARSIMONY_CHROMIUM) +
                          " --headless --no-sandbox --disable-gpu --hide-scrollbars "
                          "--window-size=1200,1600 --screenshot=" +
                          Quoted(png) + " " + Quoted("file://" + fs::absolute(page).string()) +
                          " >/dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  return cv::imread(png, cv::IMREAD_GRAYSCALE);
}

// The number of x,y pairs in each <polyline points="..."> of `html`.
std::vector<int> PolylineLengths(const std::string& html) {
  std::vector<int> lengths;
  const std::regex polyline("<polyline[^>]*points=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), polyline);
       it != std::sregex_iterator(); ++it) {
    std::istringstream pairs((*it)[1].str());
    int n = 0;
    for (std::string pair; pairs >> pair;) n += pair.find(',') != std::string::npos;
    lengths.push_back(n);
  }
  return lengths;
}

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

int Report(const std::vector<std::string>& args) {
  ::testing::internal::CaptureStdout();
  const int code = RunReportCommand(args);
  ::testing::internal::GetCapturedStdout();
  return code;
}

// Two batches the real binary runs once for the suite: sketch on three
// small drawings and a corrupt file (one failure), dpp compress on two
// colour images.
class RealBatchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new TempDir();
    const std::string in = root_->File("in");
    fs::create_directories(in);
    for (int i = 0; i < 3; ++i) {
      testing::DrawingOptions o;
      o.width = 96;
      o.height = 64;
      o.num_curves = 3;
      o.margin = 8;
      o.seed = 11 + i;
      cv::imwrite(in + "/drawing" + std::to_string(i) + ".png", testing::GenerateDrawing(o).image);
    }
    WriteText(in + "/corrupt.png", "\x89PNG\r\n\x1a\n but then nothing an image holds");
    const Outcome sketch = RunParsimony("batch sketch " + in + " -o " + root_->File("sketch") +
                                        " --quiet --threads 2");
    ASSERT_EQ(sketch.code, 1) << sketch.err;  // the corrupt file fails, the rest go on
    const std::string photos = root_->File("photos");
    fs::create_directories(photos);
    for (int i = 0; i < 2; ++i) {
      cv::imwrite(photos + "/photo" + std::to_string(i) + ".png", testing::PhotoLike(64, 5 + i));
    }
    const Outcome dpp = RunParsimony("batch dpp compress " + photos + " -o " + root_->File("dpp") +
                                     " --points 80 --proposals 4000 --quiet --threads 2");
    ASSERT_EQ(dpp.code, 0) << dpp.err;
    ASSERT_EQ(Report({root_->File("sketch")}), 0);
    ASSERT_EQ(Report({root_->File("dpp"), "-o", root_->File("dpp.html")}), 0);
  }
  static void TearDownTestSuite() {
    delete root_;
    root_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(root_, nullptr); }

  static TempDir* root_;
};
TempDir* RealBatchTest::root_ = nullptr;

TEST_F(RealBatchTest, SketchPageShowsEveryPictureWithoutConsoleErrors) {
  const Browsed b = Browse(root_->File("sketch/index.html"));
  // 3 inputs and 3 outputs; the corrupt input has no picture.
  EXPECT_EQ(b.images_total, 6) << b.dom.substr(0, 2000);
  EXPECT_EQ(b.images_loaded, b.images_total);
  EXPECT_TRUE(b.console.empty()) << b.console.front();
}

TEST_F(RealBatchTest, FailureComesFirstWithItsMessage) {
  const std::string html = ReadAll(root_->File("sketch/index.html"));
  const size_t failure = html.find("class=\"card failed\"");
  const size_t first_ok = html.find("class=\"card ok\"");
  ASSERT_NE(failure, std::string::npos);
  ASSERT_NE(first_ok, std::string::npos);
  EXPECT_LT(failure, first_ok);
  const size_t message = html.find("corrupt.png", failure);
  EXPECT_LT(message, first_ok);
  // The loader's own words, as the journal recorded them.
  const nlohmann::json failed = [&] {
    std::istringstream lines(ReadAll(root_->File("sketch/journal.jsonl")));
    for (std::string line; std::getline(lines, line);) {
      const nlohmann::json j = nlohmann::json::parse(line);
      if (j["status"] == "failed") return j;
    }
    return nlohmann::json();
  }();
  ASSERT_TRUE(failed.contains("message"));
  const std::string words = failed["message"].get<std::string>().substr(0, 20);
  EXPECT_NE(html.find(words, failure), std::string::npos) << words;
  EXPECT_LT(html.find(words, failure), first_ok);
  EXPECT_EQ(Count(html, "class=\"card ok\""), 3);
  EXPECT_NE(html.find("<td id=\"failed\">1</td>"), std::string::npos);
  EXPECT_NE(html.find("<td id=\"done\">3</td>"), std::string::npos);
}

TEST_F(RealBatchTest, EveryResultHasAnEnergyPlot) {
  for (const std::string page : {"sketch/index.html", "dpp.html"}) {
    const std::string html = ReadAll(root_->File(page));
    const std::vector<int> lengths = PolylineLengths(html);
    // One plot per result, now that reports carry a trace.
    EXPECT_EQ(static_cast<int>(lengths.size()), Count(html, "class=\"card ok\"")) << page;
    for (int n : lengths) EXPECT_GE(n, 2) << page;
    EXPECT_NE(html.find("best energy</text>"), std::string::npos) << page;
  }
}

TEST_F(RealBatchTest, ScreenshotIsNotBlank) {
  const cv::Mat shot = Screenshot(root_->File("sketch/index.html"), root_->File("sketch.png"));
  ASSERT_FALSE(shot.empty());
  EXPECT_EQ(shot.cols, 1200);
  cv::Scalar mean, stddev;
  cv::meanStdDev(shot, mean, stddev);
  EXPECT_GT(stddev[0], 15) << "mean " << mean[0];
}

TEST_F(RealBatchTest, DppPointsAreDecodedIntoThePage) {
  const Browsed b = Browse(root_->File("dpp.html"));
  EXPECT_EQ(b.images_total, 4);
  EXPECT_EQ(b.images_loaded, b.images_total);
  EXPECT_TRUE(b.console.empty()) << b.console.front();
  const std::string html = ReadAll(root_->File("dpp.html"));
  EXPECT_EQ(Count(html, "decoded, 64&times;64 from "), 2);
  EXPECT_NE(html.find("<th>bytes</th>"), std::string::npos);
  // Self-contained: no picture, style or script from anywhere else.
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("href=\"http"), std::string::npos);
  EXPECT_EQ(Count(html, "src=\"data:image/png;base64,"), 4);
}

TEST_F(RealBatchTest, RelativeInputsAreFoundFromAnotherDirectory) {
  // The batch given relative paths, the report run from elsewhere.
  const std::string cwd = fs::current_path().string();
  fs::current_path(root_->path());
  const Outcome o = RunParsimony("batch sketch in/drawing0.png -o rel --quiet --threads 2");
  fs::current_path(cwd);
  ASSERT_EQ(o.code, 0) << o.err;
  ASSERT_EQ(Report({root_->File("rel")}), 0);
  const std::string html = ReadAll(root_->File("rel/index.html"));
  EXPECT_EQ(html.find("not found"), std::string::npos);
  EXPECT_EQ(Count(html, "<img src=\"data:"), 2);
}

// A batch directory written by hand.
class HandWrittenBatchTest : public ::testing::Test {
 protected:
  std::string Dir() const { return dir_.File("batch"); }

  // A report as a batch writes it, with `trace` unless null.
  void WriteReport(const std::string& stem, const std::string& input, const nlohmann::json& trace,
                   const std::string& status = "ok") {
    nlohmann::json r = {{"command", "sketch"},
                        {"input", input},
                        {"output", Dir() + "/" + stem + ".svg"},
                        {"status", status},
                        {"options", {{"output", Dir()}}},
                        {"seconds", 0.5}};
    if (status == "ok") {
      r["result"] = {{"curves", 2},
                     {"control_points", 8},
                     {"run", {{"initial_energy", 9.0}, {"best_energy", 4.0}, {"proposals", 1000}}}};
    } else {
      r["message"] = "broken <input> & \"quoted\"";
    }
    if (!trace.is_null()) r["trace"] = trace;
    WriteText(Dir() + "/" + stem + ".json", r.dump(2));
  }
  std::string WriteSvg(const std::string& stem) {
    const std::string path = Dir() + "/" + stem + ".svg";
    WriteText(path,
              "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"40\" height=\"30\">"
              "<path d=\"M 2 2 L 38 28\" stroke=\"#000\" stroke-width=\"3\"/></svg>\n");
    return path;
  }
  std::string WriteInput(const std::string& name) {
    const std::string path = dir_.File("in/" + name);
    fs::create_directories(fs::path(path).parent_path());
    cv::Mat image(30, 40, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::line(image, {2, 2}, {38, 28}, cv::Scalar(0, 0, 0), 3);
    cv::imwrite(path, image);
    return path;
  }
  static std::string Line(const std::string& input, const std::string& status,
                          const std::string& stem, const std::string& dir) {
    nlohmann::json j = {{"input", input}, {"key", input}, {"status", status}, {"seconds", 0.5}};
    if (status == "ok") j["outputs"] = {dir + "/" + stem + ".svg", dir + "/" + stem + ".json"};
    if (status == "failed") j["message"] = "broken <input> & \"quoted\"";
    return j.dump() + "\n";
  }

  TempDir dir_;
};

TEST_F(HandWrittenBatchTest, ShardsSupersededAndTornLinesEscapingAndMissingTraces) {
  const nlohmann::json trace = {{"x", "proposals"},
                                {"points", {{100, 9.0}, {1000, 6.5}, {10000, 4.0}}}};
  const std::string a = WriteInput("a.png");
  const std::string b = WriteInput("b<&>\"'.png");  // a name that needs escaping
  const std::string c = WriteInput("c.png");
  WriteSvg("a");
  WriteSvg("b");
  WriteReport("a", a, trace);
  WriteReport("b", b, nullptr);  // no trace
  WriteReport("c", c, nullptr, "failed");
  // Shard 0 first failed `a`, then a retry succeeded; its last line is torn.
  WriteText(Dir() + "/journal.shard-0-of-2.jsonl",
            Line(a, "failed", "a", Dir()) + Line(a, "ok", "a", Dir()) + "{\"input\": \"" + c);
  nlohmann::json b_line = nlohmann::json::parse(Line(b, "ok", "b", Dir()));
  b_line["cut"] = "stopped at --time-limit 1 s; the best result so far was written";
  WriteText(Dir() + "/journal.shard-1-of-2.jsonl",
            b_line.dump() + "\n" + Line(c, "failed", "c", Dir()));
  // The plan lists one more input, that no shard has run yet.
  nlohmann::json plan = {
      {"command", "sketch"}, {"shard_count", 2}, {"inputs", nlohmann::json::array()}};
  for (const std::string& input : {a, b, c, dir_.File("in/d.png")}) {
    plan["inputs"].push_back({{"input", input}, {"key", input}});
  }
  WriteText(Dir() + "/batch-plan.json", plan.dump());
  ASSERT_EQ(Report({Dir()}), 0);
  const std::string html = ReadAll(Dir() + "/index.html");
  EXPECT_NE(html.find("<td id=\"done\">2</td>"), std::string::npos);
  EXPECT_NE(html.find("<td id=\"failed\">1</td>"), std::string::npos);
  EXPECT_NE(html.find("<th>journals</th><td>2</td>"), std::string::npos);
  EXPECT_NE(html.find("<td id=\"cut\">1</td>"), std::string::npos);
  EXPECT_NE(html.find("stopped at --time-limit 1 s"), std::string::npos);
  EXPECT_NE(html.find("<td id=\"not-run\">1</td>"), std::string::npos);
  EXPECT_NE(html.find("<li>" + dir_.File("in/d.png") + "</li>"), std::string::npos);
  EXPECT_EQ(html.find("b<&>"), std::string::npos);
  EXPECT_NE(html.find("b&lt;&amp;&gt;&quot;&#39;.png"), std::string::npos);
  EXPECT_NE(html.find("broken &lt;input&gt; &amp; &quot;quoted&quot;"), std::string::npos);
  EXPECT_EQ(html.find("<input>"), std::string::npos);
  EXPECT_EQ(Count(html, "no energy trace recorded"), 1);
  const std::vector<int> lengths = PolylineLengths(html);
  ASSERT_EQ(lengths.size(), 1u);
  EXPECT_EQ(lengths[0], 3);
  EXPECT_NE(html.find("proposals (log scale)"), std::string::npos);

  const Browsed page = Browse(Dir() + "/index.html");
  EXPECT_EQ(page.images_total, 5);  // a, b: input and output; c: its input
  EXPECT_EQ(page.images_loaded, 5);
  EXPECT_TRUE(page.console.empty()) << page.console.front();
}

TEST_F(HandWrittenBatchTest, TheBrowserCheckSeesBrokenPicturesAndScriptErrors) {
  const std::string a = WriteInput("a.png");
  WriteText(Dir() + "/a.svg",
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"40\"");  // cut short
  WriteReport("a", a, nullptr);
  WriteText(Dir() + "/journal.jsonl", Line(a, "ok", "a", Dir()));
  ASSERT_EQ(Report({Dir()}), 0);
  const Browsed page = Browse(Dir() + "/index.html");
  EXPECT_EQ(page.images_total, 2);
  EXPECT_EQ(page.images_loaded, 1);

  WriteText(dir_.File("bad.html"), "<html><body><script>noSuchFunction();</script></body></html>");
  EXPECT_EQ(Browse(dir_.File("bad.html")).console.size(), 1u);
}

TEST_F(HandWrittenBatchTest, LargeSvgOutputsAreLinkedRelativeToThePage) {
  const std::string a = WriteInput("a.png");
  WriteSvg("a");
  WriteReport("a", a, nullptr);
  WriteText(Dir() + "/journal.jsonl", Line(a, "ok", "a", Dir()));
  // The page elsewhere: the link goes up and back into the batch.
  fs::create_directories(dir_.File("pages"));
  ASSERT_EQ(Report({Dir(), "-o", dir_.File("pages/report.html")}), 0);
  EXPECT_NE(ReadAll(dir_.File("pages/report.html")).find("src=\"data:image/svg+xml;base64,"),
            std::string::npos);
  BatchReportOptions options;
  options.batch_dir = Dir();
  options.output = dir_.File("pages/linked.html");
  options.max_embedded_svg_bytes = 0;
  ASSERT_TRUE(WriteBatchReport(options).ok());
  EXPECT_NE(ReadAll(options.output).find("src=\"../batch/a.svg\""), std::string::npos);
  const Browsed page = Browse(options.output);
  EXPECT_EQ(page.images_loaded, 2);
  EXPECT_EQ(page.images_total, 2);
}

TEST(ReportCommandTest, OptionsDefaultsAreValidOnceADirectoryIsGiven) {
  BatchReportOptions options;
  EXPECT_FALSE(options.Check().ok());
  options.batch_dir = "x";
  EXPECT_TRUE(options.Check().ok());
  options.max_image_px = 8;
  EXPECT_NE(options.Check().message().find("max_image_px"), std::string::npos);
}

TEST(ReportCommandTest, UsageErrorsAndMissingDirectories) {
  TempDir dir;
  auto run = [](const std::vector<std::string>& args, std::string* err) {
    ::testing::internal::CaptureStderr();
    const int code = Report(args);
    *err = ::testing::internal::GetCapturedStderr();
    return code;
  };
  std::string err;
  EXPECT_EQ(run({}, &err), 2);
  EXPECT_NE(err.find("DIR"), std::string::npos);
  EXPECT_EQ(run({dir.File("missing")}, &err), 1);
  EXPECT_EQ(Lines(err), 1);
  EXPECT_NE(err.find("does not exist"), std::string::npos) << err;
  EXPECT_EQ(run({dir.path()}, &err), 2);  // no journal
  EXPECT_EQ(Lines(err), 1);
  EXPECT_NE(err.find("parsimony batch"), std::string::npos) << err;
  EXPECT_EQ(run({dir.Write("file.txt", "x")}, &err), 2);
  EXPECT_NE(err.find("not a directory"), std::string::npos) << err;
  WriteText(dir.File("b/journal.jsonl"), "");
  EXPECT_EQ(run({dir.File("b"), "-o", dir.File("page.txt")}, &err), 2);
  EXPECT_NE(err.find("page.html"), std::string::npos) << err;
  EXPECT_EQ(run({dir.File("b"), "--image-px", "2"}, &err), 2);
  EXPECT_NE(err.find("--image-px 2"), std::string::npos) << err;
  EXPECT_EQ(run({dir.File("b")}, &err), 0);  // an empty batch is a page too
  EXPECT_NE(ReadAll(dir.File("b/index.html")).find("No input has succeeded yet"), std::string::npos);
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(RunReportCommand({"--help"}), 0);
  EXPECT_NE(::testing::internal::GetCapturedStdout().find("-o"), std::string::npos);
}

}  // namespace
}  // namespace parsimony::scheduler
