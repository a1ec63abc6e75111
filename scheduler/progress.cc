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

}  // namespace parsimony::scheduler
