// ---------------------------------------------------------------------------
// Image compression by Delaunay point process (thesis 6.3.4, eq. 6.16-6.17).
// ---------------------------------------------------------------------------
#include "models/dpp/compression.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <unordered_map>

#include <Eigen/Sparse>
#include <sstream>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "models/dpp/process.h"

namespace parsimony::models::dpp {
namespace {

constexpr double kLogTwoPi = 1.8378770664093453;

// Barycentric coordinates as affine functions: λ_k(x, y) = a[k] + b[k] x + c[k] y.
struct Affine {
  double a[3], b[3], c[3];
  bool valid = false;
};

Affine Barycentric(const Point& p0, const Point& p1, const Point& p2) {
  Affine f;
  const double x0 = p0.x(), y0 = p0.y(), x1 = p1.x(), y1 = p1.y(), x2 = p2.x(), y2 = p2.y();
  const double d = x0 * (y1 - y2) + x1 * (y2 - y0) + x2 * (y0 - y1);
  if (std::fabs(d) < 1e-12) return f;
  f.a[0] = (x1 * y2 - x2 * y1) / d;
  f.b[0] = (y1 - y2) / d;
  f.c[0] = (x2 - x1) / d;
  f.a[1] = (x2 * y0 - x0 * y2) / d;
  f.b[1] = (y2 - y0) / d;
  f.c[1] = (x0 - x2) / d;
  f.a[2] = (x0 * y1 - x1 * y0) / d;
  f.b[2] = (y0 - y1) / d;
  f.c[2] = (x1 - x0) / d;
  f.valid = true;
  return f;
}

// Σ λ_k λ_l over the pixels with sums `s`.
double Cross(const Affine& f, const PixelSums& s, int k, int l) {
  return f.a[k] * f.a[l] * s.count + (f.a[k] * f.b[l] + f.a[l] * f.b[k]) * s.sum_px +
         (f.a[k] * f.c[l] + f.a[l] * f.c[k]) * s.sum_py + f.b[k] * f.b[l] * s.sum_pxx +
         (f.b[k] * f.c[l] + f.b[l] * f.c[k]) * s.sum_pxy + f.c[k] * f.c[l] * s.sum_pyy;
}

// Σ λ_k I_ch.
double Data(const Affine& f, const PixelSums& s, int k, int ch) {
  return f.a[k] * s.sum[ch] + f.b[k] * s.sum_x[ch] + f.c[k] * s.sum_y[ch];
}

}  // namespace

Status CompressionOptions::Check() const {
  std::ostringstream err;
  if (!(alpha > 0 && alpha < 1)) {
    err << "CompressionOptions.alpha = " << alpha << " must be in (0, 1)";
  } else if (!(poisson > 0)) {
    err << "CompressionOptions.poisson = " << poisson << " must be > 0";
  } else if (!(relocation_radius_px > 0)) {
    err << "CompressionOptions.relocation_radius_px = " << relocation_radius_px << " must be > 0";
  } else if (max_points < -1) {
    err << "CompressionOptions.max_points = " << max_points << " must be -1 (no cap) or >= 0";
  } else if (!(color_sigma > 0)) {
    err << "CompressionOptions.color_sigma = " << color_sigma << " must be > 0";
  } else if (!(position_step_px >= 0 && position_step_px <= 1)) {
    err << "CompressionOptions.position_step_px = " << position_step_px << " must be in [0, 1]";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

namespace {

cv::Mat UnitImage(const cv::Mat& image) {
  cv::Mat f;
  image.convertTo(f, CV_32F, image.depth() == CV_8U ? 1.0 / 255 : 1.0);
  return f;
}

std::vector<double> GradientWeights(const cv::Mat& unit) {
  cv::Mat gray;
  if (unit.channels() == 3) {
    cv::cvtColor(unit, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = unit;
  }
  cv::Mat gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  // A floor keeps every pixel reachable (the kernel must be able to propose
  // any configuration): 10 % of the mean weight.
  const double floor = 0.1 * cv::mean(mag)[0] + 1e-6;
  std::vector<double> w;
  w.reserve(mag.total());
  for (int y = 0; y < mag.rows; ++y) {
    const float* row = mag.ptr<float>(y);
    for (int x = 0; x < mag.cols; ++x) w.push_back(row[x] + floor);
  }
  return w;
}

}  // namespace

CompressionProblem::CompressionProblem(const cv::Mat& image, const CompressionOptions& o)
    : options(o),
      width(image.cols),
      height(image.rows),
      channels(image.channels()),
      unit(UnitImage(image)),
      stats(unit) {
  const std::vector<double> w = GradientWeights(unit);
  births = AliasTable(w);
  pixel_probability.resize(w.size());
  for (size_t i = 0; i < w.size(); ++i) pixel_probability[i] = births.Probability(static_cast<int>(i));
}

CompressionModel::CompressionModel(std::shared_ptr<const CompressionProblem> problem)
    : problem_(std::move(problem)) {
  Snapshot s;
  const double w = problem_->width, h = problem_->height;
  s.points = {{0, 0}, {w, 0}, {0, h}, {w, h}};
  s.colors.assign(4, {0.5, 0.5, 0.5});
  Rebuild(s);
  // Corner colors at their optimum (a few sweeps: they depend on each other).
  for (int sweep = 0; sweep < 4; ++sweep) {
    for (auto v = dt_.finite_vertices_begin(); v != dt_.finite_vertices_end(); ++v) {
      v->info().color = OptimalColor(v);
    }
    Rebuild(Save());
  }
}

CompressionModel::CompressionModel(const CompressionModel& other) : problem_(other.problem_) {
  Rebuild(other.Save());
}

CompressionModel& CompressionModel::operator=(const CompressionModel& other) {
  if (this != &other) {
    problem_ = other.problem_;
    Rebuild(other.Save());
  }
  return *this;
}

namespace {

// Σ over the pixels of triangle p with vertex colours c of the squared
// error, from the image's moments.
double TriangleError(const ImageStats& stats, int channels, const std::array<Point, 3>& p,
                     const std::array<const std::array<double, 3>*, 3>& c) {
  const Affine bary = Barycentric(p[0], p[1], p[2]);
  if (!bary.valid) return 0;
  const PixelSums s = stats.Triangle(Vec2(p[0].x(), p[0].y()), Vec2(p[1].x(), p[1].y()),
                                     Vec2(p[2].x(), p[2].y()));
  if (s.count == 0) return 0;
  double cross[3][3];
  for (int k = 0; k < 3; ++k) {
    for (int l = k; l < 3; ++l) cross[k][l] = cross[l][k] = Cross(bary, s, k, l);
  }
  double e = 0;
  for (int ch = 0; ch < channels; ++ch) {
    double v = s.sum_sq[ch];
    for (int k = 0; k < 3; ++k) {
      const double ck = (*c[k])[ch];
      v -= 2 * ck * Data(bary, s, k, ch);
      for (int l = 0; l < 3; ++l) v += ck * (*c[l])[ch] * cross[k][l];
    }
    e += v;
  }
  return std::max(0.0, e);
}

// Even-odd rule; `polygon` closed implicitly.
bool PointInPolygon(const std::vector<Vec2>& polygon, const Vec2& p) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

}  // namespace

double CompressionModel::FaceError(FaceHandle f) const {
  if (dt_.is_infinite(f)) return 0;
  return TriangleError(problem_->stats, problem_->channels,
                       {f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point()},
                       {&f->vertex(0)->info().color, &f->vertex(1)->info().color,
                        &f->vertex(2)->info().color});
}

double CompressionModel::EnergyOf(double fidelity_sum, int points) const {
  const CompressionOptions& o = problem_->options;
  const double pixels = static_cast<double>(problem_->width) * problem_->height;
  return (1 - o.alpha) * fidelity_sum / pixels + o.alpha * points / o.poisson;
}

double CompressionModel::PatchError(const std::vector<VertexHandle>& patch, bool recompute) {
  // Every face touching the patch, once. CGAL reuses face objects when it
  // re-triangulates (a split face keeps its info), so cached energies in
  // the changed region cannot be trusted after a change: the caller sums
  // the patch before (cached) and after (recomputed); faces of the patch
  // outside the changed region count the same on both sides and cancel.
  std::set<FaceHandle> faces;
  for (VertexHandle u : patch) {
    if (dt_.is_infinite(u)) continue;
    auto f = dt_.incident_faces(u), done = f;
    do {
      if (!dt_.is_infinite(f)) faces.insert(f);
    } while (++f != done);
  }
  double sum = 0;
  for (FaceHandle f : faces) {
    if (recompute) f->info().energy = FaceError(f);
    sum += f->info().energy;
  }
  return sum;
}

std::vector<VertexHandle> CompressionModel::Ring(VertexHandle v) const {
  std::vector<VertexHandle> ring;
  auto c = dt_.incident_vertices(v), done = c;
  do {
    if (!dt_.is_infinite(c)) ring.push_back(c);
  } while (++c != done);
  return ring;
}

std::vector<VertexHandle> CompressionModel::Star(VertexHandle v) const {
  std::vector<VertexHandle> star = Ring(v);
  star.push_back(v);
  return star;
}

std::array<double, 3> CompressionModel::OptimalColor(VertexHandle v) const {
  double a = 0;
  std::array<double, 3> b{};
  auto f = dt_.incident_faces(v), done = f;
  do {
    if (dt_.is_infinite(f)) continue;
    const int kv = f->index(v);
    const Point& p0 = f->vertex(0)->point();
    const Point& p1 = f->vertex(1)->point();
    const Point& p2 = f->vertex(2)->point();
    const Affine bary = Barycentric(p0, p1, p2);
    if (!bary.valid) continue;
    const PixelSums s = problem_->stats.Triangle(Vec2(p0.x(), p0.y()), Vec2(p1.x(), p1.y()),
                                                 Vec2(p2.x(), p2.y()));
    if (s.count == 0) continue;
    a += Cross(bary, s, kv, kv);
    for (int ch = 0; ch < problem_->channels; ++ch) {
      double bc = Data(bary, s, kv, ch);
      for (int l = 0; l < 3; ++l) {
        if (l != kv) bc -= f->vertex(l)->info().color[ch] * Cross(bary, s, kv, l);
      }
      b[ch] += bc;
    }
  } while (++f != done);
  // Never v's own color: proposals drawn around this mean are independence
  // proposals only if the mean does not depend on it. A star that holds no
  // pixel centre takes the middle gray.
  std::array<double, 3> c = {0.5, 0.5, 0.5};
  if (a > 1e-9) {
    for (int ch = 0; ch < problem_->channels; ++ch) c[ch] = std::clamp(b[ch] / a, 0.0, 1.0);
  }
  return c;
}

double CompressionModel::ColorLogDensity(const std::array<double, 3>& c,
                                         const std::array<double, 3>& mean) const {
  const double s = problem_->options.color_sigma;
  double l = 0;
  for (int ch = 0; ch < problem_->channels; ++ch) {
    const double z = (c[ch] - mean[ch]) / s;
    l += -0.5 * z * z - std::log(s) - 0.5 * kLogTwoPi;
  }
  return l;
}

std::array<double, 3> CompressionModel::DrawColor(const std::array<double, 3>& mean,
                                                  Rng& rng) const {
  std::array<double, 3> c{};
  for (int ch = 0; ch < problem_->channels; ++ch) {
    c[ch] = rng.Normal(mean[ch], problem_->options.color_sigma);
  }
  return c;
}

VertexHandle CompressionModel::Insert(const Point& p, const std::array<double, 3>& color) {
  VertexHandle v = dt_.insert(p);
  v->info().color = color;
  v->info().index = static_cast<int>(points_.size());
  points_.push_back(v);
  return v;
}

void CompressionModel::Remove(VertexHandle v) {
  const int i = v->info().index;
  CHECK_GE(i, 0);
  points_[i] = points_.back();
  points_[i]->info().index = i;
  points_.pop_back();
  dt_.remove(v);
}

void CompressionModel::Rebuild(const Snapshot& s) {
  dt_.clear();
  points_.clear();
  for (size_t i = 0; i < s.points.size(); ++i) {
    const Point p(s.points[i][0], s.points[i][1]);
    if (i < 4) {
      VertexHandle v = dt_.insert(p);
      v->info().color = s.colors[i];
      v->info().index = -1;
    } else {
      Insert(p, s.colors[i]);
    }
  }
  fidelity_sum_ = 0;
  for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f) {
    f->info().energy = FaceError(f);
    fidelity_sum_ += f->info().energy;
  }
  energy_ = EnergyOf(fidelity_sum_, num_points());
}

CompressionModel::Snapshot CompressionModel::Save() const {
  Snapshot s;
  // Corners first (index -1), then the points in list order.
  for (auto v = dt_.finite_vertices_begin(); v != dt_.finite_vertices_end(); ++v) {
    if (v->info().index < 0) {
      s.points.push_back({v->point().x(), v->point().y()});
      s.colors.push_back(v->info().color);
    }
  }
  for (const VertexHandle& v : points_) {
    s.points.push_back({v->point().x(), v->point().y()});
    s.colors.push_back(v->info().color);
  }
  return s;
}

void CompressionModel::Restore(const Snapshot& snapshot) { Rebuild(snapshot); }

double CompressionModel::RecomputeEnergy() const {
  double sum = 0;
  for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f) sum += FaceError(f);
  return EnergyOf(sum, num_points());
}

double CompressionModel::Mse() const {
  return fidelity_sum_ /
         (static_cast<double>(problem_->width) * problem_->height * problem_->channels);
}

Proposal CompressionModel::Propose(Rng& rng) {
  undo_ = Undo();
  undo_.energy = energy_;
  undo_.fidelity = fidelity_sum_;
  const int kernel = static_cast<int>(rng.UniformInt(uint64_t{3}));
  if (kernel == 0) return rng.Uniform() < 0.5 ? ProposeBirth(rng) : ProposeDeath(rng);
  if (kernel == 1) return ProposeRelocation(rng);
  return ProposeColor(rng);
}

Proposal CompressionModel::ProposeBirth(Rng& rng) {
  Proposal p;
  p.move = kBirth;
  const int cap = problem_->options.max_points;
  if (cap >= 0 && num_points() >= cap) {
    p.feasible = false;
    return p;
  }
  const int pixel = problem_->births.Sample(rng);
  const int w = problem_->width;
  // Two statements: the order of argument evaluation is unspecified, and
  // the stream must not depend on the compiler.
  const double ux = rng.Uniform();
  const double uy = rng.Uniform();
  const Point at(pixel % w + ux, pixel / w + uy);
  Delaunay::Locate_type lt;
  int li;
  dt_.locate(at, lt, li);
  if (lt == Delaunay::VERTEX) {
    p.feasible = false;
    return p;
  }
  std::vector<FaceHandle> conflicts;
  dt_.get_conflicts(at, std::back_inserter(conflicts));
  std::vector<VertexHandle> patch;
  for (FaceHandle f : conflicts) {
    for (int k = 0; k < 3; ++k) patch.push_back(f->vertex(k));
  }
  const double before = PatchError(patch, false);
  const int n = num_points();
  VertexHandle v = Insert(at, {0.5, 0.5, 0.5});
  const std::array<double, 3> mean = OptimalColor(v);
  v->info().color = DrawColor(mean, rng);
  patch.push_back(v);
  const double after = PatchError(patch, true);
  fidelity_sum_ += after - before;
  energy_ = EnergyOf(fidelity_sum_, num_points());
  p.delta_energy = energy_ - undo_.energy;
  // Reverse (death of this point): 1/(n + 1); forward: pixel probability
  // (density per px² over the pixel) times the color's density.
  p.log_proposal_ratio = -std::log(double(n + 1)) - std::log(problem_->pixel_probability[pixel]) -
                         ColorLogDensity(v->info().color, mean);
  undo_.move = kBirth;
  undo_.vertex = v;
  return p;
}

Proposal CompressionModel::ProposeDeath(Rng& rng) {
  Proposal p;
  p.move = kDeath;
  const int n = num_points();
  if (n == 0) {
    p.feasible = false;
    return p;
  }
  VertexHandle v = points_[rng.UniformInt(uint64_t(n))];
  const Point at = v->point();
  const std::array<double, 3> color = v->info().color;
  const std::array<double, 3> mean = OptimalColor(v);  // what a birth here would draw around
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch, false);
  patch.pop_back();
  Remove(v);
  const double after = PatchError(patch, true);
  fidelity_sum_ += after - before;
  energy_ = EnergyOf(fidelity_sum_, num_points());
  p.delta_energy = energy_ - undo_.energy;
  const int w = problem_->width;
  const int px = std::clamp(static_cast<int>(at.x()), 0, w - 1);
  const int py = std::clamp(static_cast<int>(at.y()), 0, problem_->height - 1);
  p.log_proposal_ratio = std::log(problem_->pixel_probability[py * w + px]) +
                         ColorLogDensity(color, mean) + std::log(double(n));
  undo_.move = kDeath;
  undo_.position = at;
  undo_.color = color;
  return p;
}

Proposal CompressionModel::ProposeRelocation(Rng& rng) {
  Proposal p;
  p.move = kRelocate;
  const int n = num_points();
  if (n == 0) {
    p.feasible = false;
    return p;
  }
  VertexHandle v = points_[rng.UniformInt(uint64_t(n))];
  const Point from = v->point();
  // Uniform in a disc: symmetric.
  const double r = problem_->options.relocation_radius_px * std::sqrt(rng.Uniform());
  const double t = rng.Uniform(0, 2 * M_PI);
  const Point to(from.x() + r * std::cos(t), from.y() + r * std::sin(t));
  if (to.x() <= 0 || to.y() <= 0 || to.x() >= problem_->width || to.y() >= problem_->height) {
    p.feasible = false;
    return p;
  }
  std::set<VertexHandle> ring;
  auto c = dt_.incident_vertices(v), done = c;
  do {
    ring.insert(c);
  } while (++c != done);
  // The safety domain, loosely: the move is kept if the vertex keeps the
  // same neighbours. An edge between two of them may still flip; that is
  // harmless here (a point's move is symmetric whatever the triangulation
  // does, and the patch's faces, summed before and after, include both
  // faces of such an edge), unlike in DelaunayProcess, whose edge marks
  // would need drawing for the new edge.
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch, false);
  Delaunay::Locate_type lt;
  int li;
  dt_.locate(to, lt, li);
  if (lt == Delaunay::VERTEX) {
    p.feasible = false;
    return p;
  }
  VertexHandle moved = dt_.move_if_no_collision(v, to);
  CHECK(moved == v);
  std::set<VertexHandle> after;
  auto c2 = dt_.incident_vertices(v), done2 = c2;
  do {
    after.insert(c2);
  } while (++c2 != done2);
  if (after != ring) {
    dt_.move_if_no_collision(v, from);
    // The same triangulation again, but flips may have recreated faces
    // around every vertex v touched on the way: recompute those.
    std::vector<VertexHandle> touched(after.begin(), after.end());
    touched.insert(touched.end(), patch.begin(), patch.end());
    PatchError(touched, true);
    fidelity_sum_ = undo_.fidelity;
    energy_ = undo_.energy;
    p.feasible = false;
    return p;
  }
  const double added = PatchError(patch, true);
  fidelity_sum_ += added - before;
  energy_ = EnergyOf(fidelity_sum_, num_points());
  p.delta_energy = energy_ - undo_.energy;
  undo_.move = kRelocate;
  undo_.vertex = v;
  undo_.position = from;
  return p;
}

