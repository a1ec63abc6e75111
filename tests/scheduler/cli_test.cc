// Runs the real `parsimony` binary as a user would, and checks exit codes,
// messages, reports, and that batches resume and shard correctly.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/drawings.h"
#include "tests/support/metrics.h"

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;
using io::TempDir;

nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::string WriteDrawing(const TempDir& dir, const std::string& name, uint64_t seed) {
  testing::DrawingOptions o;
  o.width = 96;
  o.height = 64;
  o.num_curves = 3;
  o.margin = 8;
  o.seed = seed;
  const std::string path = dir.File(name);
  fs::create_directories(fs::path(path).parent_path());
  cv::imwrite(path, testing::GenerateDrawing(o).image);
  return path;
}

TEST(CliTest, HelpVersionAndUsageErrors) {
  Outcome o = RunParsimony("--help");
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("batch"), std::string::npos);
  o = RunParsimony("--version");
  EXPECT_EQ(o.code, 0);
  EXPECT_EQ(o.out.rfind("parsimony ", 0), 0u);
  o = RunParsimony("");
  EXPECT_EQ(o.code, 2);
  o = RunParsimony("frobnicate");
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.err), 1);
  EXPECT_NE(o.err.find("frobnicate"), std::string::npos);
  o = RunParsimony("check --threads zero x.png");
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.err), 1);
  EXPECT_NE(o.err.find("--threads"), std::string::npos);
  o = RunParsimony("check --color purple x.png");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--color"), std::string::npos);
}

TEST(CliTest, BadImagesFailWithOneLineNamingTheFile) {
  TempDir dir;
  const std::string text = dir.Write("notes.png", "not an image at all");
  const std::string empty = dir.Write("empty.png", "");
  for (const std::string& path : {text, empty, dir.File("missing.png")}) {
    const Outcome o = RunParsimony("check " + path);
    EXPECT_EQ(o.code, 1) << path;
    EXPECT_EQ(Lines(o.err), 1) << o.err;
    EXPECT_NE(o.err.find(path), std::string::npos) << o.err;
  }
}

TEST(CliTest, CheckWritesNormalizedImageAndReportWithOptionsUsed) {
  TempDir dir;
  const std::string in = WriteDrawing(dir, "d.png", 1);
  const Outcome o = RunParsimony("check " + in + " -o " + dir.File("n.png") + " --color bgr --report " +
                        dir.File("r.json") + " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const cv::Mat normalized = cv::imread(dir.File("n.png"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(normalized.channels(), 3);
  const nlohmann::json report = ReadJsonFile(dir.File("r.json"));
  EXPECT_EQ(report["status"], "ok");
  EXPECT_EQ(report["result"]["width"], 96);
  EXPECT_EQ(report["options"]["color"], "bgr");
  EXPECT_EQ(report["options"]["max-pixels"], 100000000);
  EXPECT_EQ(report["options"]["seed"], 1);
}

TEST(CliTest, BatchRefusesToOverwriteItsInputs) {
  TempDir dir;
  WriteDrawing(dir, "in/a.png", 3);
  const Outcome o = RunParsimony("batch check " + dir.File("in") + " -o " + dir.File("in"));
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("overwrite"), std::string::npos) << o.err;
  EXPECT_EQ(Lines(o.err), 1);
}

TEST(CliTest, PixelLimitIsAnOption) {
  TempDir dir;
  const std::string in = WriteDrawing(dir, "d.png", 2);
  const Outcome o = RunParsimony("check " + in + " --max-pixels 1000");
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("pixels"), std::string::npos);
}

TEST(CliTest, BatchRecordsFailuresGoesOnAndResumesAfterACrash) {
  TempDir dir;
  for (int i = 0; i < 4; ++i) WriteDrawing(dir, "in/d" + std::to_string(i) + ".png", 10 + i);
  dir.Write("in/broken.png", "\x89PNG\r\n\x1a\n garbage");
  const std::string out = dir.File("out");
  Outcome o = RunParsimony("batch check " + dir.File("in") + " -o " + out);
  EXPECT_EQ(o.code, 1);  // one job failed
  EXPECT_NE(o.err.find("broken.png"), std::string::npos);
  const std::string journal = out + "/journal.jsonl";
  std::ifstream j(journal);
  std::string line;
  std::vector<nlohmann::json> entries;
  while (std::getline(j, line)) entries.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(entries.size(), 5u);
  int failed = 0;
  for (const auto& e : entries) failed += e["status"] == "failed";
  EXPECT_EQ(failed, 1);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(fs::exists(out + "/d" + std::to_string(i) + ".png"));
    EXPECT_TRUE(fs::exists(out + "/d" + std::to_string(i) + ".json"));
  }
  for (const auto& f : fs::directory_iterator(out)) {
    EXPECT_EQ(f.path().string().find(".tmp."), std::string::npos) << f.path();
  }

  // Simulate a crash after two jobs, the third journal line torn.
  {
    std::ofstream rewrite(journal, std::ios::trunc);
    rewrite << entries[0].dump() << "\n" << entries[1].dump() << "\n"
            << entries[2].dump().substr(0, 10);
  }
  const auto kept = fs::last_write_time(out + "/" +
                                        fs::path(entries[0]["input"].get<std::string>())
                                            .stem()
                                            .string() +
                                        ".json");
  o = RunParsimony("batch check " + dir.File("in") + " -o " + out + " --quiet");
  EXPECT_EQ(o.code, entries[2]["status"] == "failed" || entries[3]["status"] == "failed" ||
                            entries[4]["status"] == "failed"
                        ? 1
                        : 0);
  std::ifstream j2(journal);
  std::set<std::string> done;
  int parsed = 0;
  while (std::getline(j2, line)) {
    auto e = nlohmann::json::parse(line, nullptr, false);
    if (e.is_discarded()) continue;
    ++parsed;
    done.insert(e["input"].get<std::string>());
  }
  EXPECT_EQ(done.size(), 5u);  // nothing lost
  EXPECT_EQ(parsed, 5);        // nothing redone
  EXPECT_EQ(kept, fs::last_write_time(out + "/" +
                                      fs::path(entries[0]["input"].get<std::string>())
                                          .stem()
                                          .string() +
                                      ".json"));
}

