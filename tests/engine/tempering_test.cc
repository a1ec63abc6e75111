#include "engine/tempering.h"

#include <cmath>
#include <vector>

#include <boost/math/distributions/chi_squared.hpp>
#include <gtest/gtest.h>

#include "tests/engine/toy_models.h"

namespace parsimony {
namespace {

using testing::DoubleWell;
using testing::SpinGlass;

// p-value of Pearson's chi-square test of `counts` against the exact Boltzmann
// distribution of the double well at T = 1. Bins expected to hold fewer than
// five samples are pooled with their neighbours, as the test requires.
double ChiSquarePValue(const std::vector<int64_t>& counts) {
  std::vector<double> p(DoubleWell::kStates);
  double z = 0;
  for (int x = 0; x < DoubleWell::kStates; ++x) {
    p[x] = std::exp(-DoubleWell::EnergyOf(x));
    z += p[x];
  }
  int64_t n = 0;
  for (int64_t c : counts) n += c;
  double chi2 = 0, expected = 0, observed = 0;
  int bins = 0;
  for (int x = 0; x < DoubleWell::kStates; ++x) {
    expected += n * p[x] / z;
    observed += counts[x];
    if (expected >= 5 || x == DoubleWell::kStates - 1) {
      chi2 += (observed - expected) * (observed - expected) / expected;
      ++bins;
      expected = observed = 0;
    }
  }
  boost::math::chi_squared dist(bins - 1);
  return boost::math::cdf(boost::math::complement(dist, chi2));
}

// Histogram of the coldest level's state, sampled every `thin` rounds.
template <class Rule = MetropolisHastings>
std::vector<int64_t> SampleColdest(int num_replicas, uint64_t seed,
                                   const Rule& rule = Rule()) {
  TemperingOptions o;
  o.num_replicas = num_replicas;
  o.min_temperature = 1.0;
  o.max_temperature = 4.0;
  o.proposals_per_round = 5;
  o.cooling.schedule = CoolingOptions::Schedule::kConstant;
  o.progress_every_rounds = 4;  // thinning: ~20 proposals between samples
  const int64_t samples = 20000;
  o.stop.max_proposals = samples * o.progress_every_rounds *
                         o.proposals_per_round * num_replicas;
  o.seed = seed;
  std::vector<DoubleWell> replicas(num_replicas, DoubleWell(0));
  std::vector<int64_t> counts(DoubleWell::kStates, 0);
  SerialExecutor executor;
  RunTempering(
      replicas, o, executor,
      [&](const TemperingProgress& p) {
        ++counts[replicas[p.coldest_replica].x()];
        return true;
      },
      rule);
  return counts;
}

TEST(TemperingSamplingTest, ColdestReplicaMatchesBoltzmann) {
  const double p = ChiSquarePValue(SampleColdest(4, 2024));
  EXPECT_GT(p, 0.01);
}

TEST(TemperingSamplingTest, SingleChainMatchesBoltzmann) {
  EXPECT_GT(ChiSquarePValue(SampleColdest(1, 77)), 0.01);
}

// Forgets the proposal ratio: right only for symmetric proposals.
struct IgnoresProposalRatio {
  double LogAcceptance(const Proposal& p, double t) const {
    return -p.delta_energy / t;
  }
};
// Samples at twice the temperature it was asked for.
struct WrongTemperature {
  double LogAcceptance(const Proposal& p, double t) const {
    return -p.delta_energy / (2 * t) + p.log_proposal_ratio;
  }
};

TEST(TemperingSamplingTest, WrongAcceptanceRulesAreCaught) {
  EXPECT_LT(ChiSquarePValue(SampleColdest(4, 2024, IgnoresProposalRatio())), 1e-6);
  EXPECT_LT(ChiSquarePValue(SampleColdest(4, 2024, WrongTemperature())), 1e-6);
}

TEST(TemperingSamplingTest, SwapStatisticsAreRecorded) {
  TemperingOptions o;
  o.num_replicas = 4;
  o.max_temperature = 8;
  o.cooling.schedule = CoolingOptions::Schedule::kConstant;
  o.proposals_per_round = 10;
  o.stop.max_proposals = 400000;
  std::vector<DoubleWell> replicas(4, DoubleWell(0));
  SerialExecutor executor;
  const auto result = RunTempering(replicas, o, executor);
  const RunSummary& s = result.summary;
  EXPECT_EQ(s.termination, Termination::kBudgetExhausted);
  EXPECT_EQ(s.proposals, 400000);
  ASSERT_EQ(s.swap_acceptance.size(), 3u);
  for (int l = 0; l < 3; ++l) {
    EXPECT_GT(s.swap_attempts[l], 4000);
    EXPECT_GT(s.swap_acceptance[l], 0.05);
    EXPECT_LT(s.swap_acceptance[l], 1.0);
  }
  EXPECT_GT(s.round_trips, 10);
  ASSERT_EQ(s.replica_acceptance.size(), 4u);
  EXPECT_FALSE(s.BriefReport().empty());
  EXPECT_EQ(s.BriefReport().find('\n'), std::string::npos);
}

TEST(TemperingSamplingTest, LadderAdaptationMovesTowardTarget) {
  TemperingOptions o;
  o.num_replicas = 4;
  o.min_temperature = 1;
  o.max_temperature = 1.01;  // far too narrow: swaps almost always accepted
  o.adapt_ladder = true;
  o.target_swap_acceptance = 0.3;
  o.adaptation_halflife_rounds = 2000;
  o.cooling.schedule = CoolingOptions::Schedule::kConstant;
  o.proposals_per_round = 5;
  o.stop.max_proposals = 4 * 5 * 40000;
  std::vector<SpinGlass> replicas(4, SpinGlass(20, 3));
  SerialExecutor executor;
  const auto result = RunTempering(replicas, o, executor);
  const auto& ladder = result.summary.final_ladder;
  EXPECT_DOUBLE_EQ(ladder[0], 1.0);
  EXPECT_GT(ladder[3], 1.5);  // the ladder widened
}

// One run at a fixed total proposal budget; true when it found the ground
// state.
bool ReachesGroundState(int num_replicas, int64_t budget, uint64_t seed,
                        const SpinGlass& glass, double ground) {
  TemperingOptions o;
  o.num_replicas = num_replicas;
  o.seed = seed;
  o.proposals_per_round = 20;
  o.stop.max_proposals = budget;
  const int64_t steps = budget / num_replicas;
  if (num_replicas == 1) {
    o.min_temperature = o.max_temperature = 1.5;
  } else {
    o.min_temperature = 0.3;
    o.max_temperature = 1.5;
  }
  o.cooling.final_temperature = 0.02;
  o.cooling.rate =
      GeometricRateForSteps(o.min_temperature, o.cooling.final_temperature, steps);
  o.cooling.final_temperature *= 0.999;  // let the budget end the run
  std::vector<SpinGlass> replicas(num_replicas, glass);
  SerialExecutor executor;
  const auto result = RunTempering(replicas, o, executor);
  EXPECT_NEAR(result.best_energy, glass.FullEnergy(result.best_state), 1e-9);
  return result.best_energy <= ground + 1e-9;
}

TEST(TemperingOptimizationTest, FindsSpinGlassGroundStates) {
  const int64_t budget = 8000;  // total proposals for either method
  int tempering_hits = 0, annealing_hits = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    const SpinGlass glass(20, 1000 + seed);
    const double ground = glass.BruteForceMinimum();
    tempering_hits += ReachesGroundState(4, budget, seed, glass, ground);
    annealing_hits += ReachesGroundState(1, budget, seed, glass, ground);
  }
  RecordProperty("tempering_hits", tempering_hits);
  RecordProperty("annealing_hits", annealing_hits);
  std::printf("ground state reached: tempering %d/100, annealing %d/100\n",
              tempering_hits, annealing_hits);
  EXPECT_GE(tempering_hits, 95);
  EXPECT_GE(tempering_hits, annealing_hits);
}

TEST(TemperingStopTest, CallbackAbortKeepsBestState) {
  TemperingOptions o;
  o.num_replicas = 2;
  o.max_temperature = 2;
  o.stop.max_proposals = 1000000;
  std::vector<SpinGlass> replicas(2, SpinGlass(20, 5));
  SerialExecutor executor;
  int calls = 0;
  const auto result = RunTempering(replicas, o, executor,
                                   [&](const TemperingProgress&) {
                                     return ++calls < 3;
                                   });
  EXPECT_EQ(result.summary.termination, Termination::kUserAborted);
  EXPECT_EQ(result.summary.proposals, 3 * 2 * o.proposals_per_round);
  EXPECT_LE(result.best_energy, result.summary.initial_energy);
}

TEST(TemperingStopTest, FinalTemperatureAndNoImprovementStops) {
  TemperingOptions o;
  o.cooling.rate = 0.99;
  o.cooling.final_temperature = 1e-2;
  std::vector<SpinGlass> one(1, SpinGlass(12, 1));
  SerialExecutor executor;
  auto result = RunTempering(one, o, executor);
  EXPECT_EQ(result.summary.termination, Termination::kConverged);
  EXPECT_LT(result.summary.final_temperature, 1e-2 / 0.99 + 1e-12);
  // ln(0.01) / ln(0.99) = 458.2 proposals, rounded up to whole rounds.
  EXPECT_EQ(result.summary.proposals, 500);

  TemperingOptions flat;
  flat.cooling.schedule = CoolingOptions::Schedule::kConstant;
  flat.min_temperature = flat.max_temperature = 0.01;
  flat.stop.max_proposals_without_improvement = 2000;
  std::vector<SpinGlass> two(1, SpinGlass(12, 1));
  result = RunTempering(two, flat, executor);
  EXPECT_EQ(result.summary.termination, Termination::kConverged);
  EXPECT_NE(result.summary.message.find("improving"), std::string::npos);
}

TEST(TemperingOptionsTest, DefaultsAreValidAndBadFieldsNamed) {
  EXPECT_TRUE(TemperingOptions().Check().ok());
  TemperingOptions o;
  o.num_replicas = 0;
  EXPECT_NE(o.Check().message().find("num_replicas"), std::string::npos);
  o = TemperingOptions();
  o.max_temperature = 0.5;
  EXPECT_NE(o.Check().message().find("max_temperature"), std::string::npos);
  o = TemperingOptions();
  o.stop.max_proposals = -5;
  EXPECT_NE(o.Check().message().find("max_proposals"), std::string::npos);
}

}  // namespace
}  // namespace parsimony
