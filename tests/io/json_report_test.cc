#include "io/json_report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "io/file_util.h"
#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

TEST(JsonReportTest, RoundTrip) {
  TempDir dir;
  const nlohmann::json value = {
      {"termination", "CONVERGED"},
      {"best_energy", -1234.5678901234567},
      {"iterations", int64_t{1} << 40},
      {"acceptance", {0.25, 0.5, 0.125}},
      {"options", {{"seed", 42}, {"name", "caf\xc3\xa9 \"quoted\"\n"}}},
  };
  const std::string path = dir.File("report.json");
  ASSERT_TRUE(WriteJson(path, value).ok());
  const StatusOr<nlohmann::json> read = ReadJson(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(*read, value);

  const StatusOr<std::string> text = ReadFile(path);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->back(), '\n');
  EXPECT_NE(text->find("\n  \"acceptance\": ["), std::string::npos)
      << *text;  // pretty
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "report.json");
  }
}

TEST(JsonReportTest, InvalidUtf8IsReplacedNotFatal) {
  TempDir dir;
  const std::string path = dir.File("bad_utf8.json");
  ASSERT_TRUE(WriteJson(path, {{"name", std::string("a\xff"
                                                    "b")}})
                  .ok());
  const StatusOr<nlohmann::json> read = ReadJson(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ((*read)["name"],
            "a\xef\xbf\xbd"
            "b");
}

TEST(JsonReportTest, MalformedJsonGivesFileAndPosition) {
  TempDir dir;
  const std::string path = dir.File("broken.json");
  std::ofstream(path) << "{\n  \"a\": 1,\n  \"b\": tru\n}\n";
  const StatusOr<nlohmann::json> read = ReadJson(path);
  ASSERT_FALSE(read.ok());
  const std::string& message = read.status().message();
  EXPECT_EQ(read.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("line 3, column"), std::string::npos) << message;
  EXPECT_NE(message.find("invalid literal"), std::string::npos) << message;
}

TEST(JsonReportTest, EmptyAndTruncatedFiles) {
  TempDir dir;
  for (const char* text : {"", "{\"a\": [1, 2"}) {
    const std::string path = dir.File("t.json");
    std::ofstream(path) << text;
    const StatusOr<nlohmann::json> read = ReadJson(path);
    EXPECT_EQ(read.status().code(), StatusCode::kDataLoss) << text;
    EXPECT_NE(read.status().message().find("line 1"), std::string::npos)
        << read.status().message();
  }
}

TEST(JsonReportTest, MissingFileAndUnwritableDirectory) {
  TempDir dir;
  const std::string missing = dir.File("missing.json");
  EXPECT_EQ(ReadJson(missing).status().code(), StatusCode::kNotFound);
  const std::string unwritable = dir.File("no-dir/report.json");
  const Status status = WriteJson(unwritable, {{"a", 1}});
  EXPECT_EQ(status.code(), StatusCode::kNotFound);
  EXPECT_NE(status.message().find(unwritable), std::string::npos);
}

}  // namespace
}  // namespace parsimony::io

namespace parsimony::io {
namespace {

TEST(JsonLineTest, FileNamesThatAreNotUtf8NeitherThrowNorCollide) {
  const std::string latin1 = "caf\xE9.png";
  EXPECT_EQ(JsonLine({{"input", latin1}}), "{\"input\":\"caf\xEF\xBF\xBD.png\"}");
  // Escaped keys stay distinct from each other and from what they look like.
  EXPECT_EQ(EscapeInvalidUtf8(latin1), "caf\\xE9.png");
  EXPECT_NE(EscapeInvalidUtf8(latin1), EscapeInvalidUtf8("caf\\xE9.png"));
  EXPECT_NE(EscapeInvalidUtf8("caf\xE9.png"), EscapeInvalidUtf8("caf\xE8.png"));
  EXPECT_EQ(EscapeInvalidUtf8("caf\xC3\xA9.png"), "caf\xC3\xA9.png");  // valid UTF-8 kept
  EXPECT_NO_THROW(JsonLine({{"key", EscapeInvalidUtf8("\xFF\xFE")}}).size());
}

}  // namespace
}  // namespace parsimony::io
