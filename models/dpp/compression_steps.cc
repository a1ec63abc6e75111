// The deterministic steps around the compression chain (thesis 6.3.4 sets
// none of them; docs/dpp.md measures each): the joint least-squares colour
// refit, insertion at the largest errors, removal of the cheapest points,
// snapping to the format's grid, and resizing a result to a point count.
// They place and size a configuration for a point or byte target; the
// annealing explores from there.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Sparse>
#include <opencv2/imgproc.hpp>

#include "models/dpp/compression.h"
#include "models/dpp/process.h"
#include "models/dpp/triangle_moments.h"

namespace parsimony::models::dpp {

using internal::PointInPolygon;
using internal::TriangleError;


void CompressionModel::RefitColors() {
  const std::vector<VertexHandle> all = AllVertices();
  const int n = static_cast<int>(all.size());
  const int channels = problem_->channels;
  std::unordered_map<const void*, int> id;
  for (int i = 0; i < n; ++i) id[&*all[i]] = i;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, channels);
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) {
    const FaceMoments& m = Moments(f);
    if (m.empty) continue;
    int ids[3];
    for (int k = 0; k < 3; ++k) ids[k] = id.at(&*f->vertex(k));
    for (int k = 0; k < 3; ++k) {
      for (int l = 0; l < 3; ++l) triplets.emplace_back(ids[k], ids[l], m.cross[k][l]);
      for (int ch = 0; ch < channels; ++ch) b(ids[k], ch) += m.data[k][ch];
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
  // Fixed vertices (RefineRegion) keep their colours: their rows become
  // c_i = current, their columns move to the right-hand side.
  std::vector<char> fixed(n, 0);
  if (problem_->has_fixed) {
    for (int i = 0; i < n; ++i) {
      const Point& q = all[i]->point();
      fixed[i] = all[i]->info().index < 0 || !problem_->IsFree(q.x(), q.y());
    }
    Eigen::SparseMatrix<double> free_part(n, n);
    std::vector<Eigen::Triplet<double>> kept;
    for (const auto& t : triplets) {
      if (fixed[t.row()]) continue;
      if (fixed[t.col()]) {
        for (int ch = 0; ch < channels; ++ch) {
          b(t.row(), ch) -= t.value() * all[t.col()]->info().color[ch];
        }
        continue;
      }
      kept.push_back(t);
    }
    for (int i = 0; i < n; ++i) {
      if (!fixed[i]) continue;
      kept.emplace_back(i, i, 1.0);
      for (int ch = 0; ch < channels; ++ch) b(i, ch) = all[i]->info().color[ch];
    }
    a.setZero();
    a.setFromTriplets(kept.begin(), kept.end());
  }
  for (int i = 0; i < n; ++i) {
    if (fixed[i]) continue;
    const double pull = a.coeff(i, i) <= 1e-12 ? 1.0 : 1e-9 * mean_diagonal;
    a.coeffRef(i, i) += pull;
    for (int ch = 0; ch < channels; ++ch) b(i, ch) += pull * all[i]->info().color[ch];
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  if (solver.info() != Eigen::Success) return;
  const Eigen::MatrixXd c = solver.solve(b);
  if (solver.info() != Eigen::Success || !c.allFinite()) return;
  // In place: the triangulation and every face's moments stay valid, only
  // the errors of faces around a changed colour are recomputed (a rebuild
  // recomputed every face's moments, a sixth of a sized run's time).
  for (int i = 0; i < n; ++i) {
    std::array<double, 3>& color = all[i]->info().color;
    const std::array<double, 3> before = color;
    for (int ch = 0; ch < channels; ++ch) color[ch] = std::clamp(c(i, ch), 0.0, 1.0);
    if (color != before) Touch(all[i]);
  }
  fidelity_sum_ = 0;
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) {
    fidelity_sum_ += CachedError(f);
  }
  energy_ = EnergyOf(fidelity_sum_, num_points());

}

bool CompressionModel::TryInsert(const Point& at) {
  std::vector<VertexHandle> patch;
  if (!ConflictPatch(at, &patch)) return false;
  const double before = PatchError(patch);
  VertexHandle v = Insert(at, {0.5, 0.5, 0.5});
  v->info().color = OptimalColor(v);
  Touch(v);
  patch.push_back(v);
  const double after = PatchError(patch);
  // Strictly better by more than rounding: a point that changes nothing
  // would spend bytes for nothing.
  if (after < before - 1e-9 * (1 + before)) {
    fidelity_sum_ += after - before;
    energy_ = EnergyOf(fidelity_sum_, num_points());
    return true;
  }
  const std::vector<VertexHandle> ring = Ring(v);
  set_.UndoInsert(v);
  PatchError(ring);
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
  for (auto f = dt().finite_faces_begin(); f != dt().finite_faces_end(); ++f) {
    internal::ForEachPixelCentre(
        f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point(), w, h,
        [&](int x, int y, const double* l) {
          const float* px = unit.ptr<float>(y) + x * channels;
          double e = 0;
          for (int ch = 0; ch < channels; ++ch) {
            double v = 0;
            for (int k = 0; k < 3; ++k) v += l[k] * f->vertex(k)->info().color[ch];
            e += (px[ch] - v) * (px[ch] - v);
          }
          error[static_cast<size_t>(y) * w + x] = static_cast<float>(e);
        });
  }
  // Where a point pays is where the error is large over an area, not at one
  // noisy pixel: the map is averaged over about the spacing first.
  const double spacing = std::max(1.0, spacing_px);
  cv::Mat map(h, w, CV_32F, error.data());
  const int k = std::max(3, 2 * static_cast<int>(spacing / 2) + 1);
  cv::boxFilter(map, map, -1, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  // Below the error 8-bit rounding leaves (half a level a channel) no point
  // pays: a simple image stops growing there instead of filling a budget
  // with points no file needs. Those pixels are never candidates, and on
  // clipart they are most of the image.
  const double negligible = channels * (0.5 / 255) * (0.5 / 255);
  std::vector<int> order;
  for (size_t i = 0; i < error.size(); ++i) {
    if (error[i] > negligible) order.push_back(static_cast<int>(i));
  }
  const auto larger = [&](int a, int b) {
    return error[a] != error[b] ? error[a] > error[b] : a < b;
  };
  // Only the head of the order is ever read, as a rule: sorting all pixels
  // took 14 % of a 4 KB compression. The order is extended in doubling
  // chunks if the loop gets there, so it is the full sort's either way.
  size_t sorted = 0;
  auto extend = [&](size_t to) {
    to = std::min(order.size(), to);
    std::nth_element(order.begin() + static_cast<long>(sorted), order.begin() + static_cast<long>(to),
                     order.end(), larger);
    std::sort(order.begin() + static_cast<long>(sorted), order.begin() + static_cast<long>(to),
              larger);
    sorted = to;
  };
  extend(size_t{16} * static_cast<size_t>(count) + 4096);
  // Chosen pixels on a grid of `spacing` cells: a candidate closer than
  // `spacing` to a chosen one or to a vertex is skipped.
  const int gw = static_cast<int>(std::ceil(w / spacing)) + 1;
  const int gh = static_cast<int>(std::ceil(h / spacing)) + 1;
  std::vector<std::vector<int>> grid(static_cast<size_t>(gw) * gh);
  for (auto v = dt().finite_vertices_begin(); v != dt().finite_vertices_end(); ++v) {
    const int x = std::clamp(static_cast<int>(v->point().x()), 0, w - 1);
    const int y = std::clamp(static_cast<int>(v->point().y()), 0, h - 1);
    grid[static_cast<size_t>(y / spacing) * gw + static_cast<int>(x / spacing)].push_back(y * w + x);
  }
  // Tested candidates fail often where the largest errors sit on sharp
  // edges (late in a budget, most of them): a few points to add may take
  // hundreds of tries (at 4x + 100, a 2 KB emoji stopped 20 % short).
  int inserted = 0, tried = 0;
  for (size_t next = 0; next < order.size(); ++next) {
    if (next == sorted) extend(2 * sorted);
    const int i = order[next];
    if (inserted >= count || tried > 8 * count + 1000) break;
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
      dt().locate(at, lt, li);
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

void CompressionModel::GrowGreedily(int target, bool tested) {
  // Rounds of half the current size, each seeing the errors the points
  // already placed leave. The spacing (half the mean spacing at the target
  // density) keeps one round's points from crowding one edge.
  // When a round adds nothing the spacing halves, down to 1 px: the largest
  // errors sit along edges, where the points already are (a 2 KB emoji
  // stopped 15 % short of its budget at the first spacing).
  double spacing =
      0.5 * std::sqrt(double(problem_->width) * problem_->height / std::max(1, target));
  while (num_points() < target) {
    const int before = num_points();
    InsertAtLargestErrors(std::max(8, std::min(target - before, before / 2)), spacing, tested);
    if (num_points() == before) {
      if (spacing <= 1) break;
      spacing = std::max(1.0, spacing / 2);
    }
  }
}

void CompressionModel::RemoveCheapest(int count) {
  const int channels = problem_->channels;
  while (count > 0 && num_points() > 0) {
    // What removing each point costs: its star's error against the error of
    // the hole re-triangulated, which is the Delaunay triangulation of the
    // ring (the faces inside the star), colours unchanged. Nothing moves.
    std::vector<std::pair<double, int>> costs;
    costs.reserve(set_.points().size());
    for (int i = 0; i < num_points(); ++i) {
      const VertexHandle v = set_.points()[i];
      double before = 0;
      auto f = dt().incident_faces(v), done = f;
      do {
        if (!dt().is_infinite(f)) before += f->info().energy;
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
      const VertexHandle v = set_.points()[i];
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

StatusOr<CompressedImage> ResizePointSet(const cv::Mat& image, const CompressedImage& points,
                                         int target, const CompressionOptions& options) {
  CompressedImage out;
  PARSIMONY_RETURN_IF_ERROR(ResizePointSets(image, points, {target}, options,
                                            [&out](CompressedImage result) {
                                              out = std::move(result);
                                              return false;
                                            }));
  return out;
}

Status ResizePointSets(const cv::Mat& image, const CompressedImage& points,
                       const std::vector<int>& targets, const CompressionOptions& options,
                       const std::function<bool(CompressedImage)>& visit) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  PARSIMONY_RETURN_IF_ERROR(CheckCompressionOf(image, points, "ResizePointSet"));
  if (targets.empty() || (!std::is_sorted(targets.begin(), targets.end()) &&
                          !std::is_sorted(targets.rbegin(), targets.rend()))) {
    return InvalidArgument(
        "ResizePointSets: give at least one target, in ascending or descending order");
  }
  CompressionOptions o = options;
  o.max_points = std::max(0, *std::max_element(targets.begin(), targets.end()));
  auto problem = std::make_shared<CompressionProblem>(image, o);
  CompressionModel model(problem);
  model.Restore({points.points, points.colors});
  for (const int target : targets) {
    model.GrowGreedily(target, /*tested=*/true);
    if (model.num_points() > target) model.RemoveCheapest(model.num_points() - target);
    model.SnapToGrid(o.position_step_px);
    model.RefitColors();
    if (!visit(model.Result())) break;
  }
  return Status::Ok();
}

}  // namespace parsimony::models::dpp