Proposal CompressionModel::ProposeColor(Rng& rng) {
  Proposal p;
  p.move = kColor;
  // Any vertex, corners included: their colors matter too.
  const int n = num_points();
  const int pick = static_cast<int>(rng.UniformInt(uint64_t(n + 4)));
  VertexHandle v;
  if (pick < n) {
    v = points_[pick];
  } else {
    int corner = pick - n;
    for (auto it = dt_.finite_vertices_begin(); it != dt_.finite_vertices_end(); ++it) {
      if (it->info().index < 0 && corner-- == 0) {
        v = it;
        break;
      }
    }
  }
  const std::array<double, 3> mean = OptimalColor(v);  // independent of v's own color
  const std::array<double, 3> old = v->info().color;
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch, false);
  v->info().color = DrawColor(mean, rng);
  const double after = PatchError(patch, true);
  fidelity_sum_ += after - before;
  energy_ = EnergyOf(fidelity_sum_, num_points());
  p.delta_energy = energy_ - undo_.energy;
  p.log_proposal_ratio = ColorLogDensity(old, mean) - ColorLogDensity(v->info().color, mean);
  undo_.move = kColor;
  undo_.vertex = v;
  undo_.color = old;
  return p;
}

void CompressionModel::Accept() {}

void CompressionModel::Reject() {
  switch (undo_.move) {
    case kBirth: {
      std::vector<VertexHandle> patch = Ring(undo_.vertex);
      Remove(undo_.vertex);
      PatchError(patch, true);
      break;
    }
    case kDeath: {
      VertexHandle v = Insert(undo_.position, undo_.color);
      std::vector<VertexHandle> patch = Star(v);
      PatchError(patch, true);
      break;
    }
    case kRelocate:
      dt_.move_if_no_collision(undo_.vertex, undo_.position);
      PatchError(Star(undo_.vertex), true);
      break;
    case kColor:
      undo_.vertex->info().color = undo_.color;
      PatchError(Star(undo_.vertex), true);
      break;
  }
  fidelity_sum_ = undo_.fidelity;
  energy_ = undo_.energy;
}

