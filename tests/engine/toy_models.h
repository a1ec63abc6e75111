// Small models with exactly known answers, for testing samplers.
#ifndef PARSIMONY_TESTS_ENGINE_TOY_MODELS_H_
#define PARSIMONY_TESTS_ENGINE_TOY_MODELS_H_

#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/chain.h"
#include "engine/rng.h"

namespace parsimony::testing {

// A double well on the states 0..n-1. The proposal mixes an asymmetric local
// step (+1 with probability 0.7, -1 with 0.3) with a uniform jump, so a rule
// that forgets the proposal ratio samples the wrong distribution.
class DoubleWell {
 public:
  using Snapshot = int;
  static constexpr int kStates = 50;
  static constexpr double kLocal = 0.5;  // probability of a local step

  explicit DoubleWell(int start = 0) : x_(start) {}

  static double EnergyOf(int x) {
    const double z = (x - 24.5) / 15.0;
    return 2.0 * (z * z - 1) * (z * z - 1);
  }
  // q(to | from) of the mixture proposal.
  static double ProposalDensity(int from, int to) {
    double q = (1 - kLocal) / kStates;
    if (to == from + 1) q += kLocal * 0.7;
    if (to == from - 1) q += kLocal * 0.3;
    return q;
  }

  double Energy() const { return EnergyOf(x_); }
  Proposal Propose(Rng& rng) {
    int to;
    if (rng.Uniform() < kLocal) {
      to = x_ + (rng.Uniform() < 0.7 ? 1 : -1);
    } else {
      to = static_cast<int>(rng.UniformInt(uint64_t{kStates}));
    }
    Proposal p;
    if (to < 0 || to >= kStates) {
      p.feasible = false;  // outside the support: rejected, nothing changed
      return p;
    }
    p.delta_energy = EnergyOf(to) - EnergyOf(x_);
    p.log_proposal_ratio =
        std::log(ProposalDensity(to, x_)) - std::log(ProposalDensity(x_, to));
    previous_ = x_;
    x_ = to;
    return p;
  }
  void Accept() {}
  void Reject() { x_ = previous_; }
  Snapshot Save() const { return x_; }
  void Restore(const Snapshot& s) { x_ = s; }
  int x() const { return x_; }

 private:
  int x_;
  int previous_ = 0;
};

// A Sherrington–Kirkpatrick spin glass on n spins:
// E(s) = -sum_{i<j} J_ij s_i s_j, J_ij ~ N(0, 1/n). Single spin flips.
class SpinGlass {
 public:
  using Snapshot = std::vector<int8_t>;

  SpinGlass(int n, uint64_t instance_seed) : n_(n), j_(n * n, 0.0), s_(n, 1) {
    Rng rng(StreamKey{instance_seed, 0, 0, 0, 0x5350494e});
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        j_[a * n + b] = j_[b * n + a] = rng.Normal() / std::sqrt(double(n));
      }
    }
    energy_ = FullEnergy(s_);
  }

  double FullEnergy(const std::vector<int8_t>& s) const {
    double e = 0;
    for (int a = 0; a < n_; ++a) {
      for (int b = a + 1; b < n_; ++b) e -= j_[a * n_ + b] * s[a] * s[b];
    }
    return e;
  }
  // Exact ground-state energy by enumerating 2^(n-1) states (spin 0 fixed by
  // symmetry) in Gray-code order with local fields.
  double BruteForceMinimum() const {
    std::vector<int8_t> s(n_, 1);
    std::vector<double> h(n_, 0.0);  // h_i = sum_j J_ij s_j
    for (int a = 0; a < n_; ++a) {
      for (int b = 0; b < n_; ++b) h[a] += j_[a * n_ + b] * s[b];
    }
    double e = FullEnergy(s), best = e;
    const uint64_t count = uint64_t{1} << (n_ - 1);
    for (uint64_t g = 1; g < count; ++g) {
      const int i = 1 + __builtin_ctzll(g);  // flip spins 1..n-1
      e += 2.0 * s[i] * h[i];
      s[i] = -s[i];
      for (int b = 0; b < n_; ++b) h[b] += 2.0 * j_[b * n_ + i] * s[i];
      best = std::min(best, e);
    }
    return best;
  }

  double Energy() const { return energy_; }
  Proposal Propose(Rng& rng) {
    flipped_ = static_cast<int>(rng.UniformInt(uint64_t(n_)));
    double h = 0;
    for (int b = 0; b < n_; ++b) h += j_[flipped_ * n_ + b] * s_[b];
    Proposal p;
    p.delta_energy = 2.0 * s_[flipped_] * h;
    s_[flipped_] = -s_[flipped_];
    previous_energy_ = energy_;
    energy_ += p.delta_energy;
    return p;
  }
  void Accept() {}
  void Reject() {
    s_[flipped_] = -s_[flipped_];
    energy_ = previous_energy_;
  }
  Snapshot Save() const { return s_; }
  void Restore(const Snapshot& s) {
    s_ = s;
    energy_ = FullEnergy(s_);
  }

 private:
  int n_;
  std::vector<double> j_;
  std::vector<int8_t> s_;
  double energy_ = 0, previous_energy_ = 0;
  int flipped_ = 0;
};

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_ENGINE_TOY_MODELS_H_
