// PointSet, under every DPP model: a refused move must leave the state as it
// was, list order and ids included, or a chain's next draws (uniform over the
// list) would differ from a chain that never tried the move.
#include "models/dpp/point_set.h"

#include <set>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

namespace parsimony::models::dpp {
namespace {

// Every vertex (corners too) as (x, y, id, list index), and every finite face
// by its sorted ids: two sets with the same state give the same picture.
struct Picture {
  std::vector<std::tuple<double, double, uint32_t, int>> vertices;
  std::set<std::array<uint32_t, 3>> faces;
  uint32_t next_id;
  bool operator==(const Picture& o) const {
    return vertices == o.vertices && faces == o.faces && next_id == o.next_id;
  }
};

Picture PictureOf(const PointSet& set) {
  Picture p;
  for (VertexHandle v : set.AllVertices()) {
    p.vertices.emplace_back(v->point().x(), v->point().y(), v->info().id, v->info().index);
  }
  const Delaunay& dt = set.triangulation();
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    p.faces.insert(set.KeyOf(f).ids);
  }
  p.next_id = set.next_id();
  return p;
}

PointSet RandomSet(int points, uint64_t seed) {
  PointSet set;
  set.Reset(64, 48);
  Rng rng(seed);
  while (set.num_points() < points) {
    const Point at(rng.Uniform(0.5, 63.5), rng.Uniform(0.5, 47.5));
    std::vector<FaceHandle> zone;
    if (set.ConflictZone(at, &zone)) set.Insert(at);
  }
  return set;
}

TEST(PointSetTest, CornersAndIds) {
  const PointSet set = RandomSet(30, 1);
  ASSERT_EQ(set.num_points(), 30);
  EXPECT_EQ(set.corners()[3]->point(), Point(64, 48));
  EXPECT_EQ(set.corners()[1]->info().id, 1u);
  EXPECT_EQ(set.points()[0]->info().id, 4u);
  EXPECT_EQ(set.next_id(), 34u);
  EXPECT_EQ(set.VertexAt(30), set.corners()[0]);
  EXPECT_EQ(set.AllVertices().size(), 34u);
}

TEST(PointSetTest, RefusedDeathsAndBirthsLeaveTheSameState) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    PointSet set = RandomSet(40, seed);
    const Picture before = PictureOf(set);
    // A death of a point in the middle of the list, undone.
    const PointSet::Removed r = set.Remove(set.points()[7]);
    EXPECT_EQ(set.num_points(), 39);
    set.PutBack(r);
    EXPECT_TRUE(PictureOf(set) == before) << "seed " << seed;
    // A birth, undone: its id is given back.
    std::vector<FaceHandle> zone;
    const Point at(10.25, 20.75);
    ASSERT_TRUE(set.ConflictZone(at, &zone));
    EXPECT_FALSE(zone.empty());
    set.UndoInsert(set.Insert(at));
    EXPECT_TRUE(PictureOf(set) == before) << "seed " << seed;
  }
}

TEST(PointSetTest, RelocationsInsideTheirDomainOrNotAtAll) {
  int kept[2] = {0, 0}, refused[2] = {0, 0};
  for (int d = 0; d < 2; ++d) {
    const auto domain =
        d == 0 ? PointSet::SafetyDomain::kSameFaces : PointSet::SafetyDomain::kSameNeighbours;
    PointSet set = RandomSet(60, 3);
    Rng rng(9);
    for (int i = 0; i < 400; ++i) {
      VertexHandle v;
      Point to;
      if (!set.DrawRelocation(rng, 4, &v, &to)) continue;
      const Picture before = PictureOf(set);
      const std::vector<VertexHandle> ring = set.Ring(v);
      std::set<uint32_t> ring_ids;
      for (VertexHandle u : ring) ring_ids.insert(u->info().id);
      const Point from = v->point();
      if (!set.Relocate(v, to, domain)) {
        ++refused[d];
        EXPECT_TRUE(PictureOf(set) == before) << "a refused relocation changed the set";
        continue;
      }
      ++kept[d];
      EXPECT_EQ(v->point(), to);
      std::set<uint32_t> after;
      for (VertexHandle u : set.Ring(v)) after.insert(u->info().id);
      EXPECT_EQ(after, ring_ids) << "a kept relocation changed the neighbours";
      if (domain == PointSet::SafetyDomain::kSameFaces) {
        std::set<FaceKey> fb, fa;
        set.MoveBack(v, from);
        for (FaceHandle f : set.IncidentFaces(v)) fb.insert(set.KeyOf(f));
        ASSERT_TRUE(set.Relocate(v, to, domain));
        for (FaceHandle f : set.IncidentFaces(v)) fa.insert(set.KeyOf(f));
        EXPECT_EQ(fa, fb) << "a kept relocation changed the triangles around the vertex";
      }
      // MoveBack is the undo of a kept move.
      set.MoveBack(v, from);
      EXPECT_TRUE(PictureOf(set) == before);
      set.Relocate(v, to, domain);
    }
  }
  // Both outcomes occur, and the looser domain keeps at least as many.
  EXPECT_GT(kept[0], 20);
  EXPECT_GT(refused[0], 20);
  EXPECT_GE(kept[1], kept[0]);
}

}  // namespace
}  // namespace parsimony::models::dpp
