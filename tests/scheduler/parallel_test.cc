#include "scheduler/parallel.h"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "engine/tempering.h"
#include "tests/engine/toy_models.h"

namespace parsimony::scheduler {
namespace {

TemperingResult<testing::SpinGlass> RunGlass(int threads) {
  TemperingOptions o;
  o.num_replicas = 6;
  o.min_temperature = 0.3;
  o.max_temperature = 2.0;
  o.adapt_ladder = true;
  o.seed = 99;
  o.stop.max_proposals = 6 * 20000;
  o.cooling.rate = GeometricRateForSteps(0.3, 0.01, 20000);
  std::vector<testing::SpinGlass> replicas(6, testing::SpinGlass(40, 17));
  OpenMpExecutor executor(threads);
  return RunTempering(replicas, o, executor);
}

TEST(OpenMpExecutorTest, ResultIsBitIdenticalForAnyThreadCount) {
  const auto one = RunGlass(1);
  const auto two = RunGlass(2);
  const auto four = RunGlass(4);  // more threads than cores is still exact
  EXPECT_EQ(one.best_state, two.best_state);
  EXPECT_EQ(one.best_state, four.best_state);
  // Bit-identical, not merely close: compare the representations.
  EXPECT_EQ(std::memcmp(&one.best_energy, &two.best_energy, sizeof(double)), 0);
  EXPECT_EQ(one.summary.accepted, two.summary.accepted);
  EXPECT_EQ(one.summary.swap_acceptance, two.summary.swap_acceptance);
  EXPECT_EQ(one.summary.final_ladder, four.summary.final_ladder);
}

TEST(OpenMpExecutorTest, RunsEveryIndexOnce) {
  OpenMpExecutor executor(2);
  std::vector<int> hits(100, 0);
  executor.ParallelFor(100, [&](int i) { ++hits[i]; });
  for (int h : hits) EXPECT_EQ(h, 1);
}

TEST(OpenMpExecutorTest, ExceptionInABodyReachesTheCaller) {
  OpenMpExecutor executor(2);
  EXPECT_THROW(executor.ParallelFor(8,
                                    [](int i) {
                                      if (i == 5) throw std::runtime_error("x");
                                    }),
               std::runtime_error);
}

}  // namespace
}  // namespace parsimony::scheduler
