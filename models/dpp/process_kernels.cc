// ---------------------------------------------------------------------------
// The kernels of the marked Delaunay point process (thesis 6.2.3): birth
// and death with the Green ratio of eq. 6.5, relocation inside the safety
// domain, mark alteration, and their exact undo. The state and the local
// energy they evaluate are in process.cc.
// ---------------------------------------------------------------------------
#include <algorithm>
#include <cmath>

#include <glog/logging.h>

#include "models/dpp/process.h"

namespace parsimony::models::dpp {
namespace {

Vec2 ToVec(const Point& p) { return Vec2(p.x(), p.y()); }

}  // namespace

Proposal DelaunayProcess::Propose(Rng& rng) {
  const int kernel = static_cast<int>(rng.UniformInt(uint64_t{3}));
  if (kernel == 0) return rng.Uniform() < 0.5 ? ProposeBirth(rng) : ProposeDeath(rng);
  if (kernel == 1) return ProposeRelocation(rng);
  return ProposeMarkAlteration(rng);
}

Proposal DelaunayProcess::ProposeBirth(Rng& rng) {
  undo_ = Undo();
  undo_.energy = energy_;
  Proposal p;
  p.move = kBirth;
  int pixel;
  Point q;
  if (!set_.DrawBirth(rng, problem_->births, problem_->options.max_points, &pixel, &q)) {
    p.feasible = false;
    return p;
  }
  const Vec2 at(q.x(), q.y());
  // Points stay strictly inside the image: the hull is then always the
  // corners' rectangle.
  std::vector<FaceHandle> conflicts;
  if (!(at.x() > 0 && at.y() > 0 && at.x() < problem_->width && at.y() < problem_->height) ||
      !set_.ConflictZone(q, &conflicts)) {
    p.feasible = false;
    return p;
  }
  std::vector<VertexHandle> zone;
  for (FaceHandle f : conflicts) {
    for (int k = 0; k < 3; ++k) zone.push_back(f->vertex(k));
  }
  const double before = PatchOf(conflicts, zone).energy;
  double log_ratio = EraseMarks(InteriorEdges(conflicts), conflicts);
  const int n = num_points();
  VertexHandle v = set_.Insert(q);
  const std::vector<FaceHandle> star = set_.IncidentFaces(v);
  log_ratio -= DrawMarks(InteriorEdges(star), star, rng);
  zone.push_back(v);
  const double after = PatchOf(star, zone).energy;
  energy_ += after - before;
  p.delta_energy = after - before;
  p.log_proposal_ratio = log_ratio + BirthLogRatio(n + 1, at);
  undo_.move = kBirth;
  undo_.vertex = v;
  return p;
}

Proposal DelaunayProcess::ProposeDeath(Rng& rng) {
  undo_ = Undo();
  undo_.energy = energy_;
  Proposal p;
  p.move = kDeath;
  const int n = num_points();
  if (n == 0) {
    p.feasible = false;
    return p;
  }
  VertexHandle v = set_.DrawPoint(rng);
  const Vec2 at = ToVec(v->point());
  const std::vector<FaceHandle> star = set_.IncidentFaces(v);
  std::vector<VertexHandle> ring = set_.Ring(v);
  std::vector<VertexHandle> with_v = ring;
  with_v.push_back(v);
  const double before = PatchOf(star, with_v).energy;
  double log_ratio = EraseMarks(InteriorEdges(star), star);
  const std::vector<FaceKey> faces_before = FaceKeysAround(ring);
  undo_.removed = set_.Remove(v);
  const std::vector<FaceHandle> hole = HoleFaces(ring, faces_before);
  log_ratio -= DrawMarks(InteriorEdges(hole), hole, rng);
  const double after = PatchOf(hole, ring).energy;
  energy_ += after - before;
  p.delta_energy = after - before;
  p.log_proposal_ratio = log_ratio - BirthLogRatio(n, at);
  undo_.move = kDeath;
  return p;
}

Proposal DelaunayProcess::ProposeRelocation(Rng& rng) {
  undo_ = Undo();
  undo_.energy = energy_;
  Proposal p;
  p.move = kRelocate;
  VertexHandle v;
  Point to;
  if (!set_.DrawRelocation(rng, problem_->options.relocation_radius_px, &v, &to)) {
    p.feasible = false;
    return p;
  }
  const Point from = v->point();
  // The same neighbours are not enough: an edge between two of them can
  // flip, and its mark would need drawing.
  const std::vector<VertexHandle> star = set_.Star(v);
  const double before = PatchOf(set_.IncidentFaces(v), star).energy;
  if (!set_.Relocate(v, to, PointSet::SafetyDomain::kSameFaces)) {
    p.feasible = false;
    return p;
  }
  const double after = PatchOf(set_.IncidentFaces(v), star).energy;
  energy_ += after - before;
  p.delta_energy = after - before;
  undo_.move = kRelocate;
  undo_.vertex = v;
  undo_.from = from;
  return p;
}

Proposal DelaunayProcess::ProposeMarkAlteration(Rng& rng) {
  undo_ = Undo();
  undo_.energy = energy_;
  Proposal p;
  const ProcessOptions& o = problem_->options;
  // A vertex uniformly (corners included), then one of its edges or faces:
  // q(e) = (1/N)(1/deg a + 1/deg b), unchanged by the flip, so symmetric.
  const int n = num_points();
  const int pick = static_cast<int>(rng.UniformInt(uint64_t(n + 4)));
  VertexHandle v = set_.VertexAt(pick);
  const bool edge = o.edge_marks && (!o.face_marks || rng.Uniform() < 0.5);
  // Candidates in id order: CGAL's circulators start wherever its internal
  // structure happens to, which must not steer the chain.
  if (edge) {
    p.move = kAlterEdge;
    std::vector<std::pair<uint32_t, Delaunay::Edge>> edges;
    auto e = dt().incident_edges(v), done = e;
    do {
      if (dt().is_infinite(e)) continue;
      const VertexHandle a = e->first->vertex(Delaunay::ccw(e->second));
      const VertexHandle b = e->first->vertex(Delaunay::cw(e->second));
      edges.push_back({(a == v ? b : a)->info().id, *e});
    } while (++e != done);
    std::sort(edges.begin(), edges.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    const auto& [f, i] = edges[rng.UniformInt(uint64_t(edges.size()))].second;
    const double before = EdgePatch(f, i).energy;
    VertexHandle a = f->vertex(Delaunay::ccw(i)), b = f->vertex(Delaunay::cw(i));
    const uint64_t k = EdgeKey(a->info().id, b->info().id);
    if (!edge_marks_.erase(k)) edge_marks_.insert(k);
    const double after = EdgePatch(f, i).energy;
    energy_ += after - before;
    p.delta_energy = after - before;
    undo_.move = kAlterEdge;
    undo_.edge = k;
    return p;
  }
  p.move = kAlterFace;
  std::vector<std::pair<FaceKey, FaceHandle>> faces;
  for (FaceHandle g : set_.IncidentFaces(v)) faces.push_back({KeyOf(g), g});
  std::sort(faces.begin(), faces.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  FaceHandle f = faces[rng.UniformInt(uint64_t(faces.size()))].second;
  const double before = PatchOf({f}, {}).energy;
  const FaceKey k = KeyOf(f);
  if (!face_marks_.erase(k)) face_marks_.insert(k);
  const double after = PatchOf({f}, {}).energy;
  energy_ += after - before;
  p.delta_energy = after - before;
  undo_.move = kAlterFace;
  undo_.face = k;
  return p;
}

void DelaunayProcess::Reject() {
  for (uint64_t k : undo_.created_edges) edge_marks_.erase(k);
  for (const FaceKey& k : undo_.created_faces) face_marks_.erase(k);
  switch (undo_.move) {
    case kBirth:
      set_.UndoInsert(undo_.vertex);
      break;
    case kDeath:
      set_.PutBack(undo_.removed);
      break;
    case kRelocate:
      set_.MoveBack(undo_.vertex, undo_.from);
      break;
    case kAlterEdge:
      if (!edge_marks_.erase(undo_.edge)) edge_marks_.insert(undo_.edge);
      break;
    case kAlterFace:
      if (!face_marks_.erase(undo_.face)) face_marks_.insert(undo_.face);
      break;
    case kNone:
      break;
  }
  for (uint64_t k : undo_.erased_edges) edge_marks_.insert(k);
  for (const FaceKey& k : undo_.erased_faces) face_marks_.insert(k);
  energy_ = undo_.energy;
  undo_ = Undo();
}


}  // namespace parsimony::models::dpp
