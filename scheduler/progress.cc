#include "scheduler/progress.h"

#include <cmath>

#include <unistd.h>

namespace parsimony::scheduler {

ProgressLine::ProgressLine(bool quiet, std::FILE* out, bool force)
    : out_(out),
      enabled_(!quiet && (force || isatty(fileno(out)))),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

ProgressLine::~ProgressLine() { Finish(); }

double ProgressLine::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_)
      .count();
}

void ProgressLine::Update(const std::string& stage, long long proposals,
                          double best_energy) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  // Short runs print nothing; long ones refresh at 10 Hz so that the line
  // costs nothing next to the work.
  if (now - start_ < std::chrono::seconds(1)) return;
  if (shown_ && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  std::string line = "\r\033[K" + stage;
  char buf[128];
  if (proposals >= 0) {
    std::snprintf(buf, sizeof(buf), " | %lld proposals", proposals);
    line += buf;
  }
  if (!std::isnan(best_energy)) {
    std::snprintf(buf, sizeof(buf), " | best %.6g", best_energy);
    line += buf;
  }
  std::snprintf(buf, sizeof(buf), " | %.1f s", ElapsedSeconds());
  line += buf;
  std::fputs(line.c_str(), out_);
  std::fflush(out_);
  shown_ = true;
}

void ProgressLine::Finish() {
  if (shown_) {
    std::fputs("\r\033[K", out_);
    std::fflush(out_);
    shown_ = false;
  }
}

JobMonitor::JobMonitor(ProgressLine* progress, double time_limit_seconds)
    : progress_(progress),
      time_limit_(time_limit_seconds),
      start_(std::chrono::steady_clock::now()) {}

TemperingCallback JobMonitor::Callback(std::string stage) {
  return [this, stage = std::move(stage)](const TemperingProgress& p) {
    return Record(stage, p.proposals, p.best_energy);
  };
}

bool JobMonitor::Record(const std::string& stage, int64_t x, double best_energy) {
  progress_->Update(stage, x, best_energy);
  AddPoint(x, best_energy);
  return !Expired();
}

bool JobMonitor::Expired() {
  if (time_limit_ > 0 &&
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count() >
          time_limit_) {
    cut_ = true;
  }
  return cut_;
}

void JobMonitor::AddPoint(int64_t x, double best_energy) {
  if (x < last_x_ - offset_) offset_ = last_x_;  // a new run
  last_x_ = x + offset_;
  last_ = {last_x_, best_energy};
  if (seen_++ % stride_ == 0) {
    points_.push_back(last_);
    if (static_cast<int>(points_.size()) >= kMaxPoints) {
      std::vector<std::pair<int64_t, double>> kept;
      for (size_t i = 0; i < points_.size(); i += 2) kept.push_back(points_[i]);
      points_ = std::move(kept);
      stride_ *= 2;
    }
  }
}

nlohmann::json JobMonitor::Trace() const {
  if (points_.empty()) return nullptr;
  nlohmann::json points = nlohmann::json::array();
  for (const auto& [x, e] : points_) points.push_back({x, e});
  if (last_.first > points_.back().first) points.push_back({last_.first, last_.second});
  return {{"x", x_name_}, {"points", points}};
}

}  // namespace parsimony::scheduler