// ---------------------------------------------------------------------------
// Deterministic steps around the chain: the joint colour refit, greedy
// insertion at the largest errors and greedy removal of the cheapest points.
// They place and size a configuration (for a point or byte target); the
// annealing explores from there.
// ---------------------------------------------------------------------------

std::vector<VertexHandle> CompressionModel::AllVertices() const {
  std::vector<VertexHandle> all;
  for (auto v = dt_.finite_vertices_begin(); v != dt_.finite_vertices_end(); ++v) {
    if (v->info().index < 0) all.push_back(v);
  }
  all.insert(all.end(), points_.begin(), points_.end());
  return all;
}

void CompressionModel::RefitColors() {
  const std::vector<VertexHandle> all = AllVertices();
  const int n = static_cast<int>(all.size());
  const int channels = problem_->channels;
  std::unordered_map<const void*, int> id;
  for (int i = 0; i < n; ++i) id[&*all[i]] = i;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, channels);
  for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f) {
    const Point &p0 = f->vertex(0)->point(), &p1 = f->vertex(1)->point(),
                &p2 = f->vertex(2)->point();
    const Affine bary = Barycentric(p0, p1, p2);
    if (!bary.valid) continue;
    const PixelSums s = problem_->stats.Triangle(Vec2(p0.x(), p0.y()), Vec2(p1.x(), p1.y()),
                                                 Vec2(p2.x(), p2.y()));
    if (s.count == 0) continue;
    int ids[3];
    for (int k = 0; k < 3; ++k) ids[k] = id.at(&*f->vertex(k));
    for (int k = 0; k < 3; ++k) {
      for (int l = 0; l < 3; ++l) triplets.emplace_back(ids[k], ids[l], Cross(bary, s, k, l));
      for (int ch = 0; ch < channels; ++ch) b(ids[k], ch) += Data(bary, s, k, ch);
    }
  }
  Eigen::SparseMatrix<double> a(n, n);
  a.setFromTriplets(triplets.begin(), triplets.end());
  // A vertex whose star holds no pixel centre has an empty row: it keeps its
  // colour. A faint pull toward the current colours keeps the system
  // definite when a few vertices are nearly uncovered.
  double mean_diagonal = 0;
  for (int i = 0; i < n; ++i) mean_diagonal += a.coeff(i, i);
  mean_diagonal = std::max(mean_diagonal / std::max(1, n), 1e-12);
  for (int i = 0; i < n; ++i) {
    const double pull = a.coeff(i, i) <= 1e-12 ? 1.0 : 1e-9 * mean_diagonal;
    a.coeffRef(i, i) += pull;
    for (int ch = 0; ch < channels; ++ch) b(i, ch) += pull * all[i]->info().color[ch];
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  if (solver.info() != Eigen::Success) return;
  const Eigen::MatrixXd c = solver.solve(b);
  if (solver.info() != Eigen::Success || !c.allFinite()) return;
  for (int i = 0; i < n; ++i) {
    for (int ch = 0; ch < channels; ++ch) all[i]->info().color[ch] = std::clamp(c(i, ch), 0.0, 1.0);
  }
  Rebuild(Save());

}

