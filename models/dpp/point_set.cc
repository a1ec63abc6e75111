// ---------------------------------------------------------------------------
// The triangulated point set of the DPP models: births, deaths and
// relocations on the triangulation, with their undo.
// ---------------------------------------------------------------------------
#include "models/dpp/point_set.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include <glog/logging.h>

namespace parsimony::models::dpp {

void PointSet::Reset(int width, int height) {
  width_ = width;
  height_ = height;
  dt_.clear();
  points_.clear();
  const double w = width, h = height;
  const Point corners[4] = {{0, 0}, {w, 0}, {0, h}, {w, h}};
  for (uint32_t i = 0; i < 4; ++i) {
    VertexHandle v = dt_.insert(corners[i]);
    v->info().id = i;
    v->info().index = -1;
    corners_[i] = v;
  }
  next_id_ = 4;
}

VertexHandle PointSet::Insert(const Point& p) { return Insert(p, next_id_++); }

VertexHandle PointSet::Insert(const Point& p, uint32_t id) {
  VertexHandle v = dt_.insert(p);
  v->info().id = id;
  v->info().index = static_cast<int>(points_.size());
  points_.push_back(v);
  return v;
}

PointSet::Removed PointSet::Remove(VertexHandle v) {
  const int i = v->info().index;
  CHECK_GE(i, 0) << "the corners stay";
  Removed r{v->point(), v->info().id, i};
  points_[i] = points_.back();
  points_[i]->info().index = i;
  points_.pop_back();
  dt_.remove(v);
  return r;
}

VertexHandle PointSet::PutBack(const Removed& r) {
  VertexHandle v = Insert(r.position, r.id);
  const int i = r.list_index;
  std::swap(points_[i], points_.back());
  points_[i]->info().index = i;
  points_.back()->info().index = static_cast<int>(points_.size()) - 1;
  return v;
}

void PointSet::UndoInsert(VertexHandle v) {
  CHECK_EQ(v->info().index, num_points() - 1) << "only the latest insertion is undone";
  Remove(v);
  --next_id_;
}

std::vector<FaceKey> PointSet::FaceKeysAround(VertexHandle v) const {
  std::vector<FaceKey> keys;
  for (FaceHandle f : IncidentFaces(v)) keys.push_back(KeyOf(f));
  std::sort(keys.begin(), keys.end());
  return keys;
}

bool PointSet::Relocate(VertexHandle v, const Point& to, SafetyDomain domain) {
  Delaunay::Locate_type lt;
  int li;
  dt_.locate(to, lt, li);
  if (lt == Delaunay::VERTEX) return false;
  // The neighbour test counts the infinite vertex too: a point that leaves
  // or joins the hull changes the star's shape.
  auto neighbours = [&]() {
    std::vector<Delaunay::Vertex*> n;
    auto c = dt_.incident_vertices(v), done = c;
    do {
      n.push_back(&*c);
    } while (++c != done);
    std::sort(n.begin(), n.end());
    return n;
  };
  const Point from = v->point();
  std::vector<FaceKey> faces_before;
  std::vector<Delaunay::Vertex*> ring_before;
  if (domain == SafetyDomain::kSameFaces) {
    faces_before = FaceKeysAround(v);
  } else {
    ring_before = neighbours();
  }
  CHECK(dt_.move_if_no_collision(v, to) == v);
  const bool inside = domain == SafetyDomain::kSameFaces ? FaceKeysAround(v) == faces_before
                                                         : neighbours() == ring_before;
  // Moving back restores the same (unique) triangulation; what models key
  // by vertex ids never moved.
  if (!inside) dt_.move_if_no_collision(v, from);
  return inside;
}

void PointSet::MoveBack(VertexHandle v, const Point& from) {
  CHECK(dt_.move_if_no_collision(v, from) == v);
}

bool PointSet::ConflictZone(const Point& at, std::vector<FaceHandle>* faces) const {
  Delaunay::Locate_type lt;
  int li;
  dt_.locate(at, lt, li);
  if (lt == Delaunay::VERTEX) return false;
  faces->clear();
  dt_.get_conflicts(at, std::back_inserter(*faces));
  return true;
}

std::vector<VertexHandle> PointSet::Ring(VertexHandle v) const {
  std::vector<VertexHandle> ring;
  auto c = dt_.incident_vertices(v), done = c;
  do {
    if (!dt_.is_infinite(c)) ring.push_back(c);
  } while (++c != done);
  return ring;
}

std::vector<VertexHandle> PointSet::Star(VertexHandle v) const {
  std::vector<VertexHandle> star = Ring(v);
  star.push_back(v);
  return star;
}

std::vector<FaceHandle> PointSet::IncidentFaces(VertexHandle v) const {
  std::vector<FaceHandle> faces;
  auto f = dt_.incident_faces(v), done = f;
  do {
    if (!dt_.is_infinite(f)) faces.push_back(f);
  } while (++f != done);
  return faces;
}

FaceKey PointSet::KeyOf(FaceHandle f) const {
  FaceKey k{{f->vertex(0)->info().id, f->vertex(1)->info().id, f->vertex(2)->info().id}};
  std::sort(k.ids.begin(), k.ids.end());
  return k;
}

Point PointSet::InPixel(int pixel, Rng& rng) const {
  // Two statements: the order of argument evaluation is unspecified, and
  // the stream must not depend on the compiler.
  const double ux = rng.Uniform();
  const double uy = rng.Uniform();
  return Point(pixel % width_ + ux, pixel / width_ + uy);
}

bool PointSet::DrawBirth(Rng& rng, const AliasTable& births, int max_points, int* pixel,
                         Point* at) const {
  if (max_points >= 0 && num_points() >= max_points) return false;
  *pixel = births.Sample(rng);
  *at = InPixel(*pixel, rng);
  return true;
}

int PointSet::PixelOf(const Point& p) const {
  const int x = std::clamp(static_cast<int>(p.x()), 0, width_ - 1);
  const int y = std::clamp(static_cast<int>(p.y()), 0, height_ - 1);
  return y * width_ + x;
}

bool PointSet::DrawRelocation(Rng& rng, double radius, VertexHandle* v, Point* to) const {
  if (points_.empty()) return false;
  *v = DrawPoint(rng);
  const Point from = (*v)->point();
  const double r = radius * std::sqrt(rng.Uniform());
  const double t = rng.Uniform(0, 2 * M_PI);
  *to = Point(from.x() + r * std::cos(t), from.y() + r * std::sin(t));
  return to->x() > 0 && to->y() > 0 && to->x() < width_ && to->y() < height_;
}

std::vector<VertexHandle> PointSet::AllVertices() const {
  std::vector<VertexHandle> all(corners_.begin(), corners_.end());
  all.insert(all.end(), points_.begin(), points_.end());
  return all;
}

}  // namespace parsimony::models::dpp
