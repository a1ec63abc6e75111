// What a run reports about itself (after Ceres' Solver::Summary): why it
// stopped, energies, counts, rates and timings.
#ifndef PARSIMONY_ENGINE_SUMMARY_H_
#define PARSIMONY_ENGINE_SUMMARY_H_

#include <cstdint>
#include <string>
#include <vector>

namespace parsimony {

enum class Termination {
  kConverged,        // reached T_end, exhausted a tree, or stopped improving
  kBudgetExhausted,  // proposal, leaf or wall-time budget spent
  kUserAborted,      // the progress callback asked to stop
  kIncomplete,       // not run to any stop yet
  kFailed,           // an error; see message
};

const char* TerminationName(Termination t);

struct RunSummary {
  Termination termination = Termination::kIncomplete;
  // One line saying why the run stopped, for a human.
  std::string message;

  double initial_energy = 0;
  double best_energy = 0;
  // Replica that found the best state.
  int best_replica = 0;
  // Coldest temperature when the run stopped.
  double final_temperature = 0;

  // Totals over all replicas.
  int64_t proposals = 0;
  int64_t accepted = 0;
  int64_t rounds = 0;

  // Acceptance rate of each replica, indexed by replica (not by level).
  std::vector<double> replica_acceptance;
  // Per adjacent pair of temperature levels (l, l + 1): attempts and rate.
  std::vector<int64_t> swap_attempts;
  std::vector<double> swap_acceptance;
  // Completed coldest -> hottest -> coldest journeys, over all replicas.
  int64_t round_trips = 0;
  // The ladder's temperatures when the run stopped, coldest first.
  std::vector<double> final_ladder;
  // Per move kind, over all replicas.
  std::vector<int64_t> move_proposed;
  std::vector<int64_t> move_accepted;

  double wall_seconds = 0;
  // Seconds spent in the replicas' moves, summed over replicas (so it can
  // exceed wall_seconds with several threads).
  double move_seconds = 0;

  bool IsSolutionUsable() const {
    return termination != Termination::kFailed &&
           termination != Termination::kIncomplete;
  }
  // One line: termination, energies, proposals, acceptance, time.
  std::string BriefReport() const;
  // Several lines, with per-replica, per-pair and per-move figures.
  std::string FullReport() const;
};

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_SUMMARY_H_
