#include "scheduler/batch.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tests/io/temp_dir.h"

namespace parsimony::scheduler {
namespace {

using io::TempDir;

TEST(BatchTest, DefaultsNeedInputsAndOutput) {
  BatchOptions o;
  EXPECT_FALSE(o.Check().ok());
  o.inputs = {"a.png"};
  o.output_dir = "out";
  EXPECT_TRUE(o.Check().ok());
  o.shard_index = 2;
  o.shard_count = 2;
  EXPECT_NE(o.Check().message().find("--shard"), std::string::npos);
}

TEST(BatchTest, PlanExpandsDirectoriesSortedAndShardsPartition) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in/sub"));
  for (const char* name : {"in/b.png", "in/a.jpg", "in/sub/c.png", "in/notes.txt"}) {
    dir.Write(name, "x");
  }
  BatchOptions o;
  o.inputs = {dir.File("in")};
  o.output_dir = dir.File("out");
  o.output_extension = ".svg";
  auto all = PlanBatch(o);
  ASSERT_TRUE(all.ok()) << all.status().ToString();
  ASSERT_EQ(all->size(), 3u);  // notes.txt is not an image
  EXPECT_EQ((*all)[0].output_stem, dir.File("out/a"));
  EXPECT_EQ((*all)[2].output_stem, dir.File("out/sub/c"));

  std::set<std::string> seen;
  o.shard_count = 2;
  for (int s = 0; s < 2; ++s) {
    o.shard_index = s;
    auto shard = PlanBatch(o);
    ASSERT_TRUE(shard.ok());
    for (const auto& item : *shard) EXPECT_TRUE(seen.insert(item.input).second);
  }
  EXPECT_EQ(seen.size(), 3u);
}

TEST(BatchTest, TwoInputsWritingOneOutputIsAnError) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("x"));
  std::filesystem::create_directories(dir.File("y"));
  BatchOptions o;
  o.inputs = {dir.Write("x/same.png", "1"), dir.Write("y/same.png", "2")};
  o.output_dir = dir.File("out");
  const auto plan = PlanBatch(o);
  ASSERT_FALSE(plan.ok());
  EXPECT_NE(plan.status().message().find("would both write"), std::string::npos);
}

TEST(BatchTest, InputsDifferingOnlyByExtensionKeepIt) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  dir.Write("in/scan.png", "1");
  dir.Write("in/scan.jpg", "2");
  dir.Write("in/other.png", "3");
  BatchOptions o;
  o.inputs = {dir.File("in")};
  o.output_dir = dir.File("out");
  const auto plan = PlanBatch(o);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  std::set<std::string> stems;
  for (const auto& item : *plan) stems.insert(item.output_stem);
  EXPECT_EQ(stems, (std::set<std::string>{dir.File("out/other"), dir.File("out/scan.jpg"),
                                          dir.File("out/scan.png")}));
}

TEST(BatchTest, ShardParsing) {
  int i = -1, n = -1;
  EXPECT_TRUE(ParseShard("2/5", &i, &n).ok());
  EXPECT_EQ(i, 2);
  EXPECT_EQ(n, 5);
  EXPECT_FALSE(ParseShard("5/5", &i, &n).ok());
  EXPECT_FALSE(ParseShard("x/2", &i, &n).ok());
  EXPECT_FALSE(ParseShard("1", &i, &n).ok());
  ::setenv("SLURM_ARRAY_TASK_ID", "7", 1);
  ::setenv("SLURM_ARRAY_TASK_MIN", "4", 1);
  ::setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  ASSERT_TRUE(ParseShard("auto", &i, &n).ok());
  EXPECT_EQ(i, 3);
  EXPECT_EQ(n, 4);
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  const Status s = ParseShard("auto", &i, &n);
  EXPECT_NE(s.message().find("sbatch --array"), std::string::npos);
}

TEST(BatchTest, JournalIgnoresATornLastLine) {
  TempDir dir;
  const std::string path = dir.Write(
      "journal.jsonl",
      "{\"input\":\"a.png\",\"status\":\"ok\"}\n{\"input\":\"b.png\",\"sta");
  auto journal = Journal::Open(path);
  ASSERT_TRUE(journal.ok());
  EXPECT_NE(journal->Find(InputKey("a.png")), nullptr);
  EXPECT_EQ(journal->Find(InputKey("b.png")), nullptr);
  ASSERT_TRUE(journal->Append({{"input", "b.png"}, {"status", "ok"}}).ok());
  auto reread = Journal::Open(path);
  ASSERT_TRUE(reread.ok());
  EXPECT_NE(reread->Find(InputKey("b.png")), nullptr);  // on a fresh line, readable
  EXPECT_EQ(reread->size(), 2u);
}

