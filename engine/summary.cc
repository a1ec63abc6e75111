#include "engine/summary.h"

#include <cstdio>
#include <sstream>

namespace parsimony {

const char* TerminationName(Termination t) {
  switch (t) {
    case Termination::kConverged: return "CONVERGED";
    case Termination::kBudgetExhausted: return "BUDGET_EXHAUSTED";
    case Termination::kUserAborted: return "USER_ABORTED";
    case Termination::kIncomplete: return "INCOMPLETE";
    case Termination::kFailed: return "FAILED";
  }
  return "UNKNOWN";
}

std::string RunSummary::BriefReport() const {
  char buf[512];
  const double rate =
      proposals > 0 ? static_cast<double>(accepted) / proposals : 0.0;
  std::snprintf(buf, sizeof(buf),
                "%s, energy %.6g -> %.6g, %lld proposals (%.1f%% accepted), "
                "%zu replica(s), %.2f s",
                TerminationName(termination), initial_energy, best_energy,
                static_cast<long long>(proposals), 100 * rate,
                replica_acceptance.size(), wall_seconds);
  return buf;
}

std::string RunSummary::FullReport() const {
  std::ostringstream out;
  out << "Termination: " << TerminationName(termination) << " (" << message
      << ")\n";
  out << "Energy: initial " << initial_energy << ", best " << best_energy
      << " (replica " << best_replica << ")\n";
  out << "Proposals: " << proposals << ", accepted " << accepted << ", rounds "
      << rounds << "\n";
  out << "Final coldest temperature: " << final_temperature << "\n";
  for (size_t r = 0; r < replica_acceptance.size(); ++r) {
    out << "  replica " << r << " acceptance " << replica_acceptance[r]
        << "\n";
  }
  for (size_t l = 0; l < swap_acceptance.size(); ++l) {
    out << "  swap levels " << l << "-" << l + 1 << ": " << swap_attempts[l]
        << " attempts, acceptance " << swap_acceptance[l] << "\n";
  }
  if (!swap_acceptance.empty()) out << "Round trips: " << round_trips << "\n";
  for (size_t m = 0; m < move_proposed.size(); ++m) {
    out << "  move " << m << ": " << move_proposed[m] << " proposed, "
        << move_accepted[m] << " accepted\n";
  }
  out << "Time: " << wall_seconds << " s wall, " << move_seconds
      << " s in moves\n";
  return out.str();
}

}  // namespace parsimony