TEST(CliTest, SlurmShardsSplitTheInputsWithoutOverlap) {
  TempDir dir;
  for (int i = 0; i < 5; ++i) WriteDrawing(dir, "in/d" + std::to_string(i) + ".png", 20 + i);
  std::multiset<std::string> done;
  for (int task = 0; task < 2; ++task) {
    const Outcome o = RunParsimony("batch check " + dir.File("in") + " -o " + dir.File("out") +
                              " --shard auto --quiet",
                          "SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
                              " SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_COUNT=2");
    ASSERT_EQ(o.code, 0) << o.err;
    std::ifstream j(dir.File("out/journal.shard-" + std::to_string(task) + "-of-2.jsonl"));
    std::string line;
    while (std::getline(j, line)) {
      done.insert(nlohmann::json::parse(line)["input"].get<std::string>());
    }
  }
  EXPECT_EQ(done.size(), 5u);
  std::set<std::string> unique(done.begin(), done.end());
  EXPECT_EQ(unique.size(), 5u);
  const Outcome bad = RunParsimony("batch check " + dir.File("in") + " -o " + dir.File("o2") +
                          " --shard auto");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("SLURM_ARRAY_TASK_ID"), std::string::npos);
}

}  // namespace
}  // namespace parsimony::scheduler

namespace parsimony::scheduler {
namespace {

TEST(CliSketchTest, VectorizesWritesReportAndRefusesNonImages) {
  TempDir dir;
  const std::string in = WriteDrawing(dir, "d.png", 31);
  Outcome o = RunParsimony("sketch " + in + " -o " + dir.File("d.svg") + " --report " +
                           dir.File("d.json") + " --dump-initial " + dir.File("init.svg") +
                           " --threads 1 --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json report = ReadJsonFile(dir.File("d.json"));
  EXPECT_GE(report["result"]["curves"].get<int>(), 1);
  EXPECT_EQ(report["options"]["lambda"], 0.6);
  EXPECT_TRUE(fs::exists(dir.File("init.svg")));
  std::ifstream svg(dir.File("d.svg"));
  std::stringstream text;
  text << svg.rdbuf();
  EXPECT_NE(text.str().find("<path"), std::string::npos);

  const std::string bogus = dir.Write("bogus.png", "definitely not a PNG");
  o = RunParsimony("sketch " + bogus + " -o " + dir.File("b.svg"));
  EXPECT_EQ(o.code, 1);
  EXPECT_EQ(Lines(o.err), 1);
  EXPECT_FALSE(fs::exists(dir.File("b.svg")));

  o = RunParsimony("sketch " + in + " --lambda 2");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("lambda"), std::string::npos);

  dir.Write("c.json", "{\"merge\": [[0]]}");
  o = RunParsimony("sketch " + in + " --constraints " + dir.File("c.json"));
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("merge"), std::string::npos);
}

TEST(CliSketchTest, BlankPageGivesEmptySvgAndWarning) {
  TempDir dir;
  const std::string in = dir.File("blank.png");
  cv::imwrite(in, cv::Mat(40, 50, CV_8UC1, cv::Scalar(255)));
  const Outcome o = RunParsimony("sketch " + in + " -o " + dir.File("b.svg") + " --quiet");
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.err.find("warning"), std::string::npos);
  std::ifstream svg(dir.File("b.svg"));
  std::stringstream text;
  text << svg.rdbuf();
  EXPECT_NE(text.str().find("<svg"), std::string::npos);
  EXPECT_EQ(text.str().find("<path"), std::string::npos);
}