TEST(BatchTest, FailuresAreRecordedAndTheBatchGoesOnThenResumes) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  for (const char* name : {"in/1.png", "in/2.png", "in/3.png", "in/4.png"}) {
    dir.Write(name, "x");
  }
  BatchOptions o;
  o.inputs = {dir.File("in")};
  o.output_dir = dir.File("out");
  int runs = 0;
  auto job = [&](const BatchItem& item, int, nlohmann::json*) {
    ++runs;
    if (item.input.find("2.png") != std::string::npos) return DataLoss("bad");
    return Status::Ok();
  };
  auto first = RunBatch(o, job);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->succeeded, 3);
  EXPECT_EQ(first->failed, 1);
  EXPECT_EQ(runs, 4);

  runs = 0;
  auto second = RunBatch(o, job);  // nothing left to do
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->skipped, 4);
  EXPECT_EQ(runs, 0);

  EXPECT_EQ(second->failed_earlier, 1);  // still a failure until retried

  o.retry_failed = true;
  auto third = RunBatch(o, job);
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(runs, 1);
  EXPECT_EQ(third->failed, 1);
  EXPECT_EQ(third->failed_earlier, 0);
}

// in/, ./in/ and /abs/in name the same inputs: a resume through any of them
// finds the journal's entries.
TEST(BatchTest, SpellingsOfOnePathAreOneInput) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  dir.Write("in/a.png", "x");
  dir.Write("in/b.png", "x");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.File(""));
  BatchOptions o;
  o.output_dir = "out";
  int runs = 0;
  auto job = [&](const BatchItem&, int, nlohmann::json*) {
    ++runs;
    return Status::Ok();
  };
  for (const std::string& spelling :
       std::vector<std::string>{"in", "./in/", dir.File("in"), "in/../in"}) {
    o.inputs = {spelling};
    auto s = RunBatch(o, job);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
  }
  std::filesystem::current_path(cwd);
  EXPECT_EQ(runs, 2);
}

TEST(BatchTest, OtherOptionsMakeNewJobs) {
  TempDir dir;
  dir.Write("a.png", "x");
  BatchOptions o;
  o.inputs = {dir.File("a.png")};
  o.output_dir = dir.File("out");
  o.options_fingerprint = "lambda=0.5";
  int runs = 0;
  auto job = [&](const BatchItem&, int, nlohmann::json*) {
    ++runs;
    return Status::Ok();
  };
  ASSERT_TRUE(RunBatch(o, job).ok());
  ASSERT_TRUE(RunBatch(o, job).ok());
  EXPECT_EQ(runs, 1);
  o.options_fingerprint = "lambda=0.8";
  auto changed = RunBatch(o, job);
  ASSERT_TRUE(changed.ok());
  EXPECT_EQ(changed->changed, 1);
  EXPECT_EQ(runs, 2);
}

TEST(BatchTest, ASecondBatchOnALiveJournalIsRefusedWithTheHoldersPid) {
  TempDir dir;
  dir.Write("a.png", "x");
  BatchOptions o;
  o.inputs = {dir.File("a.png")};
  o.output_dir = dir.File("out");
  Status inner;
  auto job = [&](const BatchItem&, int, nlohmann::json*) {
    // While this batch runs, another on the same directory is refused...
    auto second = RunBatch(o, [](const BatchItem&, int, nlohmann::json*) { return Status::Ok(); });
    inner = second.status();
    return Status::Ok();
  };
  ASSERT_TRUE(RunBatch(o, job).ok());
  ASSERT_FALSE(inner.ok());
  EXPECT_NE(inner.message().find("pid " + std::to_string(::getpid())), std::string::npos)
      << inner.message();
  // ...and once it has ended, the lock is gone.
  o.inputs = {dir.Write("b.png", "x")};
  EXPECT_TRUE(RunBatch(o, [](const BatchItem&, int, nlohmann::json*) { return Status::Ok(); }).ok());
}

