// A long DelaunayProcess chain for the line-network energy (the generic
// marked point process behind `dpp lines` and `dpp sketch`) at a fixed
// temperature must not grow in memory once its point count is stationary:
// births and deaths reuse the triangulation's storage, and the undo record,
// the edge marks keyed by vertex ids and the scratch buffers stay bounded.
// A leak of a few bytes per proposal shows up as megabytes here.
#include <algorithm>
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
  const testing::StationaryRun r =
      testing::RunStationary(model, kTemperature, kWarmupProposals, kRunProposals, rng);
  r.Print();
  testing::ExpectFlatAndStationary(r, 50, kMaxGrowthBytes);
  EXPECT_GT(r.accepted, kRunProposals / 100);  // the chain kept moving
  // The incremental energy is still the energy after 350,000 moves.
  //
  // A relocation is kept only when the faces around the moved vertex stay
  // the same triangles (PointSet::SafetyDomain::kSameFaces): with the same
  // neighbour set alone, a reordered ring flips an edge outside the star,
  // and this seed once drifted by 3.3e-4 from that.
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * std::fabs(model.Energy()))
      << "incremental energy drifted from a full recomputation";
}

}  // namespace
}  // namespace parsimony::models::dpp
