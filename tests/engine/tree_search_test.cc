#include "engine/tree_search.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace parsimony {
namespace {

// Choose a value in {0..3} for each of `depth` slots; the energy of a
// partial assignment is the sum of the chosen costs, all non-negative, so a
// partial energy bounds its completions from below (as the clipart energy
// restricted to visited regions does).
struct Assignment {
  std::vector<int> choices;
};

class CostTable {
 public:
  CostTable(int depth, uint64_t seed) : depth_(depth) {
    Rng rng(seed);
    for (int i = 0; i < depth * 4; ++i) cost_.push_back(rng.Uniform(0, 3));
  }
  double Energy(const Assignment& a) const {
    double e = 0;
    for (size_t i = 0; i < a.choices.size(); ++i) e += cost_[i * 4 + a.choices[i]];
    return e;
  }
  double Optimum() const {
    double e = 0;
    for (int i = 0; i < depth_; ++i) {
      e += *std::min_element(cost_.begin() + i * 4, cost_.begin() + i * 4 + 4);
    }
    return e;
  }
  std::vector<TreeSearch<Assignment>::Candidate> Children(const Assignment& a) const {
    std::vector<TreeSearch<Assignment>::Candidate> out;
    if (static_cast<int>(a.choices.size()) == depth_) return out;
    for (int v = 0; v < 4; ++v) {
      Assignment child = a;
      child.choices.push_back(v);
      out.push_back({child, Energy(child),
                     static_cast<int>(child.choices.size()) == depth_});
    }
    return out;
  }
  int depth_;
  std::vector<double> cost_;
};

TEST(TreeSearchTest, DefaultsAreValid) { EXPECT_TRUE(TreeSearchOptions().Check().ok()); }

TEST(TreeSearchTest, ExhaustsASmallTreeAndFindsTheOptimum) {
  const CostTable table(3, 1);  // 4^3 = 64 leaves
  TreeSearchOptions o;
  o.k_best = 4;
  o.max_leaves = 1000;
  TreeSearch<Assignment> search(o);
  const auto result = search.Run(table.Children(Assignment{}),
                                 [&](const Assignment& a, Rng&) { return table.Children(a); });
  EXPECT_EQ(result.summary.termination, Termination::kConverged);
  EXPECT_EQ(result.leaves, 64);
  EXPECT_NEAR(result.best_energy, table.Optimum(), 1e-12);
  EXPECT_NEAR(table.Energy(result.best), result.best_energy, 1e-12);
}

TEST(TreeSearchTest, FindsOptimumOfALargeTreeWithinABudget) {
  // 4^12 = 16.7 M leaves; the budget visits a vanishing fraction of them.
  int found = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const CostTable table(12, 100 + seed);
    TreeSearchOptions o;
    o.k_best = 2;
    o.max_leaves = 4 * 12;
    o.temperature = 0.3;
    o.seed = seed;
    TreeSearch<Assignment> search(o);
    const auto result = search.Run(table.Children(Assignment{}),
                                   [&](const Assignment& a, Rng&) { return table.Children(a); });
    ASSERT_TRUE(result.found);
    EXPECT_LE(result.leaves, o.max_leaves + 4);  // a last expansion may add 4
    EXPECT_EQ(result.summary.termination, Termination::kBudgetExhausted);
    found += std::fabs(result.best_energy - table.Optimum()) < 1e-9;
  }
  EXPECT_GE(found, 18);
}

TEST(TreeSearchTest, GreedyDescentFollowsTheLowestEnergies) {
  // k_best = 1 is pure greedy descent; the back-propagated minimum must make
  // the first leaf the greedy one.
  const CostTable table(5, 7);
  TreeSearchOptions o;
  o.k_best = 1;
  o.max_leaves = 1;
  TreeSearch<Assignment> search(o);
  const auto result = search.Run(table.Children(Assignment{}),
                                 [&](const Assignment& a, Rng&) { return table.Children(a); });
  ASSERT_TRUE(result.found);
  EXPECT_NEAR(result.best_energy, table.Optimum(), 1e-12);  // additive: greedy is optimal
}

TEST(TreeSearchTest, ExpansionBudgetSpentEarlyStillEndsInACompleteSolution) {
  // Far too few expansions to reach depth 20 by selection: the best node
  // is completed greedily, so a complete assignment comes back.
  const CostTable table(20, 4);
  TreeSearchOptions o;
  o.k_best = 2;
  o.max_expansions = 5;
  TreeSearch<Assignment> search(o);
  const auto result = search.Run(table.Children(Assignment{}),
                                 [&](const Assignment& a, Rng&) { return table.Children(a); });
  ASSERT_TRUE(result.found);
  EXPECT_EQ(result.best.choices.size(), 20u);
  EXPECT_NEAR(table.Energy(result.best), result.best_energy, 1e-12);
  EXPECT_EQ(result.summary.termination, Termination::kBudgetExhausted);
}

}  // namespace
}  // namespace parsimony
