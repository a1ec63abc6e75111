// Random streams that give the same numbers on every platform and for any
// thread count.
//
// Each chain owns one `Rng`, keyed by (seed, image, tile, replica) through
// SplitMix64 hashing, never by thread. The distributions are written here
// rather than taken from <random>, whose distributions differ between
// standard libraries and would make results depend on the toolchain.
#ifndef PARSIMONY_ENGINE_RNG_H_
#define PARSIMONY_ENGINE_RNG_H_

#include <cstdint>
#include <vector>

namespace parsimony {

// One step of SplitMix64 (Steele, Lea & Flood 2014): a bijective 64-bit mixer,
// used both to hash stream keys and to seed the generator state.
uint64_t SplitMix64(uint64_t x);

// Identifies one random stream. Fields not used by a caller stay 0. `purpose`
// separates streams of one replica that serve different roles (the replica's
// moves vs. the swap decisions of the ladder, say).
struct StreamKey {
  uint64_t seed = 0;
  uint64_t image = 0;
  uint64_t tile = 0;
  uint64_t replica = 0;
  uint64_t purpose = 0;

  uint64_t Hash() const;
};

// xoshiro256** 1.0 (Blackman & Vigna 2018): fast, 256-bit state, passes
// BigCrush; state seeded through SplitMix64 so that nearby keys give
// unrelated streams.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0);
  explicit Rng(const StreamKey& key) : Rng(key.Hash()) {}

  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0, without modulo bias (Lemire 2019).
  uint64_t UniformInt(uint64_t n);
  // Uniform integer in [lo, hi], lo <= hi.
  int64_t UniformInt(int64_t lo, int64_t hi);
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal by the Marsaglia polar method.
  double Normal();
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  // Exponential with rate `rate` > 0.
  double Exponential(double rate);
  // Index i with probability weights[i] / sum(weights); weights >= 0 with a
  // positive sum. O(n): for repeated draws from one table use AliasTable.
  int Discrete(const std::vector<double>& weights);
  // Poisson with mean `mean` >= 0 (inversion for small means, PTRS otherwise).
  int64_t Poisson(double mean);

  // Whole generator state, for checkpoints.
  struct State {
    uint64_t s[4];
  };
  State state() const;
  void set_state(const State& state);

 private:
  uint64_t s_[4];
  bool has_spare_normal_ = false;
  double spare_normal_ = 0;
};

// Walker's alias method: O(1) draws from a fixed discrete distribution (births
// proportional to gradient magnitude, say).
class AliasTable {
 public:
  AliasTable() = default;
  // weights >= 0 with a positive sum.
  explicit AliasTable(const std::vector<double>& weights);
  int Sample(Rng& rng) const;
  // Probability of index i.
  double Probability(int i) const { return probability_[i]; }
  int size() const { return static_cast<int>(prob_.size()); }

 private:
  std::vector<double> prob_;
  std::vector<int> alias_;
  std::vector<double> probability_;
};

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_RNG_H_
