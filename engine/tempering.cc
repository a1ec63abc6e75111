#include "engine/tempering.h"

#include <sstream>

namespace parsimony {
namespace {

Status Invalid(const char* field, double value, const char* rule) {
  std::ostringstream err;
  err << field << " = " << value << " " << rule;
  return InvalidArgument(err.str());
}

}  // namespace

Status StopOptions::Check() const {
  if (max_proposals < -1) {
    return Invalid("StopOptions.max_proposals", max_proposals,
                   "must be -1 (unlimited) or >= 0");
  }
  if (max_wall_seconds < 0 && max_wall_seconds != -1) {
    return Invalid("StopOptions.max_wall_seconds", max_wall_seconds,
                   "must be -1 (unlimited) or >= 0");
  }
  if (max_proposals_without_improvement < -1) {
    return Invalid("StopOptions.max_proposals_without_improvement",
                   max_proposals_without_improvement,
                   "must be -1 (never) or >= 0");
  }
  if (!(improvement_tolerance >= 0)) {
    return Invalid("StopOptions.improvement_tolerance", improvement_tolerance,
                   "must be >= 0");
  }
  return Status::Ok();
}

Status TemperingOptions::Check() const {
  if (num_replicas < 1) {
    return Invalid("TemperingOptions.num_replicas", num_replicas, "must be >= 1");
  }
  if (!(min_temperature > 0)) {
    return Invalid("TemperingOptions.min_temperature", min_temperature,
                   "must be > 0");
  }
  if (!(max_temperature >= min_temperature)) {
    return Invalid("TemperingOptions.max_temperature", max_temperature,
                   "must be >= min_temperature");
  }
  if (proposals_per_round < 1) {
    return Invalid("TemperingOptions.proposals_per_round", proposals_per_round,
                   "must be >= 1");
  }
  if (!(target_swap_acceptance > 0 && target_swap_acceptance < 1)) {
    return Invalid("TemperingOptions.target_swap_acceptance",
                   target_swap_acceptance, "must be in (0, 1)");
  }
  if (!(adaptation_gain > 0)) {
    return Invalid("TemperingOptions.adaptation_gain", adaptation_gain,
                   "must be > 0");
  }
  if (!(adaptation_halflife_rounds > 0)) {
    return Invalid("TemperingOptions.adaptation_halflife_rounds",
                   adaptation_halflife_rounds, "must be > 0");
  }
  if (progress_every_rounds < 1) {
    return Invalid("TemperingOptions.progress_every_rounds",
                   progress_every_rounds, "must be >= 1");
  }
  PARSIMONY_RETURN_IF_ERROR(cooling.Check());
  return stop.Check();
}

namespace internal {

std::vector<double> GeometricLadder(int k, double lo, double hi) {
  std::vector<double> ladder(k);
  for (int l = 0; l < k; ++l) {
    ladder[l] = k == 1 ? lo
                       : lo * std::pow(hi / lo, static_cast<double>(l) / (k - 1));
  }
  return ladder;
}

RoundTripTracker::RoundTripTracker(int num_replicas)
    : num_levels_(num_replicas), direction_(num_replicas, 0) {
  if (num_replicas > 0) direction_[0] = +1;  // replica 0 starts coldest
}

void RoundTripTracker::Update(const std::vector<int>& level_of_replica) {
  if (num_levels_ < 2) return;
  for (size_t r = 0; r < level_of_replica.size(); ++r) {
    const int level = level_of_replica[r];
    if (level == num_levels_ - 1 && direction_[r] == +1) {
      direction_[r] = -1;
    } else if (level == 0) {
      if (direction_[r] == -1) ++round_trips_;
      direction_[r] = +1;
    }
  }
}

LadderAdapter::LadderAdapter(const std::vector<double>& ladder, double target,
                             double gain, double halflife)
    : target_(target), gain_(gain), halflife_(halflife) {
  for (size_t l = 0; l + 1 < ladder.size(); ++l) {
    log_gaps_.push_back(std::log(ladder[l + 1] / ladder[l]));
  }
}

void LadderAdapter::Record(int l, bool accepted) {
  // Too many accepted swaps: the levels are closer than they need to be, so
  // widen the gap; too few: narrow it. The gain decays so that the ladder
  // settles and the chain becomes (asymptotically) time-homogeneous.
  const double gain = gain_ * halflife_ / (halflife_ + static_cast<double>(round_));
  log_gaps_[l] += gain * ((accepted ? 1.0 : 0.0) - target_);
  log_gaps_[l] = std::max(log_gaps_[l], 1e-4);
}

void LadderAdapter::EndRound(std::vector<double>* ladder) {
  ++round_;
  for (size_t l = 0; l < log_gaps_.size(); ++l) {
    (*ladder)[l + 1] = (*ladder)[l] * std::exp(log_gaps_[l]);
  }
}

}  // namespace internal
}  // namespace parsimony
