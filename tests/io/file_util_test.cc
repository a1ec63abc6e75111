#include "io/file_util.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <iterator>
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
  EXPECT_NE(status.message().find("does not exist; create it first"),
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

TEST(QuotePathTest, PlainPathsAsTypedOthersShellQuoted) {
  EXPECT_EQ(internal::QuotePath("a/b-1_c.png"), "a/b-1_c.png");
  EXPECT_EQ(internal::QuotePath("my scan.png"), "'my scan.png'");
  EXPECT_EQ(internal::QuotePath("it's.png"), "'it'\\''s.png'");
  EXPECT_EQ(internal::QuotePath("a\nb\"c"), "'a\\x0ab\"c'");
  EXPECT_EQ(internal::QuotePath(""), "''");
}

// The output kinds a user can name: a write must never turn a device, a FIFO
// or a link into a regular file.
TEST(WriteFileAtomicallyTest, CharacterDeviceIsWrittenInPlaceNotReplaced) {
  ASSERT_TRUE(WriteFileAtomically("/dev/null", "discarded").ok());
  struct stat st;
  ASSERT_EQ(::stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  const Status full = WriteFileAtomically("/dev/full", std::string(100, 'x'));
  EXPECT_EQ(full.code(), StatusCode::kResourceExhausted) << full.ToString();
  ExpectOneLineNaming(full, "/dev/full");
  ASSERT_EQ(::stat("/dev/full", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST(WriteFileAtomicallyTest, FifoIsWrittenInPlace) {
  TempDir dir;
  const std::string fifo = dir.File("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string received;
  std::thread reader([&] {
    std::ifstream in(fifo, std::ios::binary);
    received.assign(std::istreambuf_iterator<char>(in), {});
  });
  EXPECT_TRUE(WriteFileAtomically(fifo, "through the pipe").ok());
  reader.join();
  EXPECT_EQ(received, "through the pipe");
  struct stat st;
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(Listing(dir.path()), std::vector<std::string>{"pipe"});
}

TEST(WriteFileAtomicallyTest, SymlinkTargetIsReplacedAndTheLinkKept) {
  TempDir dir;
  const std::string target = dir.Write("target.svg", "old");
  const std::string link = dir.File("link.svg");
  std::filesystem::create_symlink(target, link);
  ASSERT_TRUE(WriteFileAtomically(link, "new").ok());
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_EQ(*ReadFile(target), "new");

  const std::string dangling = dir.File("dangling.svg");
  std::filesystem::create_symlink(dir.File("nowhere/x.svg"), dangling);
  const Status s = WriteFileAtomically(dangling, "x");
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("symbolic link to a missing file"), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_symlink(dangling));
}

TEST(CheckOutputPathTest, ClassifiesWhatAUserCanName) {
  TempDir dir;
  StatusOr<OutputTarget> t = CheckOutputPath("-");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->kind, OutputTarget::Kind::kStream);
  t = CheckOutputPath("/dev/null");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->kind, OutputTarget::Kind::kStream);
  t = CheckOutputPath(dir.File("new.svg"));
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->kind, OutputTarget::Kind::kFile);
  EXPECT_FALSE(t->exists);
  EXPECT_EQ(CheckOutputPath("").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(CheckOutputPath(dir.path()).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(CheckOutputPath(dir.File("no/dir/x.svg")).status().code(), StatusCode::kNotFound);
}

TEST(SameFileTest, SeesThroughLinksAndSpellings) {
  TempDir dir;
  const std::string a = dir.Write("a.png", "x");
  std::filesystem::create_symlink(a, dir.File("l.png"));
  std::filesystem::create_hard_link(a, dir.File("h.png"));
  EXPECT_TRUE(SameFile(a, dir.File("l.png")));
  EXPECT_TRUE(SameFile(a, dir.File("h.png")));
  EXPECT_TRUE(SameFile(a, dir.File("./sub/../a.png")));
  EXPECT_TRUE(SameFile(dir.File("new.svg"), dir.File("./new.svg")));
  EXPECT_FALSE(SameFile(a, dir.File("b.png")));
  EXPECT_TRUE(SameFile("-", "-"));
  EXPECT_FALSE(SameFile("-", a));
}

}  // namespace
}  // namespace parsimony::io