TEST(BatchTest, AResumeRemovesItsOwnStaleTemporariesOnly) {
  TempDir dir;
  dir.Write("a.png", "x");
  std::filesystem::create_directories(dir.File("out"));
  const std::string mine = dir.Write("out/a.svg.tmp.12345.0", "half");
  const std::string report = dir.Write("out/a.json.tmp.999.3", "half");
  const std::string other = dir.Write("out/z.svg.tmp.12345.0", "another shard's");
  const std::string lookalike = dir.Write("out/a.svg.tmp.notes", "not a temporary");
  BatchOptions o;
  o.inputs = {dir.File("a.png")};
  o.output_dir = dir.File("out");
  o.output_extension = ".svg";
  auto s = RunBatch(o, [](const BatchItem&, int, nlohmann::json*) { return Status::Ok(); });
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->stale_temporaries, 2);
  EXPECT_FALSE(std::filesystem::exists(mine));
  EXPECT_FALSE(std::filesystem::exists(report));
  EXPECT_TRUE(std::filesystem::exists(other));
  EXPECT_TRUE(std::filesystem::exists(lookalike));
}

// A run killed while writing the plan (which every shard writes) leaves
// batch-plan.json.tmp.PID.N: the only batch of a directory removes it; one
// shard of several removes it only once no shard can still be writing it.
TEST(BatchTest, AResumeRemovesAStalePlanTemporary) {
  TempDir dir;
  dir.Write("a.png", "x");
  dir.Write("b.png", "x");
  std::filesystem::create_directories(dir.File("out"));
  const std::string plan_tmp = dir.Write("out/batch-plan.json.tmp.4242.0", "{\"comm");
  BatchOptions o;
  o.inputs = {dir.File("a.png"), dir.File("b.png")};
  o.output_dir = dir.File("out");
  o.output_extension = ".svg";
  const auto ok = [](const BatchItem&, int, nlohmann::json*) { return Status::Ok(); };
  auto s = RunBatch(o, ok);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->stale_temporaries, 1);
  EXPECT_FALSE(std::filesystem::exists(plan_tmp));

  TempDir sharded;
  sharded.Write("a.png", "x");
  sharded.Write("b.png", "x");
  std::filesystem::create_directories(sharded.File("out"));
  const std::string fresh = sharded.Write("out/batch-plan.json.tmp.4242.0", "{\"comm");
  const std::string old = sharded.Write("out/batch-plan.json.tmp.4243.0", "{\"comm");
  std::filesystem::last_write_time(
      old, std::filesystem::file_time_type::clock::now() - std::chrono::minutes(5));
  o.inputs = {sharded.File("a.png"), sharded.File("b.png")};
  o.output_dir = sharded.File("out");
  o.shard_count = 2;
  o.shard_index = 0;
  s = RunBatch(o, ok);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->stale_temporaries, 1);
  EXPECT_TRUE(std::filesystem::exists(fresh));  // another shard may be writing it
  EXPECT_FALSE(std::filesystem::exists(old));
}

TEST(BatchTest, ManifestGivesPathsRelativeToItselfAndPerImageOptions) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("set/img"));
  dir.Write("set/img/a.png", "x");
  dir.Write("set/img/b.png", "x");
  const std::string manifest = dir.Write(
      "set/list.txt",
      "# scans of week 1\nimg/a.png\n\n{\"input\": \"img/b.png\", \"lambda\": 0.8}\n");
  BatchOptions o;
  o.manifest = manifest;
  o.output_dir = dir.File("out");
  auto plan = PlanBatch(o);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->size(), 2u);
  EXPECT_EQ((*plan)[0].key, InputKey(dir.File("set/img/a.png")));
  EXPECT_TRUE((*plan)[0].options.empty());
  EXPECT_EQ((*plan)[1].options["lambda"], 0.8);

  dir.Write("set/bad.txt", "img/a.png\n{\"lambda\": 0.8}\n");
  o.manifest = dir.File("set/bad.txt");
  plan = PlanBatch(o);
  ASSERT_FALSE(plan.ok());
  EXPECT_NE(plan.status().message().find("line 2"), std::string::npos);
  dir.Write("set/missing.txt", "img/nothere.png\n");
  o.manifest = dir.File("set/missing.txt");
  EXPECT_NE(PlanBatch(o).status().message().find("nothere.png"), std::string::npos);
}

