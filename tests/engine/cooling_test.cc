#include "engine/cooling.h"

#include <cmath>

#include <gtest/gtest.h>

namespace parsimony {
namespace {

TEST(CoolingTest, DefaultsAreValid) { EXPECT_TRUE(CoolingOptions().Check().ok()); }

TEST(CoolingTest, BadRateIsRejectedWithFieldName) {
  CoolingOptions o;
  o.rate = 1.5;
  const Status s = o.Check();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("CoolingOptions.rate"), std::string::npos);
  o.rate = 0.99;
  o.final_temperature = 0;
  EXPECT_FALSE(o.Check().ok());
}

TEST(CoolingTest, GeometricReachesFinalTemperatureOnSchedule) {
  CoolingOptions o;
  o.rate = GeometricRateForSteps(1.0, 1e-3, 7000);
  EXPECT_NEAR(CoolingFactor(o, 0), 1.0, 1e-15);
  EXPECT_NEAR(CoolingFactor(o, 7000), 1e-3, 1e-12);
  EXPECT_GT(CoolingFactor(o, 3500), CoolingFactor(o, 3501));
}

TEST(CoolingTest, LogarithmicIsSlowerThanGeometric) {
  CoolingOptions g, l;
  g.rate = 0.999;
  l.schedule = CoolingOptions::Schedule::kLogarithmic;
  EXPECT_NEAR(CoolingFactor(l, 0), 1.0, 1e-15);
  EXPECT_GT(CoolingFactor(l, 10000), CoolingFactor(g, 10000));
  EXPECT_GT(CoolingFactor(l, 100), CoolingFactor(l, 1000));
}

TEST(CoolingTest, ConstantDoesNotCool) {
  CoolingOptions c;
  c.schedule = CoolingOptions::Schedule::kConstant;
  EXPECT_EQ(CoolingFactor(c, 123456), 1.0);
}

}  // namespace
}  // namespace parsimony