// A dot wider than the lines (a full stop in a 2 px drawing) is drawn as
// wide as its ink; --stroke-width still sets every curve's width.
TEST(CliSketchTest, DotsKeepTheirOwnWidth) {
  TempDir dir;
  cv::Mat page(80, 120, CV_8UC1, cv::Scalar(255));
  cv::line(page, cv::Point(10, 40), cv::Point(80, 40), cv::Scalar(0), 2, cv::LINE_AA);
  cv::circle(page, cv::Point(100, 40), 4, cv::Scalar(0), cv::FILLED, cv::LINE_AA);
  const std::string in = dir.File("dot.png");
  cv::imwrite(in, page);
  const auto widths = [&](const std::string& extra) {
    const Outcome o =
        RunParsimony("sketch " + in + " -o " + dir.File("dot.svg") + " --quiet " + extra);
    EXPECT_EQ(o.code, 0) << o.err;
    std::ifstream svg(dir.File("dot.svg"));
    std::stringstream text;
    text << svg.rdbuf();
    std::vector<double> out;
    const std::string key = "stroke-width=\"";
    for (size_t at = text.str().find(key); at != std::string::npos;
         at = text.str().find(key, at + 1)) {
      out.push_back(std::stod(text.str().substr(at + key.size())));
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  std::vector<double> w = widths("");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_NEAR(w[0], 2.0, 1.0);  // the line
  EXPECT_NEAR(w[1], 9.0, 1.5);  // the dot, 9 px across
  w = widths("--stroke-width 3");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0], 3.0);
  EXPECT_EQ(w[1], 3.0);
}

TEST(CliSketchTest, ColorAnd16BitScansWork) {
  TempDir dir;
  testing::DrawingOptions opt;
  opt.width = 120;
  opt.height = 100;
  opt.num_curves = 3;
  opt.margin = 10;
  opt.seed = 5;
  const cv::Mat gray = testing::GenerateDrawing(opt).image;
  cv::Mat color, deep;
  cv::cvtColor(gray, color, cv::COLOR_GRAY2BGR);
  gray.convertTo(deep, CV_16U, 257);
  cv::imwrite(dir.File("color.png"), color);
  cv::imwrite(dir.File("deep.png"), deep);
  for (const char* name : {"color.png", "deep.png"}) {
    const Outcome o = RunParsimony("sketch " + dir.File(name) + " -o " + dir.File("o.svg") +
                                   " --report " + dir.File("o.json") + " --quiet");
    EXPECT_EQ(o.code, 0) << name << ": " << o.err;
    EXPECT_GE(ReadJsonFile(dir.File("o.json"))["result"]["curves"].get<int>(), 2) << name;
  }
}

TEST(CliSketchTest, SameSeedSameSvgForOneAndTwoThreads) {
  TempDir dir;
  const std::string in = WriteDrawing(dir, "d.png", 33);
  std::string svgs[2];
  for (int threads = 1; threads <= 2; ++threads) {
    const std::string out = dir.File("t" + std::to_string(threads) + ".svg");
    // Default --chains and --threads: only OMP_NUM_THREADS differs.
    const Outcome o = RunParsimony("sketch " + in + " -o " + out + " --quiet",
                                   "OMP_NUM_THREADS=" + std::to_string(threads));
    ASSERT_EQ(o.code, 0) << o.err;
    std::ifstream f(out);
    std::stringstream text;
    text << f.rdbuf();
    svgs[threads - 1] = text.str();
  }
  EXPECT_EQ(svgs[0], svgs[1]);
}

}  // namespace
}  // namespace parsimony::scheduler

namespace parsimony::scheduler {
namespace {

TEST(CliDppTest, CompressDecompressRoundTripAndBadFiles) {
  TempDir dir;
  // A small smooth image: two gradients and a flat disc.
  cv::Mat image(96, 128, CV_8UC3);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      image.at<cv::Vec3b>(y, x) = cv::Vec3b(2 * x, 2 * y, 120);
    }
  }
  cv::circle(image, {60, 50}, 20, cv::Scalar(30, 200, 90), -1, cv::LINE_AA);
  const std::string in = dir.File("img.png");
  cv::imwrite(in, image);
  Outcome o = RunParsimony("dpp compress " + in + " -o " + dir.File("img.dpp") +
                           " --proposals 30000 --report " + dir.File("c.json") + " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  o = RunParsimony("dpp decompress " + dir.File("img.dpp") + " -o " + dir.File("out.png") +
                   " --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  const cv::Mat decoded = cv::imread(dir.File("out.png"), cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.size(), image.size());
  EXPECT_GE(testing::Ssim(image, decoded), 0.9);
  const nlohmann::json report = ReadJsonFile(dir.File("c.json"));
  EXPECT_LT(report["result"]["bytes"].get<int>(), 2000);

  // Truncated and foreign files: one line, exit 1.
  std::ifstream f(dir.File("img.dpp"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  dir.Write("cut.dpp", bytes.substr(0, bytes.size() / 2));
  dir.Write("foreign.dpp", "GIF89a not ours");
  for (const char* name : {"cut.dpp", "foreign.dpp"}) {
    o = RunParsimony("dpp decompress " + dir.File(name) + " -o " + dir.File("x.png"));
    EXPECT_EQ(o.code, 1) << name;
    EXPECT_EQ(Lines(o.err), 1) << o.err;
  }
  o = RunParsimony("dpp compress " + in + " --alpha 0");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--alpha"), std::string::npos);
  o = RunParsimony("dpp");
  EXPECT_EQ(o.code, 2);
}

}  // namespace
}  // namespace parsimony::scheduler
