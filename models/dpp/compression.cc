// ---------------------------------------------------------------------------
// Image compression by Delaunay point process (thesis 6.3.4, eq. 6.16-6.17).
// ---------------------------------------------------------------------------
#include "models/dpp/compression.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "engine/rng.h"
#include "models/dpp/process.h"
#include "models/dpp/triangle_moments.h"

namespace parsimony::models::dpp {

using internal::TriangleError;

namespace {

constexpr double kLogTwoPi = 1.8378770664093453;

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
  } else if (!(fidelity_pixels >= 0)) {
    err << "CompressionOptions.fidelity_pixels = " << fidelity_pixels << " must be >= 0";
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
      stats(unit),
      free_region(0, 0, image.cols, image.rows) {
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
    for (VertexHandle v : set_.corners()) v->info().color = OptimalColor(v);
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


double CompressionModel::FaceError(FaceHandle f) const {
  if (dt().is_infinite(f)) return 0;
  return TriangleError(problem_->stats, problem_->channels,
                       {f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point()},
                       {&f->vertex(0)->info().color, &f->vertex(1)->info().color,
                        &f->vertex(2)->info().color});
}

double CompressionModel::EnergyOf(double fidelity_sum, int points) const {
  const CompressionOptions& o = problem_->options;
  const double pixels = o.fidelity_pixels > 0
                            ? o.fidelity_pixels
                            : static_cast<double>(problem_->width) * problem_->height;
  return (1 - o.alpha) * fidelity_sum / pixels + o.alpha * points / o.poisson;
}

uint64_t CompressionModel::GeometrySignature(FaceHandle f) const {
  // In the face's vertex order: the moments are indexed by it, and CGAL may
  // hold the same triangle in a record with its vertices rotated.
  uint64_t h = 0x243f6a8885a308d3ULL;
  for (int k = 0; k < 3; ++k) {
    h = SplitMix64(SplitMix64(h ^ reinterpret_cast<uintptr_t>(&*f->vertex(k))) ^
                   f->vertex(k)->info().placed);
  }
  return h;
}

const FaceMoments& CompressionModel::Moments(FaceHandle f) const {
  const uint64_t geometry = GeometrySignature(f);
  FaceMark& info = f->info();
  if (info.geometry != geometry) {
    info.moments = internal::MomentsOf(
        problem_->stats, problem_->channels,
        {f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point()});
    info.geometry = geometry;
  }
  return info.moments;
}

uint64_t CompressionModel::Signature(FaceHandle f) const {
  std::array<std::pair<uintptr_t, uint64_t>, 3> v;
  for (int k = 0; k < 3; ++k) {
    v[k] = {reinterpret_cast<uintptr_t>(&*f->vertex(k)), f->vertex(k)->info().stamp};
  }
  std::sort(v.begin(), v.end());
  uint64_t h = 0x9e3779b97f4a7c15ULL;
  for (const auto& [address, stamp] : v) h = SplitMix64(SplitMix64(h ^ address) ^ stamp);
  return h;
}

double CompressionModel::CachedError(FaceHandle f) {
  const uint64_t signature = Signature(f);
  if (f->info().signature != signature) {
    // The same arithmetic as FaceError, from the moments' cache: a
    // recolouring rescans no pixel.
    f->info().energy = internal::ErrorOf(Moments(f), problem_->channels,
                                         {&f->vertex(0)->info().color, &f->vertex(1)->info().color,
                                          &f->vertex(2)->info().color});
    f->info().signature = signature;
  }
  return f->info().energy;
}

double CompressionModel::PatchError(const std::vector<VertexHandle>& patch) {
  // Every face touching the patch, once. Faces the change left alone count
  // the same before and after and cancel; their caches stay valid.
  // In address order, as a std::set would hold them, without its
  // allocations (a tenth of a compression's time).
  std::vector<FaceHandle>& faces = patch_faces_;
  faces.clear();
  for (VertexHandle u : patch) {
    if (dt().is_infinite(u)) continue;
    auto f = dt().incident_faces(u), done = f;
    do {
      if (!dt().is_infinite(f)) faces.push_back(f);
    } while (++f != done);
  }
  std::sort(faces.begin(), faces.end());
  faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
  double sum = 0;
  for (FaceHandle f : faces) sum += CachedError(f);
  return sum;
}

bool CompressionModel::ConflictPatch(const Point& at, std::vector<VertexHandle>* patch) const {
  std::vector<FaceHandle> conflicts;
  if (!set_.ConflictZone(at, &conflicts)) return false;
  patch->clear();
  for (FaceHandle f : conflicts) {
    for (int k = 0; k < 3; ++k) patch->push_back(f->vertex(k));
  }
  return true;
}

std::array<double, 3> CompressionModel::OptimalColor(VertexHandle v) const {
  double a = 0;
  std::array<double, 3> b{};
  auto f = dt().incident_faces(v), done = f;
  do {
    if (dt().is_infinite(f)) continue;
    const int kv = f->index(v);
    const FaceMoments& m = Moments(f);
    if (m.empty) continue;
    a += m.cross[kv][kv];
    for (int ch = 0; ch < problem_->channels; ++ch) {
      double bc = m.data[kv][ch];
      for (int l = 0; l < 3; ++l) {
        if (l != kv) bc -= f->vertex(l)->info().color[ch] * m.cross[kv][l];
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
  VertexHandle v = set_.Insert(p);
  v->info().color = color;
  Place(v);
  return v;
}

void CompressionModel::Rebuild(const Snapshot& s) {
  set_.Reset(problem_->width, problem_->height);
  for (size_t i = 0; i < s.points.size(); ++i) {
    const Point p(s.points[i][0], s.points[i][1]);
    if (i < 4) {
      // The corners in whatever order the snapshot holds them.
      VertexHandle v = set_.corners()[PointSet::CornerIndex(p.x(), p.y())];
      CHECK(v->point() == p) << "the first four points must be the image's corners";
      v->info().color = s.colors[i];
      Place(v);
    } else {
      Insert(p, s.colors[i]);
    }
  }
  fidelity_sum_ = 0;
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) {
    fidelity_sum_ += CachedError(f);
  }
  energy_ = EnergyOf(fidelity_sum_, num_points());
}

CompressionModel::Snapshot CompressionModel::Save() const {
  Snapshot s;
  for (const VertexHandle& v : set_.AllVertices()) {
    s.points.push_back({v->point().x(), v->point().y()});
    s.colors.push_back(v->info().color);
  }
  return s;
}

void CompressionModel::Restore(const Snapshot& snapshot) { Rebuild(snapshot); }

CompressedImage CompressionModel::Result() const {
  const Snapshot s = Save();
  CompressedImage out;
  out.width = problem_->width;
  out.height = problem_->height;
  out.points = s.points;
  out.colors = s.colors;
  return out;
}

double CompressionModel::RecomputeEnergy() const {
  double sum = 0;
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) sum += FaceError(f);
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
  int pixel;
  Point at;
  if (!set_.DrawBirth(rng, problem_->births, problem_->options.max_points, &pixel, &at)) {
    p.feasible = false;
    return p;
  }
  if (!problem_->IsFree(at.x(), at.y())) {
    p.feasible = false;
    return p;
  }
  std::vector<VertexHandle> patch;
  if (!ConflictPatch(at, &patch)) {
    p.feasible = false;
    return p;
  }
  const double before = PatchError(patch);
  const int n = num_points();
  VertexHandle v = Insert(at, {0.5, 0.5, 0.5});
  const std::array<double, 3> mean = OptimalColor(v);
  v->info().color = DrawColor(mean, rng);
  Touch(v);
  patch.push_back(v);
  const double after = PatchError(patch);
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
  VertexHandle v = set_.DrawPoint(rng);
  const Point at = v->point();
  if (!problem_->IsFree(at.x(), at.y())) {
    p.feasible = false;
    return p;
  }
  const std::array<double, 3> color = v->info().color;
  const std::array<double, 3> mean = OptimalColor(v);  // what a birth here would draw around
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch);
  patch.pop_back();
  undo_.removed = Remove(v);
  const double after = PatchError(patch);
  fidelity_sum_ += after - before;
  energy_ = EnergyOf(fidelity_sum_, num_points());
  p.delta_energy = energy_ - undo_.energy;
  p.log_proposal_ratio = std::log(problem_->pixel_probability[set_.PixelOf(at)]) +
                         ColorLogDensity(color, mean) + std::log(double(n));
  undo_.move = kDeath;
  undo_.color = color;
  return p;
}

Proposal CompressionModel::ProposeRelocation(Rng& rng) {
  Proposal p;
  p.move = kRelocate;
  VertexHandle v;
  Point to;
  if (!set_.DrawRelocation(rng, problem_->options.relocation_radius_px, &v, &to)) {
    p.feasible = false;
    return p;
  }
  const Point from = v->point();
  if (!problem_->IsFree(from.x(), from.y()) || !problem_->IsFree(to.x(), to.y())) {
    p.feasible = false;
    return p;
  }
  // The safety domain, loosely: the same neighbours. An edge between two of
  // them may still flip; that is harmless here (a point's move is symmetric
  // whatever the triangulation does, and the patch's faces, summed before
  // and after, include both faces of such an edge), unlike in
  // DelaunayProcess, whose edge marks would need drawing for the new edge.
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch);
  if (!set_.Relocate(v, to, PointSet::SafetyDomain::kSameNeighbours)) {
    // The same triangulation again; faces that flips recreated on the way
    // hold other records, which their signatures tell apart.
    fidelity_sum_ = undo_.fidelity;
    energy_ = undo_.energy;
    p.feasible = false;
    return p;
  }
  Place(v);
  const double added = PatchError(patch);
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
  VertexHandle v = set_.VertexAt(pick);
  if (problem_->has_fixed && (pick >= n || !problem_->IsFree(v->point().x(), v->point().y()))) {
    p.feasible = false;
    return p;
  }
  const std::array<double, 3> mean = OptimalColor(v);  // independent of v's own color
  const std::array<double, 3> old = v->info().color;
  std::vector<VertexHandle> patch = Star(v);
  const double before = PatchError(patch);
  v->info().color = DrawColor(mean, rng);
  Touch(v);
  const double after = PatchError(patch);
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
      set_.UndoInsert(undo_.vertex);
      PatchError(patch);
      break;
    }
    case kDeath: {
      VertexHandle v = set_.PutBack(undo_.removed);
      v->info().color = undo_.color;
      Place(v);
      PatchError(Star(v));
      break;
    }
    case kRelocate:
      set_.MoveBack(undo_.vertex, undo_.position);
      Place(undo_.vertex);
      PatchError(Star(undo_.vertex));
      break;
    case kColor:
      undo_.vertex->info().color = undo_.color;
      Touch(undo_.vertex);
      PatchError(Star(undo_.vertex));
      break;
  }
  fidelity_sum_ = undo_.fidelity;
  energy_ = undo_.energy;
}

}  // namespace parsimony::models::dpp
