// `parsimony batch` as a user runs it on an archive: the same outputs for any
// -j and thread count, a resume after SIGKILL at any moment that ends where
// an uninterrupted run ends, a lock naming the live holder, failures that
// keep counting, per-image time limits and manifests.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/io/temp_dir.h"
#include "tests/scheduler/run_parsimony.h"
#include "tests/support/drawings.h"

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;
using io::TempDir;

// Drawings of several sizes and densities, so that longest-first reorders
// them and the jobs take unequal times.
void WriteDrawings(const TempDir& dir, const std::string& sub, int count) {
  fs::create_directories(dir.File(sub));
  for (int i = 0; i < count; ++i) {
    testing::DrawingOptions o;
    o.width = 160 + 48 * (i % 4);
    o.height = 160 + 32 * ((i * 3) % 5);
    o.num_curves = 3 + i % 4;
    o.thickness = 1.5 + (i % 3);
    o.seed = 100 + static_cast<uint64_t>(i);
    cv::imwrite(dir.File(sub + "/d" + std::to_string(i) + ".png"),
                testing::GenerateDrawing(o).image);
  }
}

// Every file under `dir` (relative name -> contents), without the journal,
// the lock, the plan and the reports (which hold timings).
std::map<std::string, std::string> Outputs(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = fs::relative(e.path(), dir).string();
    const std::string ext = e.path().extension().string();
    if (ext == ".json" || ext == ".jsonl" || ext == ".lock") continue;
    files[name] = ReadAll(e.path().string());
  }
  return files;
}

std::vector<std::string> AllNames(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    names.push_back(fs::relative(e.path(), dir).string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<nlohmann::json> JournalLines(const std::string& path) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) lines.push_back(nlohmann::json::parse(line, nullptr, false));
  }
  return lines;
}

