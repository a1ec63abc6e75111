#include "models/sketch/hypergraph.h"

#include <cmath>

#include <gtest/gtest.h>

#include "engine/tempering.h"
#include "tests/models/sketch/graph_builder.h"

namespace parsimony::models::sketch {
namespace {

using testing::GraphBuilder;

std::vector<HyperEdge> OnePerEdge(const TopoGraph& g) {
  std::vector<HyperEdge> out;
  for (int e = 0; e < static_cast<int>(g.edges.size()); ++e) out.push_back({{{e, false}}, 3});
  return out;
}

// Two lines crossing at (50, 50), as four edges from the centre, plus a
// short spur at the centre that the skeleton of a thick crossing produces.
GraphBuilder Plus() {
  GraphBuilder b;
  const int c = b.Node(Vec2(50, 50));
  b.Line(b.Node(Vec2(0, 50)), c);
  b.Line(c, b.Node(Vec2(100, 50)));
  b.Line(b.Node(Vec2(50, 0)), c);
  b.Line(c, b.Node(Vec2(50, 100)));
  return b;
}

HypergraphModel::Snapshot Optimize(HypergraphModel model, uint64_t seed, int chains = 1) {
  TemperingOptions o;
  o.num_replicas = chains;
  o.max_temperature = chains > 1 ? 4 : 1;
  o.cooling.rate = 0.9995;
  o.cooling.final_temperature = 1e-3;
  o.seed = seed;
  std::vector<HypergraphModel> replicas(chains, model);
  SerialExecutor executor;
  return RunTempering(replicas, o, executor).best_state;
}

TEST(HypergraphTest, DefaultsAreValid) { EXPECT_TRUE(EnergyOptions().Check().ok()); }

TEST(HypergraphTest, CrossingLinesBecomeTwoStraightCurves) {
  GraphBuilder b = Plus();
  auto problem = MakeProblem(b.graph(), EnergyOptions(), Constraints(), 1.0);
  const auto best = Optimize(HypergraphModel(problem, OnePerEdge(b.graph())), 1);
  ASSERT_EQ(best.size(), 2u);
  for (const HyperEdge& h : best) {
    EXPECT_EQ(h.degree, 1);
    ASSERT_EQ(h.edges.size(), 2u);
    // Opposite arms: edges {0, 1} or {2, 3}.
    const int a = std::min(h.edges[0].edge, h.edges[1].edge);
    const int c = std::max(h.edges[0].edge, h.edges[1].edge);
    EXPECT_TRUE((a == 0 && c == 1) || (a == 2 && c == 3));
  }
}

TEST(HypergraphTest, LambdaTradesCurvesForError) {
  // A polyline zig-zag of 6 segments: low λ keeps corners, high λ merges.
  GraphBuilder b;
  int prev = b.Node(Vec2(0, 0));
  for (int i = 1; i <= 6; ++i) {
    const int next = b.Node(Vec2(20.0 * i, (i % 2) * 6.0));
    b.Line(prev, next);
    prev = next;
  }
  std::vector<size_t> counts;
  for (double lambda : {0.02, 0.5, 0.98}) {
    EnergyOptions e;
    e.lambda = lambda;
    auto problem = MakeProblem(b.graph(), e, Constraints(), 1.0);
    counts.push_back(Optimize(HypergraphModel(problem, OnePerEdge(b.graph())), 3).size());
  }
  EXPECT_GT(counts[0], counts[1]);
  EXPECT_GT(counts[1], counts[2]);
}

TEST(HypergraphTest, EveryMoveIsUndoneExactly) {
  GraphBuilder b = Plus();
  b.Line(b.Node(Vec2(0, 0)), 1);  // more junctions
  auto problem = MakeProblem(b.graph(), EnergyOptions(), Constraints(), 1.0);
  HypergraphModel model(problem, OnePerEdge(b.graph()));
  Rng rng(7);
  int feasible = 0;
  for (int i = 0; i < 5000; ++i) {
    const double before = model.Energy();
    const auto snapshot = model.Save();
    const Proposal p = model.Propose(rng);
    if (!p.feasible) continue;
    ++feasible;
    EXPECT_NEAR(model.Energy() - before, p.delta_energy, 1e-9);
    if (rng.Uniform() < 0.5) {
      model.Reject();
      ASSERT_EQ(model.Energy(), before);  // bit for bit
      ASSERT_EQ(model.num_hyperedges(), static_cast<int>(snapshot.size()));
    } else {
      model.Accept();
    }
    ASSERT_TRUE(model.IsConsistent()) << "after move " << p.move << " at step " << i;
  }
  EXPECT_GT(feasible, 1000);
}

TEST(HypergraphTest, IncrementalEnergyMatchesRecomputationAfterManyMoves) {
  GraphBuilder b = Plus();
  auto problem = MakeProblem(b.graph(), EnergyOptions(), Constraints(), 1.0);
  HypergraphModel model(problem, OnePerEdge(b.graph()));
  Rng rng(11);
  for (int i = 0; i < 10000; ++i) Step(model, 1.0, rng, nullptr);
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * std::fabs(model.RecomputeEnergy()));
  EXPECT_TRUE(model.IsConsistent());
}

TEST(HypergraphTest, SplitConstraintKeepsSegmentsApartAndFreezeKeepsThem) {
  GraphBuilder b = Plus();
  Constraints c;
  c.split_pairs = {{0, 1}};
  auto problem = MakeProblem(b.graph(), EnergyOptions(), c, 1.0);
  const auto best = Optimize(HypergraphModel(problem, OnePerEdge(b.graph())), 5);
  for (const HyperEdge& h : best) {
    bool has0 = false, has1 = false;
    for (const auto& e : h.edges) {
      has0 = has0 || e.edge == 0;
      has1 = has1 || e.edge == 1;
    }
    EXPECT_FALSE(has0 && has1);
  }
  Constraints f;
  f.frozen = {2};
  auto frozen = MakeProblem(b.graph(), EnergyOptions(), f, 1.0);
  const auto kept = Optimize(HypergraphModel(frozen, OnePerEdge(b.graph())), 5);
  int alone = 0;
  for (const HyperEdge& h : kept) {
    if (h.edges.size() == 1 && h.edges[0].edge == 2) {
      ++alone;
      EXPECT_EQ(h.degree, 3);  // untouched
    }
  }
  EXPECT_EQ(alone, 1);
}

}  // namespace
}  // namespace parsimony::models::sketch
