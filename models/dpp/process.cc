// ---------------------------------------------------------------------------
// The marked Delaunay point process (thesis 6.2): kernels and local energy.
// ---------------------------------------------------------------------------
#include "models/dpp/process.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <glog/logging.h>

namespace parsimony::models::dpp {
namespace {

Vec2 ToVec(const Point& p) { return Vec2(p.x(), p.y()); }

// Keeps a model's mark probability away from 0 and 1, where the reverse of
// a move would become impossible and the Green ratio infinite.
double SafeProbability(double p) { return std::clamp(p, 1e-3, 1 - 1e-3); }

}  // namespace

Status CheckModelImage(const cv::Mat& image, const std::string& command, int min_side) {
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument(command + " needs a non-empty 8-bit gray or color image");
  }
  if (image.cols < min_side || image.rows < min_side) {
    return InvalidArgument(command + " needs an image of at least " + std::to_string(min_side) +
                           "x" + std::to_string(min_side) + " pixels, not " +
                           std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                           "; upscale it");
  }
  return Status::Ok();
}

double Sigmoid(double x, double a, double b) { return 1.0 / (1.0 + std::exp(a * (2 * x / b - 1))); }

Status ProcessOptions::Check() const {
  std::ostringstream err;
  if (!edge_marks && !face_marks) {
    err << "ProcessOptions: at least one of edge_marks and face_marks must be set";
  } else if (!(poisson > 0)) {
    err << "ProcessOptions.poisson = " << poisson << " must be > 0";
  } else if (!(relocation_radius_px > 0)) {
    err << "ProcessOptions.relocation_radius_px = " << relocation_radius_px << " must be > 0";
  } else if (max_points < -1) {
    err << "ProcessOptions.max_points = " << max_points << " must be -1 (no cap) or >= 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

ProcessProblem::ProcessProblem(int w, int h, const std::vector<double>& birth_weights,
                               std::shared_ptr<const LocalEnergy> e, const ProcessOptions& o)
    : width(w), height(h), options(o), births(birth_weights), energy(std::move(e)) {
  CHECK_EQ(static_cast<int64_t>(birth_weights.size()), int64_t{w} * h);
  birth_density.resize(birth_weights.size());
  for (size_t i = 0; i < birth_weights.size(); ++i) {
    birth_density[i] = births.Probability(static_cast<int>(i));  // pixels have unit area
  }
}

DelaunayProcess::DelaunayProcess(std::shared_ptr<const ProcessProblem> problem)
    : problem_(std::move(problem)) {
  Rebuild(Snapshot());
}

DelaunayProcess::DelaunayProcess(const DelaunayProcess& other) : problem_(other.problem_) {
  Rebuild(other.Save());
}

DelaunayProcess& DelaunayProcess::operator=(const DelaunayProcess& other) {
  if (this != &other) {
    problem_ = other.problem_;
    Rebuild(other.Save());
  }
  return *this;
}

int DelaunayProcess::EdgeMark(VertexHandle u, VertexHandle v) const {
  return edge_marks_.count(EdgeKey(u->info().id, v->info().id)) ? 1 : 0;
}

int DelaunayProcess::FaceMark(FaceHandle f) const {
  if (dt().is_infinite(f)) return 0;
  return face_marks_.count(KeyOf(f)) ? 1 : 0;
}

void DelaunayProcess::SetEdgeMark(VertexHandle u, VertexHandle v, int mark) {
  SetEdgeMarks({{u, v}}, mark);
}

void DelaunayProcess::SetEdgeMarks(
    const std::vector<std::pair<VertexHandle, VertexHandle>>& edges, int mark) {
  for (const auto& [u, v] : edges) {
    const uint64_t k = EdgeKey(u->info().id, v->info().id);
    if (mark) {
      edge_marks_.insert(k);
    } else {
      edge_marks_.erase(k);
    }
  }
  energy_ = RecomputeEnergy();
}

void DelaunayProcess::SetFaceMark(FaceHandle f, int mark) {
  if (mark) {
    face_marks_.insert(KeyOf(f));
  } else {
    face_marks_.erase(KeyOf(f));
  }
  energy_ = RecomputeEnergy();
}

EdgeView DelaunayProcess::ViewOf(FaceHandle f, int i) const {
  EdgeView e;
  // Going from vertex ccw(i) to cw(i), face f is on the left.
  VertexHandle u = f->vertex(Delaunay::ccw(i)), v = f->vertex(Delaunay::cw(i));
  e.a = ToVec(u->point());
  e.b = ToVec(v->point());
  e.mark = EdgeMark(u, v);
  e.left_face_mark = dt().is_infinite(f) ? -1 : FaceMark(f);
  FaceHandle g = f->neighbor(i);
  e.right_face_mark = dt().is_infinite(g) ? -1 : FaceMark(g);
  return e;
}

VertexView DelaunayProcess::ViewOf(VertexHandle v) const {
  VertexView view;
  view.position = ToVec(v->point());
  view.corner = v->info().index < 0;
  // Neighbours in id order (CGAL's circulator starts wherever its history
  // left it): a term summed over them rounds the same way every time.
  std::vector<std::pair<uint32_t, VertexHandle>> ring;
  ring.reserve(12);  // a Delaunay vertex has 6 neighbours on average
  auto c = dt().incident_vertices(v), done = c;
  do {
    if (!dt().is_infinite(c)) ring.push_back({c->info().id, c});
  } while (++c != done);
  std::sort(ring.begin(), ring.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  view.neighbours.reserve(ring.size());
  view.edge_marks.reserve(ring.size());
  for (const auto& [id, n] : ring) {
    view.neighbours.push_back(ToVec(n->point()));
    view.edge_marks.push_back(EdgeMark(v, n));
  }
  return view;
}

FaceView DelaunayProcess::ViewOf(FaceHandle f) const {
  FaceView view;
  view.a = ToVec(f->vertex(0)->point());
  view.b = ToVec(f->vertex(1)->point());
  view.c = ToVec(f->vertex(2)->point());
  view.mark = FaceMark(f);
  return view;
}

DelaunayProcess::Patch DelaunayProcess::PatchOf(const std::vector<FaceHandle>& faces,
                                                const std::vector<VertexHandle>& vertices) const {
  const LocalEnergy& u = *problem_->energy;
  Patch p;
  for (FaceHandle f : faces) {
    if (dt().is_infinite(f)) continue;
    p.faces.push_back({KeyOf(f), f});
    for (int i = 0; i < 3; ++i) {
      const uint64_t k =
          EdgeKey(f->vertex(Delaunay::ccw(i))->info().id,
                  f->vertex(Delaunay::cw(i))->info().id);
      p.edges.push_back({k, {f, i}});
    }
  }
  std::sort(p.faces.begin(), p.faces.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  p.faces.erase(std::unique(p.faces.begin(), p.faces.end(),
                            [](const auto& x, const auto& y) { return x.first == y.first; }),
                p.faces.end());
  std::sort(p.edges.begin(), p.edges.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  p.edges.erase(std::unique(p.edges.begin(), p.edges.end(),
                            [](const auto& x, const auto& y) { return x.first == y.first; }),
                p.edges.end());
  for (const auto& [key, f] : p.faces) p.energy += u.Face(ViewOf(f));
  for (const auto& [key, fi] : p.edges) p.energy += u.Edge(ViewOf(fi.first, fi.second));
  // In id order: the sum's rounding must not depend on memory addresses.
  std::vector<std::pair<uint32_t, VertexHandle>> vs;
  for (VertexHandle v : vertices) {
    if (!dt().is_infinite(v)) vs.push_back({v->info().id, v});
  }
  std::sort(vs.begin(), vs.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  vs.erase(std::unique(vs.begin(), vs.end(),
                       [](const auto& x, const auto& y) { return x.first == y.first; }),
           vs.end());
  for (const auto& [id, v] : vs) p.energy += u.Vertex(ViewOf(v));
  return p;
}

DelaunayProcess::Patch DelaunayProcess::EdgePatch(FaceHandle f, int i) const {
  const LocalEnergy& u = *problem_->energy;
  Patch p;
  VertexHandle a = f->vertex(Delaunay::ccw(i)), b = f->vertex(Delaunay::cw(i));
  p.energy = u.Edge(ViewOf(f, i)) + u.Vertex(ViewOf(a)) + u.Vertex(ViewOf(b));
  return p;
}

std::vector<std::pair<FaceHandle, int>> DelaunayProcess::InteriorEdges(
    const std::vector<FaceHandle>& faces) const {
  std::vector<FaceHandle> sorted = faces;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::pair<uint64_t, std::pair<FaceHandle, int>>> edges;
  for (FaceHandle f : faces) {
    for (int i = 0; i < 3; ++i) {
      FaceHandle g = f->neighbor(i);
      // Each shared edge once: from the face with the smaller key.
      if (!std::binary_search(sorted.begin(), sorted.end(), g) || !(KeyOf(f) < KeyOf(g))) continue;
      edges.push_back({EdgeKey(f->vertex(Delaunay::ccw(i))->info().id,
                               f->vertex(Delaunay::cw(i))->info().id),
                       {f, i}});
    }
  }
  // A deterministic order (handles are addresses): by key.
  std::sort(edges.begin(), edges.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::pair<FaceHandle, int>> out;
  for (const auto& e : edges) out.push_back(e.second);
  return out;
}

std::vector<FaceKey> DelaunayProcess::FaceKeysAround(
    const std::vector<VertexHandle>& vertices) const {
  std::vector<FaceKey> keys;
  for (VertexHandle u : vertices) {
    for (FaceHandle f : set_.IncidentFaces(u)) keys.push_back(KeyOf(f));
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

std::vector<FaceHandle> DelaunayProcess::HoleFaces(const std::vector<VertexHandle>& ring,
                                                   const std::vector<FaceKey>& before) const {
  // (CGAL's remove_and_give_new_faces is not public.) The faces that fill
  // the hole are the faces around the ring that did not exist before: no
  // two triangles share their three vertices, and the old star's faces all
  // held the removed vertex. Exact, with no geometric test.
  std::vector<std::pair<FaceKey, FaceHandle>> hole;
  for (VertexHandle u : ring) {
    for (FaceHandle f : set_.IncidentFaces(u)) {
      const FaceKey k = KeyOf(f);
      if (!std::binary_search(before.begin(), before.end(), k)) hole.push_back({k, f});
    }
  }
  std::sort(hole.begin(), hole.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  hole.erase(std::unique(hole.begin(), hole.end(),
                         [](const auto& x, const auto& y) { return x.first == y.first; }),
             hole.end());
  std::vector<FaceHandle> faces;
  for (const auto& [k, f] : hole) faces.push_back(f);
  return faces;
}

namespace {

double LogQ(int mark, double p) { return mark ? std::log(p) : std::log1p(-p); }

}  // namespace

double DelaunayProcess::EraseMarks(const std::vector<std::pair<FaceHandle, int>>& edges,
                                   const std::vector<FaceHandle>& faces) {
  const LocalEnergy& u = *problem_->energy;
  const ProcessOptions& o = problem_->options;
  double log_q = 0;
  if (o.edge_marks) {
    for (const auto& [f, i] : edges) {
      VertexHandle a = f->vertex(Delaunay::ccw(i)), b = f->vertex(Delaunay::cw(i));
      const uint64_t k = EdgeKey(a->info().id, b->info().id);
      const int mark = edge_marks_.count(k) ? 1 : 0;
      log_q += LogQ(mark, SafeProbability(u.EdgeMarkProbability(ToVec(a->point()),
                                                                ToVec(b->point()))));
      if (mark) {
        edge_marks_.erase(k);
        undo_.erased_edges.push_back(k);
      }
    }
  }
  if (o.face_marks) {
    for (FaceHandle f : faces) {
      const FaceKey k = KeyOf(f);
      const int mark = face_marks_.count(k) ? 1 : 0;
      log_q += LogQ(mark, SafeProbability(u.FaceMarkProbability(ViewOf(f))));
      if (mark) {
        face_marks_.erase(k);
        undo_.erased_faces.push_back(k);
      }
    }
  }
  return log_q;
}

double DelaunayProcess::DrawMarks(const std::vector<std::pair<FaceHandle, int>>& edges,
                                  const std::vector<FaceHandle>& faces, Rng& rng) {
  const LocalEnergy& u = *problem_->energy;
  const ProcessOptions& o = problem_->options;
  double log_q = 0;
  if (o.edge_marks) {
    for (const auto& [f, i] : edges) {
      VertexHandle a = f->vertex(Delaunay::ccw(i)), b = f->vertex(Delaunay::cw(i));
      const double p =
          SafeProbability(u.EdgeMarkProbability(ToVec(a->point()), ToVec(b->point())));
      const int mark = rng.Uniform() < p ? 1 : 0;
      log_q += LogQ(mark, p);
      if (mark) {
        const uint64_t k = EdgeKey(a->info().id, b->info().id);
        edge_marks_.insert(k);
        undo_.created_edges.push_back(k);
      }
    }
  }
  if (o.face_marks) {
    // Faces in key order: handles are addresses, not a reproducible order.
    std::vector<std::pair<FaceKey, FaceHandle>> sorted;
    for (FaceHandle f : faces) sorted.push_back({KeyOf(f), f});
    std::sort(sorted.begin(), sorted.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [k, f] : sorted) {
      const double p = SafeProbability(u.FaceMarkProbability(ViewOf(f)));
      const int mark = rng.Uniform() < p ? 1 : 0;
      log_q += LogQ(mark, p);
      if (mark) {
        face_marks_.insert(k);
        undo_.created_faces.push_back(k);
      }
    }
  }
  return log_q;
}

void DelaunayProcess::Rebuild(const Snapshot& s) {
  set_.Reset(problem_->width, problem_->height);
  for (size_t i = 0; i < s.points.size(); ++i) {
    set_.Insert(Point(s.points[i].x(), s.points[i].y()), s.ids[i]);
  }
  set_.set_next_id(s.next_id);
  edge_marks_ = std::unordered_set<uint64_t>(s.edges.begin(), s.edges.end());
  face_marks_.clear();
  for (const auto& ids : s.faces) face_marks_.insert(FaceKey{ids});
  energy_ = RecomputeEnergy();
  undo_ = Undo();
}

DelaunayProcess::Snapshot DelaunayProcess::Save() const {
  Snapshot s;
  for (VertexHandle v : set_.points()) {
    s.points.push_back(ToVec(v->point()));
    s.ids.push_back(v->info().id);
  }
  s.edges.assign(edge_marks_.begin(), edge_marks_.end());
  std::sort(s.edges.begin(), s.edges.end());
  for (const FaceKey& k : face_marks_) s.faces.push_back(k.ids);
  std::sort(s.faces.begin(), s.faces.end());
  s.next_id = set_.next_id();
  return s;
}

double DelaunayProcess::RecomputeEnergy() const {
  const LocalEnergy& u = *problem_->energy;
  double e = 0;
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) e += u.Face(ViewOf(f));
  for (auto it = dt().finite_edges_begin(); it != dt().finite_edges_end(); ++it) {
    e += u.Edge(ViewOf(it->first, it->second));
  }
  for (auto v = dt().finite_vertices_begin(); v != dt().finite_vertices_end(); ++v) {
    e += u.Vertex(ViewOf(v));
  }
  return e;
}

double DelaunayProcess::BirthLogDensity(const Vec2& p) const {
  return std::log(problem_->birth_density[set_.PixelOf(Point(p.x(), p.y()))]);
}

double DelaunayProcess::BirthLogRatio(int points_after, const Vec2& at) const {
  const double area = double(problem_->width) * problem_->height;
  return std::log(problem_->options.poisson) - std::log(double(points_after)) - std::log(area) -
         BirthLogDensity(at);
}

Status AnnealOptions::Check() const {
  std::ostringstream err;
  if (proposals < 1000) {
    err << "AnnealOptions.proposals = " << proposals << " must be >= 1000";
  } else if (!(final_temperature > 0 && final_temperature < initial_temperature)) {
    err << "AnnealOptions.final_temperature = " << final_temperature
        << " must be in (0, initial_temperature = " << initial_temperature << ")";
  } else if (num_chains < 1) {
    err << "AnnealOptions.num_chains = " << num_chains << " must be >= 1";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

TemperingOptions AnnealTempering(const AnnealOptions& options, double hottest_ratio) {
  TemperingOptions pt;
  pt.num_replicas = options.num_chains;
  pt.min_temperature = options.initial_temperature;
  pt.max_temperature = options.initial_temperature * (options.num_chains > 1 ? hottest_ratio : 1.0);
  pt.adapt_ladder = options.num_chains > 1;
  pt.target_swap_acceptance = 0.5;
  const int64_t per_replica = std::max<int64_t>(1, options.proposals / options.num_chains);
  pt.cooling.rate = GeometricRateForSteps(options.initial_temperature,
                                          options.final_temperature, per_replica);
  pt.cooling.final_temperature = options.final_temperature * 0.999;  // the budget ends it
  pt.stop.max_proposals = options.proposals;
  pt.proposals_per_round = 1000;
  pt.seed = options.seed;
  pt.image_id = options.image_id;
  return pt;
}

DelaunayProcess::Snapshot Anneal(std::shared_ptr<const ProcessProblem> problem,
                                 const AnnealOptions& options, ParallelExecutor& executor,
                                 const TemperingCallback& callback, RunSummary* summary) {
  std::vector<DelaunayProcess> replicas(options.num_chains, DelaunayProcess(problem));
  auto run = RunTempering(replicas, AnnealTempering(options, 4.0), executor, callback);
  if (summary) *summary = run.summary;
  return run.best_state;
}

}  // namespace parsimony::models::dpp
