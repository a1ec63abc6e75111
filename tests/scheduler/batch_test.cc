#include "scheduler/batch.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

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
  EXPECT_NE(journal->Find("a.png"), nullptr);
  EXPECT_EQ(journal->Find("b.png"), nullptr);
  ASSERT_TRUE(journal->Append({{"input", "b.png"}, {"status", "ok"}}).ok());
  auto reread = Journal::Open(path);
  ASSERT_TRUE(reread.ok());
  EXPECT_NE(reread->Find("b.png"), nullptr);  // on a fresh line, readable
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
  auto job = [&](const BatchItem& item, nlohmann::json*) {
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

  o.retry_failed = true;
  auto third = RunBatch(o, job);
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(runs, 1);
  EXPECT_EQ(third->failed, 1);
}

}  // namespace
}  // namespace parsimony::scheduler
