#include "io/file_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

// Names of the files in `dir`, sorted.
std::vector<std::string> Listing(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

void ExpectOneLineNaming(const Status& status, const std::string& path) {
  EXPECT_EQ(status.message().find('\n'), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(path), std::string::npos) << status.message();
}

TEST(WriteFileAtomicallyTest, WritesAndReplacesLeavingNoTemporary) {
  TempDir dir;
  const std::string path = dir.File("out.txt");
  ASSERT_TRUE(WriteFileAtomically(path, "first").ok());
  ASSERT_TRUE(WriteFileAtomically(path, std::string("second\0bytes", 12)).ok());
  StatusOr<std::string> read = ReadFile(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(*read, std::string("second\0bytes", 12));
  EXPECT_EQ(Listing(dir.path()), std::vector<std::string>{"out.txt"});
}

TEST(WriteFileAtomicallyTest, EmptyContentsGiveAnEmptyFile) {
  TempDir dir;
  const std::string path = dir.File("empty");
  ASSERT_TRUE(WriteFileAtomically(path, "").ok());
  EXPECT_EQ(std::filesystem::file_size(path), 0u);
}

TEST(WriteFileAtomicallyTest, MissingDirectoryIsNotFound) {
  TempDir dir;
  const std::string path = dir.File("no/such/dir/out.txt");
  const Status status = WriteFileAtomically(path, "x");
  EXPECT_EQ(status.code(), StatusCode::kNotFound) << status.ToString();
  ExpectOneLineNaming(status, path);
  EXPECT_NE(status.message().find("No such file or directory"),
            std::string::npos)
      << status.message();
  EXPECT_EQ(Listing(dir.path()), std::vector<std::string>{});
}

// A regular file as the parent: unwritable even for root, unlike chmod.
TEST(WriteFileAtomicallyTest, UnwritableDirectoryFailsAndLeavesNothing) {
  TempDir dir;
  const std::string blocker = dir.Write("blocker", "I am a file");
  const std::string path = blocker + "/out.txt";
  const Status status = WriteFileAtomically(path, "x");
  EXPECT_FALSE(status.ok());
  ExpectOneLineNaming(status, path);
  EXPECT_NE(status.message().find("Not a directory"), std::string::npos)
      << status.message();
  EXPECT_EQ(Listing(dir.path()), std::vector<std::string>{"blocker"});
}

TEST(WriteFileAtomicallyTest, ReadOnlyDirectoryFailsWhenNotRoot) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
  TempDir dir;
  const std::string locked = dir.File("locked");
  std::filesystem::create_directory(locked);
  std::filesystem::permissions(locked, std::filesystem::perms::owner_read |
                                           std::filesystem::perms::owner_exec);
  const Status status = WriteFileAtomically(locked + "/out.txt", "x");
  std::filesystem::permissions(locked, std::filesystem::perms::owner_all);
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition)
      << status.ToString();
  ExpectOneLineNaming(status, locked + "/out.txt");
}

TEST(WriteFileAtomicallyTest, TargetIsADirectory) {
  TempDir dir;
  const Status status = WriteFileAtomically(dir.path(), "x");
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition)
      << status.ToString();
  ExpectOneLineNaming(status, dir.path());
}

TEST(WriteFileAtomicallyTest, ConcurrentWritersOfOnePathAllSucceed) {
  TempDir dir;
  const std::string path = dir.File("shared.txt");
  std::vector<std::thread> threads;
  std::vector<Status> results(8);
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      results[i] = WriteFileAtomically(
          path, std::string(1000, static_cast<char>('a' + i)));
    });
  }
  for (auto& t : threads) t.join();
  for (const Status& s : results) EXPECT_TRUE(s.ok()) << s.ToString();
  StatusOr<std::string> read = ReadFile(path);
  ASSERT_TRUE(read.ok());
  ASSERT_EQ(read->size(), 1000u);
  EXPECT_EQ(*read, std::string(1000, (*read)[0]));  // one writer's bytes, whole
  EXPECT_EQ(Listing(dir.path()), std::vector<std::string>{"shared.txt"});
}

TEST(ReadFileTest, Errors) {
  TempDir dir;
  const std::string missing = dir.File("missing.txt");
  StatusOr<std::string> read = ReadFile(missing);
  EXPECT_EQ(read.status().code(), StatusCode::kNotFound);
  ExpectOneLineNaming(read.status(), missing);

  read = ReadFile(dir.path());
  EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument);
  ExpectOneLineNaming(read.status(), dir.path());
}

TEST(QuotePathTest, EscapesControlCharacters) {
  EXPECT_EQ(internal::QuotePath("a/b.png"), "\"a/b.png\"");
  EXPECT_EQ(internal::QuotePath("a\nb\"c"), "\"a\\x0ab\\\"c\"");
}

}  // namespace
}  // namespace parsimony::io
