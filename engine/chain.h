// The Markov chain contract that every model implements, and one
// Metropolis–Hastings / reversible-jump step.
//
// A model is any type with these members (checked at compile time where
// used; templates rather than virtual calls because Step() is the innermost
// loop of every run):
//
//   double Energy() const;             // U(x) of the current state, T = 1
//   Proposal Propose(Rng& rng);        // applies one random move tentatively
//   void Accept();                     // keeps the tentative move
//   void Reject();                     // undoes it exactly
//   using Snapshot = ...;              // a copyable record of the state
//   Snapshot Save() const;
//   void Restore(const Snapshot&);
//
// Between Propose() and Accept()/Reject() no other member is called.
// Energy() after Reject() equals Energy() before Propose() (bit for bit: a
// model restores cached terms rather than recomputing them).
#ifndef PARSIMONY_ENGINE_CHAIN_H_
#define PARSIMONY_ENGINE_CHAIN_H_

#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/rng.h"

namespace parsimony {

// What a move reports about itself.
struct Proposal {
  // U(x') - U(x) at temperature 1.
  double delta_energy = 0;
  // log[q(x | x') / q(x' | x)], plus log|Jacobian| for a jump between
  // dimensions (Green 1995), so that acceptance is
  // min(1, exp(-delta_energy / T + log_proposal_ratio)).
  double log_proposal_ratio = 0;
  // Index of the move kind, for per-move statistics.
  int move = 0;
  // False when no move was possible (a death in an empty state, say): the
  // state is unchanged, the proposal counts as rejected and Reject() is not
  // called.
  bool feasible = true;
};

// The Metropolis–Hastings–Green rule.
struct MetropolisHastings {
  double LogAcceptance(const Proposal& p, double temperature) const {
    return -p.delta_energy / temperature + p.log_proposal_ratio;
  }
};

// Per-move-kind counters of one chain.
struct MoveStats {
  std::vector<int64_t> proposed;
  std::vector<int64_t> accepted;

  void Record(int move, bool was_accepted) {
    if (move >= static_cast<int>(proposed.size())) {
      proposed.resize(move + 1, 0);
      accepted.resize(move + 1, 0);
    }
    ++proposed[move];
    if (was_accepted) ++accepted[move];
  }
  int64_t TotalProposed() const;
  int64_t TotalAccepted() const;
};

// One proposal at `temperature` > 0, accepted or rejected by `rule`.
// Returns whether it was accepted. The uniform is drawn only when the move is
// not accepted outright, which keeps downhill moves cheap; either way the
// stream is a function of the chain's history alone.
template <class Model, class Rule = MetropolisHastings>
bool Step(Model& model, double temperature, Rng& rng, MoveStats* stats,
          const Rule& rule = Rule()) {
  const Proposal p = model.Propose(rng);
  if (!p.feasible) {
    if (stats) stats->Record(p.move, false);
    return false;
  }
  const double log_alpha = rule.LogAcceptance(p, temperature);
  const bool accept =
      log_alpha >= 0 || (std::log(rng.Uniform()) < log_alpha);
  if (accept) {
    model.Accept();
  } else {
    model.Reject();
  }
  if (stats) stats->Record(p.move, accept);
  return accept;
}

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_CHAIN_H_
