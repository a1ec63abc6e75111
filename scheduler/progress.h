// The live progress line on stderr: shown only on a terminal, only once a run
// has lasted a second, at most ten times a second, and never with --quiet.
#ifndef PARSIMONY_SCHEDULER_PROGRESS_H_
#define PARSIMONY_SCHEDULER_PROGRESS_H_

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/tempering.h"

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

// What a job's Monte Carlo runs report between rounds: it feeds the
// progress line, keeps a short trace of the best energy against proposals
// for the report, and stops the run at the job's time limit (the run then
// ends with its best state so far, which the command writes as usual).
class JobMonitor {
 public:
  // time_limit_seconds <= 0: no limit.
  JobMonitor(ProgressLine* progress, double time_limit_seconds);

  // For TemperingOptions' callback: shows `stage`, records, and returns
  // false once the time limit has passed.
  TemperingCallback Callback(std::string stage);
  // The same for runs that count something else than proposals (a tree
  // search's nodes): x must grow within one run; a run that starts again
  // from 0 continues the trace where the last one ended.
  bool Record(const std::string& stage, int64_t x, double best_energy);
  void Stage(const std::string& stage) { progress_->Update(stage); }
  // A trace point known only after the run (a tree search's leaves).
  void AddPoint(int64_t x, double best_energy);

  // Whether the time limit has passed (then cut() is true). Thread-safe,
  // for runs on several threads (tiles).
  bool Expired();
  // Whether a run was stopped by the time limit.
  bool cut() const { return cut_; }
  double time_limit_seconds() const { return time_limit_; }
  // {"x": "proposals", "points": [[x, best], ...]} with at most kMaxPoints
  // points spread over the whole run; null when nothing was recorded.
  nlohmann::json Trace() const;
  void set_trace_x(std::string name) { x_name_ = std::move(name); }

  static constexpr int kMaxPoints = 100;

 private:
  ProgressLine* progress_;
  double time_limit_;
  std::atomic<bool> cut_{false};
  std::chrono::steady_clock::time_point start_;
  std::string x_name_ = "proposals";
  // Points kept every stride_-th record; halved when full, so the trace
  // covers the whole run at any length.
  std::vector<std::pair<int64_t, double>> points_;
  int64_t stride_ = 1, seen_ = 0;
  int64_t offset_ = 0, last_x_ = 0;
  std::pair<int64_t, double> last_{-1, 0};
};

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_PROGRESS_H_
