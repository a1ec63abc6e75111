// The process's own memory use, for tests that check a long run does not
// grow. Linux only (/proc); elsewhere the answer is "unknown".
#ifndef PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_
#define PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "engine/chain.h"
#include "engine/rng.h"

namespace parsimony::testing {

// Resident set size of this process in bytes (VmRSS of /proc/self/status,
// which the kernel gives in kB), or -1 when it cannot be read. Pages the
// allocator keeps but no longer uses still count, so compare two readings
// of one process rather than trusting one.
inline int64_t ResidentBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) != 0) continue;
    std::istringstream fields(line.substr(6));
    int64_t kb = -1;
    std::string unit;
    if (fields >> kb >> unit && unit == "kB" && kb >= 0) return kb * 1024;
    return -1;
  }
  return -1;
}

// What a chain at a fixed temperature did over a long run after a warm-up:
// its point counts and acceptance, and the memory before and after.
struct StationaryRun {
  int points_before = 0, min_points = 0, max_points = 0, points_after = 0;
  int64_t accepted = 0, proposals = 0;
  int64_t rss_before = 0, rss_after = 0;
  double warmup_s = 0, run_s = 0;

  double growth_bytes() const { return static_cast<double>(rss_after - rss_before); }
  void Print() const {
    std::printf(
        "points %d after warm-up, %d to %d during the run, %d at the end; %.1f %% accepted; "
        "RSS %.2f -> %.2f MB (%+.3f MB); %.1f s warm-up, %.1f s run\n",
        points_before, min_points, max_points, points_after, 100.0 * accepted / proposals,
        rss_before / 1048576.0, rss_after / 1048576.0, growth_bytes() / 1048576.0, warmup_s,
        run_s);
  }
};

// `warmup` then `proposals` Metropolis-Hastings steps of `model` (the chain
// contract of engine/chain.h, with num_points()) at `temperature`.
template <typename Model>
StationaryRun RunStationary(Model& model, double temperature, int64_t warmup, int64_t proposals,
                            Rng& rng) {
  using Clock = std::chrono::steady_clock;
  StationaryRun r;
  const auto t0 = Clock::now();
  for (int64_t i = 0; i < warmup; ++i) Step(model, temperature, rng, nullptr);
  r.points_before = r.min_points = r.max_points = model.num_points();
  r.rss_before = ResidentBytes();
  const auto t1 = Clock::now();
  for (int64_t i = 0; i < proposals; ++i) {
    r.accepted += Step(model, temperature, rng, nullptr);
    r.min_points = std::min(r.min_points, model.num_points());
    r.max_points = std::max(r.max_points, model.num_points());
  }
  r.rss_after = ResidentBytes();
  const auto t2 = Clock::now();
  r.points_after = model.num_points();
  r.proposals = proposals;
  r.warmup_s = std::chrono::duration<double>(t1 - t0).count();
  r.run_s = std::chrono::duration<double>(t2 - t1).count();
  return r;
}

// What every memory test of a chain expects of its run (recorded as test
// properties too): memory no more than `max_growth_bytes` up, and a
// stationary configuration size, so that the memory compared is that of one
// size: at least `min_points` (far more than the corners), far fewer than
// the pixels, and within a quarter of where the warm-up left it.
inline void ExpectFlatAndStationary(const StationaryRun& r, int min_points,
                                    double max_growth_bytes) {
  ::testing::Test::RecordProperty("rss_growth_bytes", std::to_string(r.rss_after - r.rss_before));
  ::testing::Test::RecordProperty("points", std::to_string(r.points_after));
  EXPECT_LT(r.growth_bytes(), max_growth_bytes);
  EXPECT_GE(r.points_before, min_points);
  EXPECT_LE(r.points_before, 5000);
  EXPECT_GE(r.min_points, 0.75 * r.points_before);
  EXPECT_LE(r.max_points, 1.25 * r.points_before);
}

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_