bool CompressionModel::TryInsert(const Point& at) {
  Delaunay::Locate_type lt;
  int li;
  dt_.locate(at, lt, li);
  if (lt == Delaunay::VERTEX) return false;
  std::vector<FaceHandle> conflicts;
  dt_.get_conflicts(at, std::back_inserter(conflicts));
  std::vector<VertexHandle> patch;
  for (FaceHandle f : conflicts) {
    for (int k = 0; k < 3; ++k) patch.push_back(f->vertex(k));
  }
  const double before = PatchError(patch, false);
  VertexHandle v = Insert(at, {0.5, 0.5, 0.5});
  v->info().color = OptimalColor(v);
  patch.push_back(v);
  const double after = PatchError(patch, true);
  // Strictly better by more than rounding: a point that changes nothing
  // would spend bytes for nothing.
  if (after < before - 1e-9 * (1 + before)) {
    fidelity_sum_ += after - before;
    energy_ = EnergyOf(fidelity_sum_, num_points());
    return true;
  }
  const std::vector<VertexHandle> ring = Ring(v);
  Remove(v);
  PatchError(ring, true);
  return false;
}

int CompressionModel::InsertAtLargestErrors(int count, double spacing_px, bool tested) {
  const int cap = problem_->options.max_points;
  if (cap >= 0) count = std::min(count, cap - num_points());
  if (count <= 0) return 0;
  const int w = problem_->width, h = problem_->height, channels = problem_->channels;
  const cv::Mat& unit = problem_->unit;
  // The squared error of every pixel centre, from the triangle holding it.
  std::vector<float> error(static_cast<size_t>(w) * h, 0.0f);
  for (auto f = dt_.finite_faces_begin(); f != dt_.finite_faces_end(); ++f) {
    const Point &p0 = f->vertex(0)->point(), &p1 = f->vertex(1)->point(),
                &p2 = f->vertex(2)->point();
    const Affine bary = Barycentric(p0, p1, p2);
    if (!bary.valid) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.x(), p1.x(), p2.x()}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({p0.x(), p1.x(), p2.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.y(), p1.y(), p2.y()}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({p0.y(), p1.y(), p2.y()}))));
    for (int y = y0; y <= y1; ++y) {
      const float* row = unit.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        double l[3];
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
          l[k] = bary.a[k] + bary.b[k] * px + bary.c[k] * py;
          inside = inside && l[k] >= -1e-9;
        }
        if (!inside) continue;
        double e = 0;
        for (int ch = 0; ch < channels; ++ch) {
          double v = 0;
          for (int k = 0; k < 3; ++k) v += l[k] * f->vertex(k)->info().color[ch];
          const double d = row[x * channels + ch] - v;
          e += d * d;
        }
        error[static_cast<size_t>(y) * w + x] = static_cast<float>(e);
      }
    }
  }
  // Where a point pays is where the error is large over an area, not at one
  // noisy pixel: the map is averaged over about the spacing first.
  const double spacing = std::max(1.0, spacing_px);
  cv::Mat map(h, w, CV_32F, error.data());
  const int k = std::max(3, 2 * static_cast<int>(spacing / 2) + 1);
  cv::boxFilter(map, map, -1, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  std::vector<int> order(error.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return error[a] != error[b] ? error[a] > error[b] : a < b;
  });
  // Chosen pixels on a grid of `spacing` cells: a candidate closer than
  // `spacing` to a chosen one or to a vertex is skipped.
  const int gw = static_cast<int>(std::ceil(w / spacing)) + 1;
  const int gh = static_cast<int>(std::ceil(h / spacing)) + 1;
  std::vector<std::vector<int>> grid(static_cast<size_t>(gw) * gh);
  for (auto v = dt_.finite_vertices_begin(); v != dt_.finite_vertices_end(); ++v) {
    const int x = std::clamp(static_cast<int>(v->point().x()), 0, w - 1);
    const int y = std::clamp(static_cast<int>(v->point().y()), 0, h - 1);
    grid[static_cast<size_t>(y / spacing) * gw + static_cast<int>(x / spacing)].push_back(y * w + x);
  }
  int inserted = 0, tried = 0;
  for (const int i : order) {
    if (inserted >= count || tried > 4 * count + 100 || error[i] <= 0) break;
    const int x = i % w, y = i / w;
    const int gx = static_cast<int>(x / spacing), gy = static_cast<int>(y / spacing);
    bool free = true;
    for (int dy = -1; dy <= 1 && free; ++dy) {
      for (int dx = -1; dx <= 1 && free; ++dx) {
        const int cx = gx + dx, cy = gy + dy;
        if (cx < 0 || cy < 0 || cx >= gw || cy >= gh) continue;
        for (const int j : grid[static_cast<size_t>(cy) * gw + cx]) {
          const double ddx = x - j % w, ddy = y - j / w;
          if (ddx * ddx + ddy * ddy < spacing * spacing) free = false;
        }
      }
    }
    if (!free) continue;
    ++tried;
    const Point at(x + 0.5, y + 0.5);
    if (tested) {
      if (!TryInsert(at)) continue;
    } else {
      Delaunay::Locate_type lt;
      int li;
      dt_.locate(at, lt, li);
      if (lt == Delaunay::VERTEX) continue;
      std::array<double, 3> color{};
      const float* px = unit.ptr<float>(y) + x * channels;
      for (int ch = 0; ch < channels; ++ch) color[ch] = px[ch];
      Insert(at, color);
    }
    grid[static_cast<size_t>(gy) * gw + gx].push_back(i);
    ++inserted;
  }
  if (inserted > 0) RefitColors();
  return inserted;
}

