// Parallel tempering with replica exchange, cooled for optimization.
//
// K replicas of a model run on a ladder of temperatures T_0 < ... < T_{K-1}
// (geometric between min_temperature and max_temperature). In each round,
// every replica makes `proposals_per_round` Metropolis–Hastings proposals at
// its level's temperature (concurrently, through a ParallelExecutor), then
// adjacent levels try to exchange replicas: the even pairs (0,1), (2,3), ...
// on even rounds and the odd pairs on odd rounds (non-reversible PT, Syed et
// al. 2021), each accepted with probability
//   min(1, exp((1/T_l - 1/T_{l+1}) (E_l - E_{l+1}))).
// With a cooling schedule the whole ladder is multiplied by the schedule's
// factor, so the run ends as an annealing of K interacting chains; the best
// state seen by any replica is kept and returned.
//
// Determinism: replica r draws from the stream (seed, image, tile, r) and the
// swap decisions from (seed, image, tile, purpose = kSwapStreamPurpose);
// statistics are summed in replica order. The result is therefore the same
// bit for bit for any executor and thread count, except when a wall-time
// budget cuts the run.
//
// K = 1 is plain simulated annealing (or plain MCMC with kConstant cooling).
#ifndef PARSIMONY_ENGINE_TEMPERING_H_
#define PARSIMONY_ENGINE_TEMPERING_H_

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "engine/chain.h"
#include "engine/cooling.h"
#include "engine/executor.h"
#include "engine/rng.h"
#include "engine/status.h"
#include "engine/summary.h"

namespace parsimony {

struct StopOptions {
  // Total proposals over all replicas, rounded up to a multiple of the
  // replica count; -1: unlimited.
  int64_t max_proposals = -1;
  // Wall-clock budget in seconds; -1: unlimited. Cuts determinism.
  double max_wall_seconds = -1;
  // Stop when the best energy has not improved for this many proposals
  // (over all replicas); -1: never.
  int64_t max_proposals_without_improvement = -1;
  // Relative change of the best energy that counts as an improvement.
  double improvement_tolerance = 1e-12;

  Status Check() const;
};

struct TemperingOptions {
  // K, the number of replicas; >= 1.
  int num_replicas = 1;
  // Coldest and hottest temperatures of the ladder before cooling;
  // 0 < min <= max (equal when K = 1).
  double min_temperature = 1.0;
  double max_temperature = 10.0;
  // Proposals each replica makes between two swap rounds; >= 1.
  int proposals_per_round = 100;
  // Adapt the ladder's log-spacings toward target_swap_acceptance
  // (Robbins–Monro with a decaying gain), keeping the coldest level fixed.
  bool adapt_ladder = false;
  // Target acceptance of swaps between adjacent levels, in (0, 1).
  double target_swap_acceptance = 0.3;
  // Initial gain of the adaptation, > 0, and the number of rounds over which
  // it halves, > 0.
  double adaptation_gain = 0.5;
  double adaptation_halflife_rounds = 100;
  CoolingOptions cooling;
  StopOptions stop;
  // With a wall-time budget (stop.max_wall_seconds > 0) and a cooling
  // schedule: cool geometrically in time instead of per proposal, so that
  // the coldest level reaches cooling.final_temperature when the budget
  // ends, however fast the machine or however many replicas share it.
  // Results then depend on timing.
  bool cool_by_wall_time = false;
  // Stream identity: every random number of the run derives from these.
  uint64_t seed = 0;
  uint64_t image_id = 0;
  uint64_t tile_id = 0;
  // Call the progress callback every this many rounds; >= 1.
  int progress_every_rounds = 1;

  Status Check() const;
};

// Progress reported between rounds, from the coordinating thread.
struct TemperingProgress {
  int64_t round = 0;
  int64_t proposals = 0;
  double best_energy = 0;
  double coldest_temperature = 0;
  double elapsed_seconds = 0;
  // Replica now at the coldest level, and its current energy.
  int coldest_replica = 0;
  double coldest_energy = 0;
};
// Return false to stop the run (USER_ABORTED; the best state so far is kept).
using TemperingCallback = std::function<bool(const TemperingProgress&)>;

constexpr uint64_t kSwapStreamPurpose = 0x5357415053ULL;  // "SWAPS"

namespace internal {

// Temperatures geometric between lo and hi, coldest first.
std::vector<double> GeometricLadder(int k, double lo, double hi);

// Tracks which extreme each replica visited last, to count round trips.
class RoundTripTracker {
 public:
  explicit RoundTripTracker(int num_replicas);
  // level_of_replica[r] after a swap round.
  void Update(const std::vector<int>& level_of_replica);
  int64_t round_trips() const { return round_trips_; }

