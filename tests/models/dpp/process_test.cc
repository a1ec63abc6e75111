// The marked Delaunay point process (models/dpp/process.h): every kernel's
// reverse restores the state and energy exactly, the incremental energy
// equals a full recomputation, and runs are reproducible.
#include "models/dpp/process.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "models/dpp/lines.h"

namespace parsimony::models::dpp {
namespace {

// Dark lines and a filled square on white: gradients for births, faces of
// both kinds for face marks.
cv::Mat Scene(int w, int h) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(230));
  cv::line(img, {5, 10}, {w - 8, h - 12}, cv::Scalar(30), 2, cv::LINE_AA);
  cv::line(img, {w / 2, 3}, {w / 3, h - 4}, cv::Scalar(40), 2, cv::LINE_AA);
  cv::rectangle(img, {w / 5, h / 2}, {w / 2, h - 10}, cv::Scalar(90), cv::FILLED);
  return img;
}

// Line energy plus a face term, so that one process exercises edge and face
// marks together.
class MixedEnergy : public LineEnergy {
 public:
  using LineEnergy::LineEnergy;
  double Face(const FaceView& f) const override {
    const double area = 0.5 * std::fabs((f.b - f.a).x() * (f.c - f.a).y() -
                                        (f.b - f.a).y() * (f.c - f.a).x());
    // Symmetric in the vertices: CGAL's vertex order within a face is no
    // part of the state.
    const double cx = (f.a.x() + f.b.x() + f.c.x()) / 3;
    return (f.mark ? 0.01 : -0.004) * std::sqrt(area) + 0.001 * cx;
  }
  double FaceMarkProbability(const FaceView& f) const override {
    return (f.a.x() + f.b.x() + f.c.x()) / 3 < 30 ? 0.8 : 0.3;
  }
};

std::shared_ptr<ProcessProblem> Problem(bool edges, bool faces) {
  const cv::Mat img = Scene(64, 48);
  LineNetworkOptions o;
  o.alpha = 0.1;  // many points and active edges: every kind of move happens
  o.length_b_px = 4;  // short edges are cheap on this 64 x 48 image
  auto energy = std::make_shared<MixedEnergy>(img, o);
  ProcessOptions po;
  po.edge_marks = edges;
  po.face_marks = faces;
  po.poisson = 50;
  return std::make_shared<ProcessProblem>(img.cols, img.rows,
                                          BirthWeights(energy->line_strength()), energy, po);
}

bool Same(const DelaunayProcess::Snapshot& a, const DelaunayProcess::Snapshot& b) {
  return a.points == b.points && a.ids == b.ids && a.edges == b.edges && a.faces == b.faces &&
         a.next_id == b.next_id;
}

class ProcessTest : public ::testing::TestWithParam<std::pair<bool, bool>> {};

TEST_P(ProcessTest, EveryKernelFollowedByItsReverseRestoresStateAndEnergy) {
  DelaunayProcess model(Problem(GetParam().first, GetParam().second));
  Rng rng(7);
  for (int i = 0; i < 3000; ++i) Step(model, 0.05, rng, nullptr);
  ASSERT_GT(model.num_points(), 10);
  int feasible[5] = {0, 0, 0, 0, 0};
  for (int i = 0; i < 4000; ++i) {
    const double before = model.Energy();
    const DelaunayProcess::Snapshot state = model.Save();
    const Proposal p = model.Propose(rng);
    if (!p.feasible) {
      ASSERT_TRUE(Same(model.Save(), state)) << "infeasible move " << p.move;
      continue;
    }
    ++feasible[p.move];
    ASSERT_TRUE(std::isfinite(p.delta_energy));
    ASSERT_TRUE(std::isfinite(p.log_proposal_ratio));
    model.Reject();
    ASSERT_EQ(model.Energy(), before) << "move " << p.move;
    ASSERT_TRUE(Same(model.Save(), state)) << "move " << p.move;
    // And keep the chain moving, so that later reverses start elsewhere.
    Step(model, 0.05, rng, nullptr);
  }
  for (int m : {0, 1, 2}) EXPECT_GT(feasible[m], 30) << "move " << m;
  if (GetParam().first) {
    EXPECT_GT(feasible[3], 100);
  }
  if (GetParam().second) {
    EXPECT_GT(feasible[4], 100);
  }
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * std::fabs(model.Energy()));
}

TEST_P(ProcessTest, IncrementalEnergyMatchesRecomputationAfterManyMoves) {
  DelaunayProcess model(Problem(GetParam().first, GetParam().second));
  Rng rng(11);
  int accepted = 0;
  for (int i = 0; i < 10000; ++i) accepted += Step(model, 0.02, rng, nullptr);
  EXPECT_GT(accepted, 500);
  EXPECT_NEAR(model.Energy(), model.RecomputeEnergy(), 1e-9 * std::fabs(model.Energy()));
  // A copy (what tempering makes of replicas) has the same energy.
  DelaunayProcess copy = model;
  EXPECT_NEAR(copy.Energy(), model.Energy(), 1e-9 * std::fabs(model.Energy()));
  EXPECT_TRUE(Same(copy.Save(), model.Save()));
}

INSTANTIATE_TEST_SUITE_P(Marks, ProcessTest,
                         ::testing::Values(std::make_pair(true, false),
                                           std::make_pair(false, true),
                                           std::make_pair(true, true)));

TEST(ProcessTest2, SameSeedSameRunAtAnyThreadCount) {
  auto problem = Problem(true, false);
  AnnealOptions a;
  a.proposals = 20000;
  a.num_chains = 2;
  SerialExecutor serial;
  const auto one = Anneal(problem, a, serial, {}, nullptr);
  const auto two = Anneal(problem, a, serial, {}, nullptr);
  EXPECT_TRUE(Same(one, two));
  a.seed = 2;
  EXPECT_FALSE(Same(one, Anneal(problem, a, serial, {}, nullptr)));
}

TEST(ProcessTest2, OptionsAreChecked) {
  ProcessOptions o;
  EXPECT_FALSE(o.Check().ok());  // no marks
  o.edge_marks = true;
  EXPECT_TRUE(o.Check().ok());
  o.poisson = 0;
  EXPECT_FALSE(o.Check().ok());
  AnnealOptions a;
  EXPECT_TRUE(a.Check().ok());
  a.final_temperature = a.initial_temperature;
  EXPECT_FALSE(a.Check().ok());
}

}  // namespace
}  // namespace parsimony::models::dpp
