// A long DelaunayProcess chain for the line-network energy (the generic
// marked point process behind `dpp lines` and `dpp sketch`) at a fixed
// temperature must not grow in memory once its point count is stationary:
// births and deaths reuse the triangulation's storage, and the undo record,
// the edge marks keyed by vertex ids and the scratch buffers stay bounded.
// A leak of a few bytes per proposal shows up as megabytes here.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "engine/chain.h"
#include "engine/rng.h"
#include "models/dpp/lines.h"
#include "models/dpp/process.h"
#include "tests/support/networks.h"
#include "tests/support/process_memory.h"

namespace parsimony::models::dpp {
namespace {

// Counts and temperature measured on one core (Release): see the printout.
constexpr double kTemperature = 0.05;
constexpr int64_t kWarmupProposals = 50000;
constexpr int64_t kRunProposals = 300000;
// A leak of 14 bytes per proposal would cross this.
constexpr double kMaxGrowthBytes = 4 << 20;

// The problem ExtractLineNetwork builds (models/dpp/lines.cc), on a
// 256 x 256 generated tile grid with the default options.
std::shared_ptr<ProcessProblem> TileGridProblem() {
  testing::TileGridOptions grid;
  grid.width = 256;
  grid.height = 256;
  const cv::Mat image = testing::GenerateTileGrid(grid).image;
  const LineNetworkOptions options;
  auto energy = std::make_shared<LineEnergy>(image, options);
  ProcessOptions po = options.process;
  po.edge_marks = true;
  po.face_marks = false;
  return std::make_shared<ProcessProblem>(image.cols, image.rows,
                                          BirthWeights(energy->line_strength()), energy, po);
}

TEST(ProcessMemoryTest, ResidentMemoryStaysFlatOverALongLineNetworkChain) {
  if (testing::ResidentBytes() < 0) GTEST_SKIP() << "no /proc/self/status: memory unknown";
  DelaunayProcess model(TileGridProblem());
  Rng rng(7);
  const auto t0 = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < kWarmupProposals; ++i) Step(model, kTemperature, rng, nullptr);
  const int points_before = model.num_points();
  const int64_t rss_before = testing::ResidentBytes();
  const auto t1 = std::chrono::steady_clock::now();
  int min_points = points_before, max_points = points_before;
  int64_t accepted = 0;
  for (int64_t i = 0; i < kRunProposals; ++i) {
    accepted += Step(model, kTemperature, rng, nullptr);
    min_points = std::min(min_points, model.num_points());
    max_points = std::max(max_points, model.num_points());
  }
  const int64_t rss_after = testing::ResidentBytes();
  const auto t2 = std::chrono::steady_clock::now();
  const double growth = static_cast<double>(rss_after - rss_before);
  std::printf(
      "points %d after warm-up, %d to %d during the run, %d at the end; %.1f %% accepted; "
      "RSS %.2f -> %.2f MB (%+.3f MB); %.1f s warm-up, %.1f s run\n",
      points_before, min_points, max_points, model.num_points(), 100.0 * accepted / kRunProposals,
      rss_before / 1048576.0, rss_after / 1048576.0, growth / 1048576.0,
      std::chrono::duration<double>(t1 - t0).count(),
      std::chrono::duration<double>(t2 - t1).count());
  RecordProperty("rss_growth_bytes", std::to_string(rss_after - rss_before));
  RecordProperty("points", std::to_string(model.num_points()));

  EXPECT_LT(growth, kMaxGrowthBytes);
  // Stationary, so the memory compared is that of one configuration size:
  // far more than the 4 corners, far fewer than the pixels, and within a
  // quarter of where the warm-up left it. The chain kept moving.
  EXPECT_GE(points_before, 50);
  EXPECT_LE(points_before, 5000);
  EXPECT_GE(min_points, 0.75 * points_before);
  EXPECT_LE(max_points, 1.25 * points_before);
  EXPECT_GT(accepted, kRunProposals / 100);
  // The incremental energy is still the energy after 350,000 moves.
  //
  // KNOWN FAILURE (reported, not fixed here): DelaunayProcess::
  // ProposeRelocation (models/dpp/process.cc) accepts a move when the moved
  // vertex's neighbours are the same *set* (sorted handles), but their
  // cyclic order can change, which flips an edge between two neighbours.
  // The before and after patches (IncidentFaces) then hold different ring
  // edges, so two unchanged edges do not cancel in ΔU. With this seed, the
  // relocation of vertex 2330 at proposal 88,227 (warm-up included) turns
  // edge 2-3138 into 3138-3161; ΔU misses U(2-3449) − U(3161-3449) =
  // −3.32e-4, which is all of the drift seen at the end.
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * std::fabs(model.Energy()))
      << "incremental energy drifted from a full recomputation: a relocation that keeps the "
         "neighbour set but reorders the ring flips an edge outside the star (known bug in "
         "DelaunayProcess::ProposeRelocation, models/dpp/process.cc; see the comment above)";
}

}  // namespace
}  // namespace parsimony::models::dpp