 private:
  int num_levels_;
  std::vector<int> direction_;  // +1: last extreme was the coldest; -1: hottest
  int64_t round_trips_ = 0;
};

// Robbins–Monro adaptation of the ladder's log gaps.
class LadderAdapter {
 public:
  LadderAdapter(const std::vector<double>& ladder, double target, double gain,
                double halflife);
  // One swap attempt between levels l and l + 1 with outcome `accepted`.
  void Record(int l, bool accepted);
  // Called once per round, after Record() calls; updates the ladder.
  void EndRound(std::vector<double>* ladder);

 private:
  std::vector<double> log_gaps_;
  double target_, gain_, halflife_;
  int64_t round_ = 0;
};

}  // namespace internal

template <class Model>
struct TemperingResult {
  typename Model::Snapshot best_state;
  double best_energy = std::numeric_limits<double>::infinity();
  RunSummary summary;
};

// Runs parallel tempering over `replicas` (one model per replica, typically
// copies of one initial state; replicas.size() == options.num_replicas).
// Preconditions: options.Check() is OK. The replicas are left in their final
// states.
template <class Model, class Rule = MetropolisHastings>
TemperingResult<Model> RunTempering(std::vector<Model>& replicas,
                                    const TemperingOptions& options,
                                    ParallelExecutor& executor,
                                    const TemperingCallback& callback = {},
                                    const Rule& rule = Rule()) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const Status check = options.Check();
  CHECK(check.ok()) << check.ToString();
  const int k = options.num_replicas;
  CHECK_EQ(static_cast<int>(replicas.size()), k);

  std::vector<double> ladder = internal::GeometricLadder(
      k, options.min_temperature, options.max_temperature);
  std::vector<int> level_of_replica(k), replica_at_level(k);
  for (int r = 0; r < k; ++r) level_of_replica[r] = replica_at_level[r] = r;

  struct ReplicaRun {
    Rng rng;
    double energy = 0;
    double best_energy = 0;
    typename Model::Snapshot best;
    MoveStats stats;
    double move_seconds = 0;
  };
  std::vector<ReplicaRun> runs(k);
  for (int r = 0; r < k; ++r) {
    runs[r].rng = Rng(StreamKey{options.seed, options.image_id,
                                options.tile_id, static_cast<uint64_t>(r), 0});
    runs[r].energy = replicas[r].Energy();
    runs[r].best_energy = runs[r].energy;
    runs[r].best = replicas[r].Save();
  }
  Rng swap_rng(StreamKey{options.seed, options.image_id, options.tile_id, 0,
                         kSwapStreamPurpose});
  internal::RoundTripTracker round_trips(k);
  internal::LadderAdapter adapter(ladder, options.target_swap_acceptance,
                                  options.adaptation_gain,
                                  options.adaptation_halflife_rounds);
  std::vector<int64_t> swap_attempts(std::max(0, k - 1), 0);
  std::vector<int64_t> swap_accepts(std::max(0, k - 1), 0);

  TemperingResult<Model> result;
  RunSummary& summary = result.summary;
  summary.initial_energy = runs[0].energy;
  double global_best = runs[0].energy;
  for (int r = 1; r < k; ++r) global_best = std::min(global_best, runs[r].energy);
  int64_t last_improvement_at = 0;

  int64_t step = 0;  // proposals made by each replica so far
  double last_coldest = ladder[0];
  int64_t round = 0;
  const bool cooled =
      options.cooling.schedule != CoolingOptions::Schedule::kConstant;
  auto elapsed = [&] {
    return std::chrono::duration<double>(Clock::now() - start).count();
  };

