#include "scheduler/flags.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace parsimony::scheduler {
namespace {

TEST(FlagParserTest, DecimalNumbersOnlyWithinBounds) {
  double lambda = 0.5;
  int64_t proposals = 1000;
  FlagParser flags("test", "parsimony test");
  flags.AddDouble("lambda", &lambda, "", Bounds::Closed(0, 1), "EnergyOptions.lambda");
  flags.AddInt("proposals", &proposals, "", Bounds::Closed(1000, 1e10).Or(-1, "none"));
  for (const std::string& ok : {"0", "1", "0.25", ".5", "5e-1", "+0.5", "1E-3", "1."}) {
    EXPECT_TRUE(flags.Parse({"--lambda", ok}).ok()) << ok;
  }
  for (const std::string& bad : {"0x10", "nan", "inf", " 0.5", "0.5 ", "", "1e", "e5", "--1",
                                 "1.5", "-0.1", "1,5"}) {
    const Status s = flags.Parse({"--lambda", bad});
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.message().rfind("--lambda ", 0), 0u) << s.message();
  }
  EXPECT_TRUE(flags.Parse({"--proposals", "-1"}).ok());
  EXPECT_EQ(proposals, -1);
  EXPECT_TRUE(flags.Parse({"--proposals=2000"}).ok());
  EXPECT_EQ(proposals, 2000);
  for (const std::string& bad : {"999", "0", "-2", "1.5", "0x400", "99999999999999999999"}) {
    EXPECT_FALSE(flags.Parse({"--proposals", bad}).ok()) << bad;
  }
  EXPECT_EQ(flags.Parse({"--proposals", "5"}).message(),
            "--proposals 5: must be in [1000, 10000000000], or -1 (none)");
}

TEST(FlagParserTest, StructFieldsReadAsFlags) {
  double lambda = 0.5;
  int64_t max_pixels = 100;
  FlagParser flags("test", "parsimony test");
  flags.AddDouble("lambda", &lambda, "", Bounds::Closed(0, 1), "EnergyOptions.lambda");
  flags.AddInt("max-pixels", &max_pixels, "", Bounds::Closed(1, 1e9));
  flags.MapField("ImageLoadOptions.max_pixels", "max-pixels");
  EXPECT_EQ(flags.UserTerms("EnergyOptions.lambda = 1.500000 must be in [0, 1]"),
            "--lambda 1.5: must be in [0, 1]");
  EXPECT_EQ(flags.UserTerms("more than ImageLoadOptions.max_pixels (100); raise "
                            "ImageLoadOptions.max_pixels"),
            "more than --max-pixels (100); raise --max-pixels");
  // A longer field that starts like a mapped one is left alone.
  EXPECT_EQ(flags.UserTerms("EnergyOptions.lambda_x = 2"), "EnergyOptions.lambda_x = 2");
}

TEST(FlagParserTest, EmptyValuesAndArgumentsAreRefused) {
  std::string output;
  std::vector<std::string> inputs;
  FlagParser flags("test", "parsimony test");
  flags.AddString("output", &output, "", 'o');
  flags.SetPositionals("INPUT", &inputs, 1, 1, "");
  EXPECT_FALSE(flags.Parse({"x.png", "-o", ""}).ok());
  EXPECT_FALSE(flags.Parse({""}).ok());
  EXPECT_TRUE(flags.Parse({"x.png", "-o", "y.svg"}).ok());
}

TEST(BoundsTest, TextAndNumbersAsAUserWritesThem) {
  EXPECT_EQ(Bounds::OpenClosed(0, 16).Text(), "(0, 16]");
  EXPECT_EQ(Bounds::Closed(1, 1024).Or(-1, "all cores").Text(), "[1, 1024], or -1 (all cores)");
  EXPECT_EQ(FormatNumber(-1), "-1");
  EXPECT_EQ(FormatNumber(0.25), "0.25");
  EXPECT_EQ(FormatNumber(1e-5), "1e-05");
  EXPECT_EQ(FormatNumber(9007199254740992.0), "9007199254740992");
}

}  // namespace
}  // namespace parsimony::scheduler
