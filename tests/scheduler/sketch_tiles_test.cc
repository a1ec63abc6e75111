// `parsimony sketch` in tiles (scheduler/sketch_tiled.h): on generated
// drawings whose curves cross tile borders, the tiled run scores like the
// untiled one (curve count, distance to the true curves, junction recall)
// and gives the same curves for any thread count.
#include "scheduler/sketch_tiled.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scheduler/parallel.h"
#include "tests/support/drawings.h"

namespace parsimony::scheduler {
namespace {

namespace sk = models::sketch;
using parsimony::testing::CompareNetworks;
using parsimony::testing::Drawing;
using parsimony::testing::DrawingOptions;
using parsimony::testing::GenerateDrawing;
using parsimony::testing::JunctionRecall;

struct SketchRun {
  std::vector<Bezier> curves;
  int regions = 0;
  int seam_hyperedges = 0;
};

// As `parsimony sketch` runs on this 2-core machine: two replicas in one
// tile, one chain a tile in tiles.
SketchRun Vectorize(const Drawing& d, int tile_px, int threads) {
  TiledSketchOptions o;
  o.sketch.num_chains = d.image.cols > tile_px || d.image.rows > tile_px ? 1 : 2;
  o.tiles.tile_px = tile_px;
  OpenMpExecutor executor(threads);
  auto result = VectorizeSketchTiled(d.image, o, {}, executor);
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  SketchRun run;
  if (!result.ok()) return run;
  for (const auto& c : result->curves) run.curves.push_back(c.curve);
  run.regions = result->num_regions;
  run.seam_hyperedges = result->seam_hyperedges;
  return run;
}

bool SameCurves(const std::vector<Bezier>& a, const std::vector<Bezier>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].control_points() != b[i].control_points()) return false;
  }
  return true;
}

struct Style {
  const char* name;
  double thickness;
  int strokes;
  double length_px;
  int curves;
  uint64_t seed;
};

class TiledSketchTest : public ::testing::TestWithParam<Style> {};

// A 1100 x 900 drawing in 3 x 2 tiles of about 367 x 450 px: dozens of
// curves cross the borders, and the borders fall on no round number.
TEST_P(TiledSketchTest, ScoresLikeUntiledForAnyThreadCount) {
  const Style s = GetParam();
  DrawingOptions o;
  o.width = 1100;
  o.height = 900;
  o.num_curves = s.curves;
  o.max_pieces = 2;
  o.thickness = s.thickness;
  o.strokes_per_curve = s.strokes;
  o.max_length_px = s.length_px;
  o.separation_px = 8;
  o.seed = s.seed;
  const Drawing d = GenerateDrawing(o);

  const SketchRun untiled = Vectorize(d, 2048, 2);
  const SketchRun tiled = Vectorize(d, 450, 2);
  const SketchRun tiled_1 = Vectorize(d, 450, 1);
  ASSERT_EQ(untiled.regions, 1);
  ASSERT_EQ(tiled.regions, 6);
  EXPECT_GT(tiled.seam_hyperedges, 0);
  EXPECT_TRUE(SameCurves(tiled.curves, tiled_1.curves)) << "the thread count changed the curves";

  const auto du = CompareNetworks(d.curves, untiled.curves);
  const auto dt = CompareNetworks(d.curves, tiled.curves);
  const double ju = JunctionRecall(d.junctions, untiled.curves, 2.0);
  const double jt = JunctionRecall(d.junctions, tiled.curves, 2.0);
  std::printf("%s: truth %d curves; untiled %zu curves, %.3f px, junctions %.2f; "
              "tiled %zu curves, %.3f px, junctions %.2f (%d seam hyperedges)\n",
              s.name, d.num_chains, untiled.curves.size(), du.mean_px, ju, tiled.curves.size(),
              dt.mean_px, jt, tiled.seam_hyperedges);
  EXPECT_LE(dt.mean_px, du.mean_px + 0.05);
  // Untiled runs with other seeds differ by a curve or two (48, 49, 48 and
  // 48 curves for seeds 1-4 on a square version of the thick drawing).
  EXPECT_LE(std::abs(static_cast<double>(tiled.curves.size()) -
                     static_cast<double>(untiled.curves.size())),
            std::max(2.0, 0.03 * untiled.curves.size()));
  // Within 3 % or one junction, whichever is more: the tiles' chains
  // explore other states, and on the sketchy drawing (22 junctions) one
  // junction is 0.045.
  EXPECT_GE(jt, ju - std::max(0.03, 1.0 / d.junctions.size()) - 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Styles, TiledSketchTest,
                         ::testing::Values(Style{"clean 3 px", 3, 1, 420, 60, 5},
                                           Style{"thick 9 px", 9, 1, 520, 30, 6},
                                           Style{"sketchy 2 px", 2, 3, 380, 40, 7}),
                         [](const auto& info) {
                           std::string n = info.param.name;
                           for (char& c : n) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

TEST(TiledSketchTest, ConstraintsAskForOneTile) {
  DrawingOptions o;
  o.width = 700;
  o.height = 300;
  const Drawing d = GenerateDrawing(o);
  TiledSketchOptions options;
  options.tiles.tile_px = 256;
  options.tiles.overlap_px = 64;
  sk::SketchConstraints constraints;
  constraints.freeze = {0};
  SerialExecutor executor;
  auto result = VectorizeSketchTiled(d.image, options, constraints, executor);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("raise --tile to at least 700"), std::string::npos)
      << result.status().ToString();
}

}  // namespace
}  // namespace parsimony::scheduler