  while (true) {
    // Size this round so that a proposal budget is met: every replica makes
    // the same number of proposals, so the budget is rounded up to a
    // multiple of K (a budget below K still runs one proposal each).
    int64_t n = options.proposals_per_round;
    if (options.stop.max_proposals >= 0) {
      n = std::min<int64_t>(n, (options.stop.max_proposals - step * k + k - 1) / k);
    }
    if (n <= 0) {
      summary.termination = Termination::kBudgetExhausted;
      summary.message = "proposal budget spent";
      break;
    }
    const bool by_time = cooled && options.cool_by_wall_time &&
                         options.stop.max_wall_seconds > 0;
    const double time_factor =
        by_time ? std::pow(options.cooling.final_temperature / options.min_temperature,
                           std::min(1.0, elapsed() / options.stop.max_wall_seconds))
                : 1.0;
    executor.ParallelFor(k, [&](int r) {
      const auto t0 = Clock::now();
      ReplicaRun& run = runs[r];
      Model& model = replicas[r];
      const double base = ladder[level_of_replica[r]];
      for (int64_t i = 0; i < n; ++i) {
        const double t = by_time ? base * time_factor
                         : cooled ? base * CoolingFactor(options.cooling, step + i)
                                  : base;
        if (Step(model, t, run.rng, &run.stats, rule)) {
          run.energy = model.Energy();
          if (run.energy < run.best_energy) {
            run.best_energy = run.energy;
            run.best = model.Save();
          }
        }
      }
      run.move_seconds +=
          std::chrono::duration<double>(Clock::now() - t0).count();
    });
    step += n;
    ++round;

    // Replica exchange between adjacent levels, at the temperatures the
    // replicas have just been sampling at.
    const double factor = by_time  ? time_factor
                          : cooled ? CoolingFactor(options.cooling, step - 1)
                                   : 1.0;
    for (int l = static_cast<int>(round % 2 == 1 ? 0 : 1); l + 1 < k; l += 2) {
      const int a = replica_at_level[l], b = replica_at_level[l + 1];
      const double beta_lo = 1.0 / (ladder[l] * factor);
      const double beta_hi = 1.0 / (ladder[l + 1] * factor);
      const double log_alpha =
          (beta_lo - beta_hi) * (runs[a].energy - runs[b].energy);
      const bool accept =
          log_alpha >= 0 || std::log(swap_rng.Uniform()) < log_alpha;
      ++swap_attempts[l];
      if (accept) {
        ++swap_accepts[l];
        std::swap(replica_at_level[l], replica_at_level[l + 1]);
        level_of_replica[replica_at_level[l]] = l;
        level_of_replica[replica_at_level[l + 1]] = l + 1;
      }
      if (options.adapt_ladder) adapter.Record(l, accept);
    }
    if (options.adapt_ladder && k > 1) adapter.EndRound(&ladder);
    round_trips.Update(level_of_replica);

    double round_best = global_best;
    for (int r = 0; r < k; ++r) round_best = std::min(round_best, runs[r].best_energy);
    if (round_best < global_best - options.stop.improvement_tolerance *
                                       std::max(1.0, std::fabs(global_best))) {
      last_improvement_at = step * k;
    }
    global_best = std::min(global_best, round_best);

    const double coldest = ladder[0] * factor;
    last_coldest = coldest;
    if (callback && round % options.progress_every_rounds == 0) {
      TemperingProgress progress{round,     step * k,
                                 global_best, coldest,
                                 elapsed(),  replica_at_level[0],
                                 runs[replica_at_level[0]].energy};
      if (!callback(progress)) {
        summary.termination = Termination::kUserAborted;
        summary.message = "stopped by the progress callback";
        break;
      }
    }
    if (cooled && coldest < options.cooling.final_temperature) {
      summary.termination = Termination::kConverged;
      summary.message = "coldest temperature reached the final temperature";
      break;
    }
    if (options.stop.max_proposals >= 0 &&
        step * k >= options.stop.max_proposals) {
      summary.termination = Termination::kBudgetExhausted;
      summary.message = "proposal budget spent";
      break;
    }
    if (options.stop.max_wall_seconds >= 0 &&
        elapsed() >= options.stop.max_wall_seconds) {
      summary.termination = Termination::kBudgetExhausted;
      summary.message = "wall-time budget spent";
      break;
    }
    if (options.stop.max_proposals_without_improvement >= 0 &&
        step * k - last_improvement_at >=
            options.stop.max_proposals_without_improvement) {
      summary.termination = Termination::kConverged;
      summary.message = "best energy stopped improving";
      break;
    }
  }

  // The best over replicas; ties go to the lowest replica index so that the
  // choice does not depend on timing.
  int best = 0;
  for (int r = 1; r < k; ++r) {
    if (runs[r].best_energy < runs[best].best_energy) best = r;
  }
  result.best_state = runs[best].best;
  result.best_energy = runs[best].best_energy;

  summary.best_energy = runs[best].best_energy;
  summary.best_replica = best;
  summary.rounds = round;
  summary.final_temperature = last_coldest;
  summary.final_ladder = ladder;
  summary.round_trips = round_trips.round_trips();
  for (int r = 0; r < k; ++r) {
    const MoveStats& s = runs[r].stats;
    const int64_t p = s.TotalProposed(), a = s.TotalAccepted();
    summary.proposals += p;
    summary.accepted += a;
    summary.replica_acceptance.push_back(p > 0 ? static_cast<double>(a) / p : 0);
    if (summary.move_proposed.size() < s.proposed.size()) {
      summary.move_proposed.resize(s.proposed.size(), 0);
      summary.move_accepted.resize(s.proposed.size(), 0);
    }
    for (size_t m = 0; m < s.proposed.size(); ++m) {
      summary.move_proposed[m] += s.proposed[m];
      summary.move_accepted[m] += s.accepted[m];
    }
    summary.move_seconds += runs[r].move_seconds;
  }
  summary.swap_attempts = swap_attempts;
  for (size_t l = 0; l < swap_attempts.size(); ++l) {
    summary.swap_acceptance.push_back(
        swap_attempts[l] > 0
            ? static_cast<double>(swap_accepts[l]) / swap_attempts[l]
            : 0.0);
  }
  summary.wall_seconds = elapsed();
  return result;
}

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_TEMPERING_H_