void CompressionModel::RemoveCheapest(int count) {
  const int channels = problem_->channels;
  while (count > 0 && num_points() > 0) {
    // What removing each point costs: its star's error against the error of
    // the hole re-triangulated, which is the Delaunay triangulation of the
    // ring (the faces inside the star), colours unchanged. Nothing moves.
    std::vector<std::pair<double, int>> costs;
    costs.reserve(points_.size());
    for (int i = 0; i < num_points(); ++i) {
      const VertexHandle v = points_[i];
      double before = 0;
      auto f = dt_.incident_faces(v), done = f;
      do {
        if (!dt_.is_infinite(f)) before += f->info().energy;
      } while (++f != done);
      const std::vector<VertexHandle> ring = Ring(v);
      Delaunay hole;
      for (const VertexHandle& u : ring) hole.insert(u->point())->info().color = u->info().color;
      std::vector<Vec2> polygon;
      for (const VertexHandle& u : ring) polygon.emplace_back(u->point().x(), u->point().y());
      double after = 0;
      for (auto g = hole.finite_faces_begin(); g != hole.finite_faces_end(); ++g) {
        const Point &a = g->vertex(0)->point(), &b = g->vertex(1)->point(),
                    &c = g->vertex(2)->point();
        const Vec2 centroid((a.x() + b.x() + c.x()) / 3, (a.y() + b.y() + c.y()) / 3);
        if (!PointInPolygon(polygon, centroid)) continue;
        after += TriangleError(problem_->stats, channels, {a, b, c},
                               {&g->vertex(0)->info().color, &g->vertex(1)->info().color,
                                &g->vertex(2)->info().color});
      }
      costs.emplace_back(after - before, i);
    }
    std::sort(costs.begin(), costs.end());
    // No two neighbours in one round: each cost assumed the others stay.
    std::set<const void*> blocked;
    std::vector<VertexHandle> remove;
    const int round = std::max(1, std::min(count, (num_points() + 3) / 4));
    for (const auto& [cost, i] : costs) {
      if (static_cast<int>(remove.size()) >= round) break;
      const VertexHandle v = points_[i];
      if (blocked.count(&*v)) continue;
      remove.push_back(v);
      blocked.insert(&*v);
      for (const VertexHandle& u : Ring(v)) blocked.insert(&*u);
    }
    for (const VertexHandle& v : remove) Remove(v);
    count -= static_cast<int>(remove.size());
    RefitColors();
  }
}

