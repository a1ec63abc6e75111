#include "io/constraints.h"

#include <gtest/gtest.h>

#include "tests/io/temp_dir.h"

namespace parsimony::io {
namespace {

TEST(ConstraintsTest, ReadsMergeSplitFreeze) {
  TempDir dir;
  const std::string path = dir.Write(
      "c.json", R"({"merge": [[3, 17], [4, 5]], "split": [[8, 9]], "freeze": [12, 13]})");
  auto c = ReadCurveConstraints(path);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->merge.size(), 2u);
  EXPECT_EQ(c->merge[0], std::make_pair(3, 17));
  EXPECT_EQ(c->split[0], std::make_pair(8, 9));
  EXPECT_EQ(c->freeze, (std::vector<int>{12, 13}));
}

TEST(ConstraintsTest, EmptyObjectIsNoConstraints) {
  auto c = ParseCurveConstraints("{}", "c.json");
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->merge.empty() && c->split.empty() && c->freeze.empty());
}

TEST(ConstraintsTest, BadFilesNameTheProblem) {
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {{"[1, 2]", "top level"},
               {R"({"merge": [[1]]})", "\"merge\"[0]"},
               {R"({"split": 3})", "\"split\""},
               {R"({"freeze": [-1]})", "\"freeze\"[0]"},
               {R"({"merg": []})", "unknown key"},
               {R"({"merge": [[1, 2]])", "c.json"}};
  for (const Case& c : cases) {
    auto r = ParseCurveConstraints(c.text, "c.json");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.status().message().find(c.expect), std::string::npos)
        << c.text << " -> " << r.status().message();
    EXPECT_EQ(r.status().message().find('\n'), std::string::npos);
  }
  EXPECT_EQ(ReadCurveConstraints("/nonexistent/c.json").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace parsimony::io