// Starts the binary without waiting; stdout and stderr to /dev/null.
pid_t Spawn(const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    static std::string binary = PARSIMONY_BINARY_DIR "/scheduler/parsimony";
    argv.push_back(binary.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    FILE* null = std::fopen("/dev/null", "w");
    ::dup2(fileno(null), 1);
    ::dup2(fileno(null), 2);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

TEST(BatchCliTest, OutputsAreByteIdenticalForAnyJobsAndThreads) {
  TempDir dir;
  WriteDrawings(dir, "in", 6);
  std::map<std::string, std::string> reference;
  int runs = 0;
  for (const std::string run : {"-j 1 --threads 1", "-j 2 --threads 2", "-j 3 --threads 2",
                                "-j 1 --threads 2"}) {
    const std::string out = dir.File("out" + std::to_string(runs++));
    const Outcome o = RunParsimony("batch sketch " + dir.File("in") + " -o " + out +
                                   " --chains 2 --quiet " + run);
    ASSERT_EQ(o.code, 0) << run << ": " << o.err;
    const auto outputs = Outputs(out);
    ASSERT_EQ(outputs.size(), 6u) << run;
    if (reference.empty()) {
      reference = outputs;
    } else {
      for (const auto& [name, bytes] : outputs) {
        EXPECT_EQ(bytes, reference[name]) << run << ": " << name << " differs";
      }
    }
  }
}

// SIGKILL at ten moments spread over a run, then the same command again:
// the same files, byte for byte, as a run never interrupted, each input in
// the journal once, no temporary left behind.
TEST(BatchCliTest, KilledAtTenMomentsAndResumedEndsAsAnUninterruptedRun) {
  TempDir dir;
  WriteDrawings(dir, "in", 8);
  const std::vector<std::string> base = {"batch", "sketch", dir.File("in"), "--chains", "2",
                                         "-j", "2", "--threads", "2", "--quiet", "-o"};
  auto args_for = [&](const std::string& out) {
    std::vector<std::string> a = base;
    a.push_back(out);
    return a;
  };
  const std::string reference_dir = dir.File("reference");
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = Spawn(args_for(reference_dir));
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const double run_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto reference = Outputs(reference_dir);
  const auto reference_names = AllNames(reference_dir);
  ASSERT_EQ(reference.size(), 8u);

  // Moments by progress, not by the clock alone (a loaded machine makes
  // runs longer or shorter than the reference): moment k waits until k*8/10
  // images are journaled, then a varying part of one image's time, so the
  // kills fall before the first write, between writes, inside jobs and
  // just after a journal line.
  const double per_image = run_seconds / 8;
  int killed_mid_run = 0;
  for (int k = 0; k < 10; ++k) {
    const std::string out = dir.File("killed" + std::to_string(k));
    const size_t target = static_cast<size_t>(k * 8 / 10);
    // With -j 2 the last images finish close together, so a late moment can
    // find the run already over; it is then tried again, sooner, on a fresh
    // directory, rather than counted as a kill that never happened.
    double delay = per_image * ((k * 7) % 10) / 10;
    bool killed = false;
    for (int attempt = 0; attempt < 4 && !killed; ++attempt, delay /= 3) {
      fs::remove_all(out);
      pid = Spawn(args_for(out));
      bool exited = false;
      while (!exited && JournalLines(out + "/journal.jsonl").size() < target) {
        exited = ::waitpid(pid, &status, WNOHANG) == pid;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      if (exited) continue;
      std::this_thread::sleep_for(std::chrono::duration<double>(delay));
      ::kill(pid, SIGKILL);
      ASSERT_EQ(::waitpid(pid, &status, 0), pid);
      killed = WIFSIGNALED(status);
    }
    if (killed) ++killed_mid_run;
    const Outcome resumed =
        RunParsimony("batch sketch " + dir.File("in") + " --chains 2 -j 2 --threads 2 -o " + out);
    ASSERT_EQ(resumed.code, 0) << "moment " << k << ": " << resumed.err;
    EXPECT_EQ(AllNames(out), reference_names) << "moment " << k;
    EXPECT_EQ(Outputs(out), reference) << "moment " << k;
    std::map<std::string, int> times;
    for (const nlohmann::json& line : JournalLines(out + "/journal.jsonl")) {
      ASSERT_FALSE(line.is_discarded()) << "moment " << k;
      EXPECT_EQ(line["status"], "ok");
      ++times[line["key"].get<std::string>()];
    }
    EXPECT_EQ(times.size(), 8u) << "moment " << k;
    for (const auto& [key, n] : times) EXPECT_EQ(n, 1) << key << " at moment " << k;
  }
  // The moments must fall inside the run, or the test shows nothing.
  EXPECT_GE(killed_mid_run, 9);
}

TEST(BatchCliTest, ASecondBatchOnTheSameDirectoryIsRefusedNamingTheHolder) {
  TempDir dir;
  WriteDrawings(dir, "in", 6);
  const std::string out = dir.File("out");
  // Each image anneals for half a second, so that the holder still holds
  // the lock when the second batch asks for it however loaded the machine
  // is (six small drawings took well under a second, and a CI run once saw
  // the holder done before the second batch started).
  const pid_t holder = Spawn({"batch", "sketch", dir.File("in"), "-o", out, "-j", "1",
                              "--threads", "1", "--quiet", "--max-seconds", "0.5"});
  // Wait for the holder to take the lock (its plan file appears after).
  for (int i = 0; i < 200 && !fs::exists(out + "/batch-plan.json"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const Outcome second = RunParsimony("batch sketch " + dir.File("in") + " -o " + out);
  int status = 0;
  ::waitpid(holder, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(second.code, 1);
  EXPECT_EQ(Lines(second.err), 1) << second.err;
  EXPECT_NE(second.err.find("pid " + std::to_string(holder)), std::string::npos) << second.err;
  // Only the holder ran the images.
  EXPECT_EQ(JournalLines(out + "/journal.jsonl").size(), 6u);
  // A dead holder keeps nothing: after the holder ends, the same command runs.
  EXPECT_EQ(RunParsimony("batch sketch " + dir.File("in") + " -o " + out).code, 0);
}

TEST(BatchCliTest, RecordedFailuresKeepCountingUntilRetried) {
  TempDir dir;
  WriteDrawings(dir, "in", 2);
  dir.Write("in/broken.png", "not a png");
  const std::string cmd = "batch sketch " + dir.File("in") + " -o " + dir.File("out");
  const Outcome first = RunParsimony(cmd);
  EXPECT_EQ(first.code, 1);
  const Outcome rerun = RunParsimony(cmd);
  EXPECT_EQ(rerun.code, 1) << "a rerun must still say that an input failed";
  EXPECT_NE(rerun.out.find("1 failed"), std::string::npos) << rerun.out;
  EXPECT_NE(rerun.err.find("1 recorded earlier"), std::string::npos) << rerun.err;
  EXPECT_NE(rerun.err.find("--retry-failed"), std::string::npos);
  // Fixed, and retried: the batch is clean.
  cv::imwrite(dir.File("in/broken.png"), cv::Mat(64, 64, CV_8UC1, cv::Scalar(255)));
  const Outcome retried = RunParsimony(cmd + " --retry-failed");
  EXPECT_EQ(retried.code, 0) << retried.err;
  EXPECT_EQ(RunParsimony(cmd).code, 0);
}

TEST(BatchCliTest, EmptyInputsAndNoArgumentsSpeakOnStderr) {
  TempDir dir;
  fs::create_directories(dir.File("empty"));
  const Outcome empty = RunParsimony("batch sketch " + dir.File("empty") + " -o " + dir.File("out"));
  EXPECT_EQ(empty.code, 1);
  EXPECT_TRUE(empty.out.empty()) << empty.out;
  EXPECT_EQ(Lines(empty.err), 1) << empty.err;
  EXPECT_NE(empty.err.find("no inputs"), std::string::npos);
  const Outcome bare = RunParsimony("batch");
  EXPECT_EQ(bare.code, 2);
  EXPECT_TRUE(bare.out.empty());
  EXPECT_NE(bare.err.find("usage: parsimony batch"), std::string::npos);
}

TEST(BatchCliTest, OtherOptionsIntoTheSameDirectoryRunAgain) {
  TempDir dir;
  WriteDrawings(dir, "in", 2);
  const std::string cmd = "batch sketch " + dir.File("in") + " -o " + dir.File("out") + " --quiet";
  ASSERT_EQ(RunParsimony(cmd).code, 0);
  const std::string before = ReadAll(dir.File("out/d1.svg"));
  ASSERT_EQ(RunParsimony(cmd + " --seed 9").code, 0);
  // Journaled with seed 1, so not done for seed 9: run again (and the
  // journal's last entry names the new options).
  const auto lines = JournalLines(dir.File("out/journal.jsonl"));
  EXPECT_EQ(lines.size(), 4u);
  const nlohmann::json report =
      nlohmann::json::parse(ReadAll(dir.File("out/d1.json")), nullptr, false);
  EXPECT_EQ(report["options"]["seed"], 9);
  // The same options again: nothing to do.
  ASSERT_EQ(RunParsimony(cmd + " --seed 9").code, 0);
  EXPECT_EQ(JournalLines(dir.File("out/journal.jsonl")).size(), 4u);
  (void)before;
}

TEST(BatchCliTest, TimeLimitCutsARunAndWritesItsBestSoFar) {
  TempDir dir;
  fs::create_directories(dir.File("in"));
  testing::DrawingOptions o;
  o.width = o.height = 512;
  o.num_curves = 20;
  cv::imwrite(dir.File("in/big.png"), testing::GenerateDrawing(o).image);
  const Outcome cut = RunParsimony("batch dpp compress " + dir.File("in") + " -o " +
                                   dir.File("out") + " --bytes 4K --time-limit 0.5 --quiet");
  ASSERT_EQ(cut.code, 0) << cut.err;
  const auto lines = JournalLines(dir.File("out/journal.jsonl"));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["status"], "ok");
  ASSERT_TRUE(lines[0].contains("cut"));
  EXPECT_NE(lines[0]["cut"].get<std::string>().find("--time-limit"), std::string::npos);
  EXPECT_LT(lines[0]["seconds"].get<double>(), 4.0);
  EXPECT_GT(fs::file_size(dir.File("out/big.dpp")), 100u);
  const nlohmann::json report =
      nlohmann::json::parse(ReadAll(dir.File("out/big.json")), nullptr, false);
  ASSERT_TRUE(report.contains("trace"));
  EXPECT_EQ(report["trace"]["x"], "proposals");
  EXPECT_GE(report["trace"]["points"].size(), 1u);
  // Uncut, the trace spans the run: energies fall as proposals grow. Points
  // only: where a residual layer takes part of the budget, the second half
  // anneals a smaller set, whose energy starts higher (docs/dpp.md).
  const Outcome whole = RunParsimony("batch dpp compress " + dir.File("in") + " -o " +
                                     dir.File("whole") + " --bytes 1K --point-share 1 --quiet");
  ASSERT_EQ(whole.code, 0) << whole.err;
  const nlohmann::json points = nlohmann::json::parse(
      ReadAll(dir.File("whole/big.json")), nullptr, false)["trace"]["points"];
  ASSERT_GE(points.size(), 10u);
  EXPECT_LE(points.size(), 101u);
  EXPECT_GT(points.back()[0].get<double>(), points.front()[0].get<double>());
  EXPECT_LT(points.back()[1].get<double>(), points.front()[1].get<double>());
}

TEST(BatchCliTest, ManifestRunsListedImagesWithTheirOwnOptions) {
  TempDir dir;
  WriteDrawings(dir, "set", 3);
  dir.Write("set/list.jsonl",
            "d0.png\n{\"input\": \"d1.png\", \"lambda\": 0.9}\n# d2 left out\n");
  const Outcome run = RunParsimony("batch sketch --manifest " + dir.File("set/list.jsonl") +
                                   " -o " + dir.File("out") + " --quiet");
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir.File("out/d0.svg")));
  EXPECT_TRUE(fs::exists(dir.File("out/d1.svg")));
  EXPECT_FALSE(fs::exists(dir.File("out/d2.svg")));
  auto lambda_of = [&](const std::string& name) {
    return nlohmann::json::parse(ReadAll(dir.File("out/" + name + ".json")))["options"]["lambda"]
        .get<double>();
  };
  EXPECT_DOUBLE_EQ(lambda_of("d1"), 0.9);
  EXPECT_NE(lambda_of("d0"), 0.9);
  // A per-image option the command does not have is the user's to fix.
  dir.Write("set/bad.jsonl", "{\"input\": \"d0.png\", \"lamda\": 0.9}\n");
  const Outcome bad = RunParsimony("batch sketch --manifest " + dir.File("set/bad.jsonl") +
                                   " -o " + dir.File("out2"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("lamda"), std::string::npos) << bad.err;
}

TEST(BatchCliTest, ProgressJsonWritesOneEventPerLine) {
  TempDir dir;
  WriteDrawings(dir, "in", 3);
  const Outcome run = RunParsimony("batch sketch " + dir.File("in") + " -o " + dir.File("out") +
                                   " --progress json -j 2");
  ASSERT_EQ(run.code, 0) << run.err;
  std::istringstream lines(run.err);
  std::string line;
  std::map<std::string, int> events;
  while (std::getline(lines, line)) {
    const nlohmann::json e = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(e.is_discarded()) << "not JSON: " << line;
    ++events[e["event"].get<std::string>()];
  }
  EXPECT_EQ(events["start"], 1);
  EXPECT_EQ(events["job_start"], 3);
  EXPECT_EQ(events["job_done"], 3);
  EXPECT_EQ(events["end"], 1);
}

}  // namespace
}  // namespace parsimony::scheduler

namespace parsimony::scheduler {
namespace {

// Archives from older systems have Latin-1 file names; JSON strings must be
// UTF-8. The batch must neither crash on them nor redo them on resume.
TEST(BatchCliTest, FileNamesThatAreNotUtf8AreJournaledAndResumed) {
  io::TempDir dir;
  WriteDrawings(dir, "in", 1);
  fs::rename(dir.File("in/d0.png"), dir.File("in/caf\xE9.png"));
  const std::string cmd = "batch sketch " + dir.File("in") + " -o " + dir.File("out");
  const Outcome first = RunParsimony(cmd);
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_TRUE(fs::exists(dir.File("out/caf\xE9.svg")));
  const Outcome again = RunParsimony(cmd);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("0 done now, 1 already done"), std::string::npos) << again.out;
  EXPECT_EQ(RunParsimony("report " + dir.File("out")).code, 0);
}

}  // namespace
}  // namespace parsimony::scheduler
