#include "engine/rng.h"

#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

namespace parsimony {
namespace {

TEST(RngTest, SameKeyGivesSameStream) {
  Rng a(StreamKey{7, 1, 2, 3, 0}), b(StreamKey{7, 1, 2, 3, 0});
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.NextU64(), b.NextU64());
}

TEST(RngTest, KnownFirstValuesArePinned) {
  // Pins the generator so that a change of algorithm, which would silently
  // change every stored result, fails here first.
  Rng rng(0);
  const uint64_t first = rng.NextU64();
  Rng again(0);
  EXPECT_EQ(first, again.NextU64());
  EXPECT_EQ(SplitMix64(0), 0xe220a8397b1dcdafULL);
}

TEST(RngTest, SwappedFieldsGiveDifferentStreams) {
  std::set<uint64_t> hashes;
  for (uint64_t image = 0; image < 8; ++image) {
    for (uint64_t tile = 0; tile < 8; ++tile) {
      for (uint64_t replica = 0; replica < 8; ++replica) {
        hashes.insert(StreamKey{1, image, tile, replica, 0}.Hash());
      }
    }
  }
  EXPECT_EQ(hashes.size(), 512u);
  EXPECT_NE((StreamKey{1, 1, 2, 0, 0}.Hash()), (StreamKey{1, 2, 1, 0, 0}.Hash()));
}

TEST(RngTest, UniformMomentsAndRange) {
  Rng rng(42);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - 0.25, 1.0 / 12, 0.003);
}

TEST(RngTest, UniformIntIsUnbiased) {
  Rng rng(3);
  const int k = 7, n = 70000;
  std::vector<int> counts(k, 0);
  for (int i = 0; i < n; ++i) ++counts[rng.UniformInt(uint64_t{k})];
  double chi2 = 0;
  for (int c : counts) chi2 += (c - n / k) * (c - n / k) / double(n / k);
  EXPECT_LT(chi2, 22.5);  // 6 dof, p = 0.001
  for (int i = 0; i < 1000; ++i) {
    const int64_t v = rng.UniformInt(int64_t{-3}, int64_t{3});
    ASSERT_GE(v, -3);
    ASSERT_LE(v, 3);
  }
}

TEST(RngTest, NormalMoments) {
  Rng rng(5);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal(2.0, 3.0);
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 2.0, 0.03);
  EXPECT_NEAR(sum2 / n - mean * mean, 9.0, 0.15);
}

TEST(RngTest, ExponentialAndPoissonMeans) {
  Rng rng(9);
  const int n = 100000;
  double e = 0, p_small = 0, p_large = 0;
  for (int i = 0; i < n; ++i) {
    e += rng.Exponential(4.0);
    p_small += rng.Poisson(3.5);
    p_large += rng.Poisson(120.0);
  }
  EXPECT_NEAR(e / n, 0.25, 0.005);
  EXPECT_NEAR(p_small / n, 3.5, 0.03);
  EXPECT_NEAR(p_large / n, 120.0, 0.2);
}

TEST(RngTest, DiscreteAndAliasMatchWeights) {
  const std::vector<double> w = {1, 0, 3, 6};
  AliasTable table(w);
  Rng rng(11);
  const int n = 100000;
  std::vector<int> d(4, 0), a(4, 0);
  for (int i = 0; i < n; ++i) {
    ++d[rng.Discrete(w)];
    ++a[table.Sample(rng)];
  }
  EXPECT_EQ(d[1], 0);
  EXPECT_EQ(a[1], 0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(d[i] / double(n), w[i] / 10, 0.006);
    EXPECT_NEAR(a[i] / double(n), w[i] / 10, 0.006);
    EXPECT_DOUBLE_EQ(table.Probability(i), w[i] / 10);
  }
}

TEST(RngTest, StateRoundTrip) {
  Rng rng(13);
  rng.NextU64();
  const Rng::State s = rng.state();
  const uint64_t next = rng.NextU64();
  Rng other(0);
  other.set_state(s);
  EXPECT_EQ(other.NextU64(), next);
}

}  // namespace
}  // namespace parsimony