void CompressionModel::SnapToGrid(double step_px) {
  if (!(step_px > 0)) return;
  Snapshot s = Save();
  Snapshot snapped;
  std::set<std::pair<double, double>> seen;
  for (size_t i = 0; i < s.points.size(); ++i) {
    double x = s.points[i][0], y = s.points[i][1];
    if (i >= 4) {
      x = std::clamp(std::round(x / step_px) * step_px, 0.0, double(problem_->width));
      y = std::clamp(std::round(y / step_px) * step_px, 0.0, double(problem_->height));
    }
    if (!seen.insert({x, y}).second) continue;
    snapped.points.push_back({x, y});
    snapped.colors.push_back(s.colors[i]);
  }
  Rebuild(snapped);
}

Status CompressRunOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(model.Check());
  std::ostringstream err;
  if (proposals < 1000) {
    err << "CompressRunOptions.proposals = " << proposals << " must be >= 1000";
  } else if (!(final_temperature > 0 && final_temperature < initial_temperature)) {
    err << "CompressRunOptions.final_temperature = " << final_temperature
        << " must be in (0, initial_temperature)";
  } else if (num_chains < 1) {
    err << "CompressRunOptions.num_chains = " << num_chains << " must be >= 1";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

StatusOr<CompressedImage> CompressImage(const cv::Mat& image, const CompressRunOptions& options,
                                        ParallelExecutor& executor,
                                        const TemperingCallback& callback,
                                        RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  if (image.cols > 65535 || image.rows > 65535) {
    return InvalidArgument("dpp compression takes images up to 65535 pixels a side (the .dpp "
                           "format's limit): downscale or tile the image");
  }
  auto problem = std::make_shared<CompressionProblem>(image, options.model);
  CompressionModel start(problem);
  const int cap = options.model.max_points;
  const bool greedy = options.greedy_start && cap > 0;
  if (greedy) {
    // Rounds of half the current size: each round's errors reflect the
    // points already placed. The spacing keeps one round's points from
    // crowding one edge.
    const double spacing = 0.5 * std::sqrt(double(image.cols) * image.rows / cap);
    while (start.num_points() < cap) {
      const int before = start.num_points();
      start.InsertAtLargestErrors(std::max(8, before / 2), spacing, /*tested=*/false);
      if (start.num_points() == before) break;
    }
  }
  std::vector<CompressionModel> replicas(options.num_chains, start);
  AnnealOptions anneal;
  anneal.proposals = options.proposals;
  // From a greedy start the chain refines: hotter than this, it first
  // undoes the placement (measured on 512 x 512 clipart and Kodak at 1000
  // points: SSIM 0.9926 / 0.355 from 1e-5, 0.9936 / 0.352 from 1e-6, in 30 %
  // less time).
  anneal.initial_temperature = greedy ? std::min(options.initial_temperature,
                                                 options.refine_initial_temperature)
                                      : options.initial_temperature;
  anneal.final_temperature = options.final_temperature;
  anneal.num_chains = options.num_chains;
  anneal.seed = options.seed;
  anneal.image_id = options.image_id;
  auto run = RunTempering(replicas, AnnealTempering(anneal, 2.0), executor, callback);
  if (summary) *summary = run.summary;
  // The chain moves one colour at a time around its local optimum; the
  // joint optimum for the final geometry is never worse.
  CompressionModel best(problem);
  best.Restore(run.best_state);
  best.SnapToGrid(options.model.position_step_px);
  best.RefitColors();
  const CompressionModel::Snapshot refit = best.Save();
  CompressedImage out;
  out.width = image.cols;
  out.height = image.rows;
  out.points = refit.points;
  out.colors = refit.colors;
  return out;
}

StatusOr<CompressedImage> ResizePointSet(const cv::Mat& image, const CompressedImage& points,
                                         int target, const CompressionOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  if (points.width != image.cols || points.height != image.rows || points.points.size() < 4 ||
      points.colors.size() != points.points.size()) {
    return InvalidArgument("ResizePointSet: the points are not a compression of this image");
  }
  CompressionOptions o = options;
  o.max_points = std::max(0, target);
  auto problem = std::make_shared<CompressionProblem>(image, o);
  CompressionModel model(problem);
  model.Restore({points.points, points.colors});
  const double spacing = 0.5 * std::sqrt(double(image.cols) * image.rows / std::max(1, target));
  while (model.num_points() < target) {
    const int before = model.num_points();
    model.InsertAtLargestErrors(std::max(8, std::min(target - before, before / 2)), spacing,
                                /*tested=*/true);
    if (model.num_points() == before) break;
  }
  if (model.num_points() > target) model.RemoveCheapest(model.num_points() - target);
  model.SnapToGrid(o.position_step_px);
  model.RefitColors();
  const CompressionModel::Snapshot s = model.Save();
  CompressedImage out;
  out.width = image.cols;
  out.height = image.rows;
  out.points = s.points;
  out.colors = s.colors;
  return out;
}

cv::Mat RenderPoints(const CompressedImage& image, int channels, double scale) {
  CHECK(channels == 1 || channels == 3);
  const int w = std::max(1, static_cast<int>(std::lround(image.width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(image.height * scale)));
  Delaunay dt;
  for (size_t i = 0; i < image.points.size(); ++i) {
    VertexHandle v = dt.insert(Point(image.points[i][0] * scale, image.points[i][1] * scale));
    v->info().color = image.colors[i];
  }
  cv::Mat out(h, w, CV_MAKETYPE(CV_8U, channels), cv::Scalar::all(0));
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    const Point &p0 = f->vertex(0)->point(), &p1 = f->vertex(1)->point(),
                &p2 = f->vertex(2)->point();
    const Affine bary = Barycentric(p0, p1, p2);
    if (!bary.valid) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.x(), p1.x(), p2.x()}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({p0.x(), p1.x(), p2.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.y(), p1.y(), p2.y()}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({p0.y(), p1.y(), p2.y()}))));
    for (int y = y0; y <= y1; ++y) {
      uint8_t* row = out.ptr<uint8_t>(y);
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        double l[3];
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
          l[k] = bary.a[k] + bary.b[k] * px + bary.c[k] * py;
          inside = inside && l[k] >= -1e-9;
        }
        if (!inside) continue;
        for (int ch = 0; ch < channels; ++ch) {
          double v = 0;
          for (int k = 0; k < 3; ++k) v += l[k] * f->vertex(k)->info().color[ch];
          row[x * channels + ch] = cv::saturate_cast<uint8_t>(255 * v);
        }
      }
    }
  }
  return out;
}

std::vector<std::array<int, 3>> TriangulatePoints(const CompressedImage& image) {
  Delaunay dt;
  for (size_t i = 0; i < image.points.size(); ++i) {
    // insert() of a position already there returns its vertex: the later
    // index wins, as the later colour does in RenderPoints.
    VertexHandle v = dt.insert(Point(image.points[i][0], image.points[i][1]));
    v->info().index = static_cast<int>(i);
  }
  std::vector<std::array<int, 3>> triangles;
  triangles.reserve(dt.number_of_faces());
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    triangles.push_back(
        {f->vertex(0)->info().index, f->vertex(1)->info().index, f->vertex(2)->info().index});
  }
  return triangles;
}

}  // namespace parsimony::models::dpp