// -j runs every image exactly once, the largest first, and shares threads.
TEST(BatchTest, ConcurrentJobsRunEachImageOnceLargestFirst) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  for (int i = 0; i < 12; ++i) {
    cv::Mat img(16 + 8 * ((i * 7) % 12), 32, CV_8UC1, cv::Scalar(255));
    cv::imwrite(dir.File("in/" + std::to_string(i) + ".png"), img);
  }
  BatchOptions o;
  o.inputs = {dir.File("in")};
  o.output_dir = dir.File("out");
  o.jobs = 3;
  o.threads = 3;
  std::mutex mutex;
  std::vector<int> rows_in_start_order;
  std::multiset<std::string> ran;
  std::set<int> thread_counts;
  auto job = [&](const BatchItem& item, int threads, nlohmann::json*) {
    {
      std::lock_guard<std::mutex> hold(mutex);
      ran.insert(item.key);
      thread_counts.insert(threads);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return Status::Ok();
  };
  auto on_event = [&](const BatchEvent& e) {  // events come one at a time
    if (e.kind == BatchEvent::Kind::kJobStart) {
      rows_in_start_order.push_back(cv::imread(e.item->input, cv::IMREAD_UNCHANGED).rows);
    }
  };
  auto s = RunBatch(o, job, on_event);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->succeeded, 12);
  EXPECT_EQ(ran.size(), 12u);
  EXPECT_EQ(std::set<std::string>(ran.begin(), ran.end()).size(), 12u);
  EXPECT_TRUE(std::is_sorted(rows_in_start_order.rbegin(), rows_in_start_order.rend()));
  EXPECT_TRUE(thread_counts.count(1));
  auto journal = Journal::Open(s->journal_path);
  ASSERT_TRUE(journal.ok());
  EXPECT_EQ(journal->size(), 12u);
}

}  // namespace
}  // namespace parsimony::scheduler

namespace parsimony::scheduler {
namespace {

// Shards of one batch, one of them never started, one input failed and one
// done by two shards (a task resubmitted with another count would do that):
// merge counts each and lists what is missing.
TEST(BatchTest, MergeCountsDoneFailedMissingAndTwiceDoneAgainstThePlan) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("in"));
  for (int i = 0; i < 6; ++i) dir.Write("in/" + std::to_string(i) + ".png", "x");
  BatchOptions o;
  o.inputs = {dir.File("in")};
  o.output_dir = dir.File("out");
  o.command = "sketch";
  o.shard_count = 3;
  auto job = [](const BatchItem& item, int, nlohmann::json*) {
    return item.input.find("4.png") != std::string::npos ? DataLoss("broken") : Status::Ok();
  };
  for (int s : {0, 1}) {  // shard 2 never runs
    o.shard_index = s;
    ASSERT_TRUE(RunBatch(o, job).ok());
  }
  // Shard 1 also did input 0 (shard 0's).
  auto journal = Journal::Open(dir.File("out/journal.shard-1-of-3.jsonl"));
  ASSERT_TRUE(journal.ok());
  const std::string key0 = InputKey(dir.File("in/0.png"));
  ASSERT_TRUE(journal->Append({{"input", dir.File("in/0.png")}, {"key", key0}, {"status", "ok"}}).ok());

  auto merged = MergeShards(dir.File("out"));
  ASSERT_TRUE(merged.ok()) << merged.status().ToString();
  EXPECT_EQ(merged->planned, 6);
  EXPECT_EQ(merged->done, 3);    // 0, 1, 3
  EXPECT_EQ(merged->failed, 1);  // 4
  EXPECT_EQ(merged->duplicated, 1);
  EXPECT_EQ(merged->missing.size(), 2u);  // 2 and 5, shard 2's
  EXPECT_EQ(merged->absent_journals, std::vector<int>{2});
  ASSERT_EQ(merged->failures.size(), 1u);
  EXPECT_EQ(merged->failures[0].second, "broken");
  // The union is a journal an unsharded rerun resumes from.
  auto all = Journal::Open(dir.File("out/journal.jsonl"));
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 4u);

  EXPECT_FALSE(MergeShards(dir.File("in")).ok());  // no plan there
}

}  // namespace
}  // namespace parsimony::scheduler
