// The live progress line on stderr: shown only on a terminal, only once a run
// has lasted a second, at most ten times a second, and never with --quiet.
#ifndef PARSIMONY_SCHEDULER_PROGRESS_H_
#define PARSIMONY_SCHEDULER_PROGRESS_H_

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace parsimony::scheduler {

class ProgressLine {
 public:
  // enabled = !quiet && stderr is a terminal, unless `force` (tests).
  explicit ProgressLine(bool quiet, std::FILE* out = stderr, bool force = false);
  ~ProgressLine();

  // `stage` names what runs ("sketch: exploring", "batch 3/40"); the other
  // fields are shown when non-negative.
  void Update(const std::string& stage, long long proposals = -1,
              double best_energy = NAN);
  // Erases the line so that ordinary output follows cleanly.
  void Finish();
  bool enabled() const { return enabled_; }
  double ElapsedSeconds() const;

 private:
  std::FILE* out_;
  bool enabled_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_PROGRESS_H_
