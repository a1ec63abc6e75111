// ---------------------------------------------------------------------------
// Finalization (thesis 4.2.3): curve connectivity and tangent continuity.
// ---------------------------------------------------------------------------
#include "models/sketch/finalize.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>
#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>
#include <glog/logging.h>

#include "models/sketch/fit.h"
#include "models/sketch/ink_window.h"
#include "models/sketch/skeleton.h"

namespace parsimony::models::sketch {
namespace {

using internal::GoldenSection;
using internal::InkWindow;

struct Work {
  std::vector<Vec2> pts;
  std::vector<double> w;
  std::vector<double> t;
  std::vector<double> thickness;  // of the stroke at each of pts
  double ink_width = 0;           // the stroke's, from the ink (InkWidths)
  int degree = 3;
  int start_node = -1, end_node = -1;
  bool frozen = false;
  Bezier curve;
  std::vector<int> segments;
  // Nodes where consecutive segments meet, in order (segments.size() - 1).
  std::vector<int> joints;
};

void Gather(const TopoGraph& graph, const HyperEdge& h, double max_thickness, Work* w) {
  for (size_t i = 0; i < h.edges.size(); ++i) {
    const auto& e = graph.edges[h.edges[i].edge];
    const std::vector<double> trim = JunctionTrimWeights(graph, h.edges[i].edge);
    const int n = static_cast<int>(e.pixels.points.size());
    for (int j = 0; j < n; ++j) {
      const int idx = h.edges[i].reversed ? n - 1 - j : j;
      if (i > 0 && j == 0) continue;  // the shared node pixel
      w->pts.push_back(e.pixels.points[idx]);
      w->thickness.push_back(e.pixels.thickness[idx]);
      w->w.push_back(PixelWeight(e.pixels.thickness[idx], max_thickness) * trim[idx]);
    }
    w->segments.push_back(h.edges[i].edge);
    if (i > 0) {
      // From the orientation, not by matching ends: two segments between
      // the same two nodes share both.
      const OrientedEdge& prev = h.edges[i - 1];
      w->joints.push_back(prev.reversed ? graph.edges[prev.edge].from
                                        : graph.edges[prev.edge].to);
    }
  }
  const OrientedEdge& f = h.edges.front();
  const OrientedEdge& b = h.edges.back();
  w->start_node = f.reversed ? graph.edges[f.edge].to : graph.edges[f.edge].from;
  w->end_node = b.reversed ? graph.edges[b.edge].from : graph.edges[b.edge].to;
}

void Refit(Work* w, int iterations, const Vec2* fix_start, const Vec2* fix_end) {
  if (w->t.empty()) w->t = ChordLengthParameters(w->pts);
  w->curve = FitPoints(w->pts, w->w, w->t, w->degree, fix_start, fix_end, nullptr);
  for (int i = 0; i < iterations; ++i) {
    Reparametrize(w->curve, w->pts, &w->t);
    w->curve = FitPoints(w->pts, w->w, w->t, w->degree, fix_start, fix_end, nullptr);
  }
}

// Bernstein basis values of degree d at u.
void Basis(int d, double u, double* b) {
  const double v = 1 - u;
  switch (d) {
    case 1: b[0] = v; b[1] = u; break;
    case 2: b[0] = v * v; b[1] = 2 * u * v; b[2] = u * u; break;
    default: b[0] = v * v * v; b[1] = 3 * u * v * v; b[2] = 3 * u * u * v; b[3] = u * u * u;
  }
}

// One joint least-squares solve with the end control points of hyperedges
// meeting at a node shared (constraint 1 of 4.2.3), parameters fixed.
void SolveShared(std::vector<Work>* works) {
  std::map<int, int> ends_at;  // node -> number of ends of live curves
  for (const Work& w : *works) {
    ++ends_at[w.start_node];
    ++ends_at[w.end_node];
  }
  std::map<int, int> node_var;
  int num_vars = 0;
  for (const auto& [v, n] : ends_at) {
    if (n >= 2) node_var[v] = num_vars++;
  }
  std::vector<std::vector<int>> var_of(works->size());
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    for (int k = 0; k <= w.degree; ++k) {
      if (k == 0 && node_var.count(w.start_node)) {
        var_of[h].push_back(node_var[w.start_node]);
      } else if (k == w.degree && node_var.count(w.end_node)) {
        var_of[h].push_back(node_var[w.end_node]);
      } else {
        var_of[h].push_back(num_vars++);
      }
    }
  }
  if (num_vars == 0) return;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(num_vars, 2);
  std::vector<Vec2> current(num_vars, Vec2::Zero());
  std::vector<int> current_count(num_vars, 0);
  constexpr double kPin = 1e6;  // frozen curves do not move
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    const int d = w.degree;
    const auto& cp = w.curve.control_points();
    for (int k = 0; k <= d; ++k) {
      current[var_of[h][k]] += cp[k];
      ++current_count[var_of[h][k]];
    }
    if (w.frozen) {
      for (int k = 0; k <= d; ++k) {
        triplets.emplace_back(var_of[h][k], var_of[h][k], kPin);
        rhs.row(var_of[h][k]) += kPin * cp[k].transpose();
      }
      continue;
    }
    double g[4][4] = {};
    Vec2 r[4] = {Vec2::Zero(), Vec2::Zero(), Vec2::Zero(), Vec2::Zero()};
    double b[4];
    for (size_t i = 0; i < w.pts.size(); ++i) {
      Basis(d, w.t[i], b);
      for (int k = 0; k <= d; ++k) {
        r[k] += (w.w[i] * b[k]) * w.pts[i];
        for (int l = 0; l <= d; ++l) g[k][l] += w.w[i] * b[k] * b[l];
      }
    }
    for (int k = 0; k <= d; ++k) {
      rhs.row(var_of[h][k]) += r[k].transpose();
      for (int l = 0; l <= d; ++l) triplets.emplace_back(var_of[h][k], var_of[h][l], g[k][l]);
    }
  }
  // A small ridge toward the current control points keeps degenerate
  // curves (a few pixels) determined.
  for (int v = 0; v < num_vars; ++v) {
    const double eps = 1e-6;
    triplets.emplace_back(v, v, eps);
    if (current_count[v] > 0) rhs.row(v) += eps * (current[v] / current_count[v]).transpose();
  }
  Eigen::SparseMatrix<double> n(num_vars, num_vars);
  n.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(n);
  if (solver.info() != Eigen::Success) {
    LOG(WARNING) << "joint end fitting failed; keeping independent fits";
    return;
  }
  const Eigen::MatrixXd x = solver.solve(rhs);
  for (size_t h = 0; h < works->size(); ++h) {
    Work& w = (*works)[h];
    if (w.frozen) continue;
    std::vector<Vec2> cp;
    for (int k = 0; k <= w.degree; ++k) cp.emplace_back(x(var_of[h][k], 0), x(var_of[h][k], 1));
    w.curve = Bezier(cp);
  }
}

double NearestParameter(const Bezier& c, const Vec2& p) {
  double best_t = 0, best = 1e300;
  for (int i = 0; i <= 200; ++i) {
    const double t = i / 200.0;
    const double d = (c.Eval(t) - p).squaredNorm();
    if (d < best) {
      best = d;
      best_t = t;
    }
  }
  return best_t;
}

// Strokes up to this thickness (the skeleton's, px) get their junctions
// where their arms' lines meet (JunctionPoints).
constexpr double kMaxJunctionArmWidthPx = 11;

// The straight line an arm of a junction follows: through `centre` along
// `direction` (unit).
struct Arm {
  Vec2 centre, direction;
  double width = 1;  // the stroke's, past the node
};

// The arm of w's pixels leaving the node at `node_position` from pixel
// index `from` in steps of `step` (+1 or -1): the pixels past the node's
// blob (the skeleton bends within about a stroke width of a junction),
// over a few widths, fitted by a line. False when too few pixels remain.
bool ArmOf(const Work& w, const Vec2& node_position, int from, int step, Arm* arm) {
  const int n = static_cast<int>(w.pts.size());
  // The node's thickness is the diameter of the disc inscribed where the
  // strokes meet; the skeleton bends inside it.
  const double blob = std::max(1.0, w.thickness[std::clamp(from, 0, n - 1)]);
  const double skip = std::max(2.0, 0.6 * blob) + 1;
  std::vector<double> widths;
  for (int i = from; i >= 0 && i < n; i += step) {
    const double d = (w.pts[i] - node_position).norm();
    if (d > skip + 2 * blob) break;
    if (d >= skip) widths.push_back(w.thickness[i]);
  }
  if (widths.empty()) return false;
  std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
  const double reach = skip + std::max(5.0, 2.0 * widths[widths.size() / 2]);
  std::vector<Vec2> line;
  for (int i = from; i >= 0 && i < n; i += step) {
    const double d = (w.pts[i] - node_position).norm();
    if (d > reach) break;
    if (d >= skip) line.push_back(w.pts[i]);
  }
  if (line.size() < 4) return false;
  Vec2 c = Vec2::Zero();
  for (const Vec2& p : line) c += p;
  c /= static_cast<double>(line.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Vec2& p : line) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  // A straight run: the spread across is small beside the spread along.
  if (eig.eigenvalues()(0) > 0.1 * eig.eigenvalues()(1)) return false;
  arm->centre = c;
  arm->direction = eig.eigenvectors().col(1);
  arm->width = widths[widths.size() / 2];
  return true;
}

// Where the strokes meeting at each junction (a node with three arms or
// more: curve ends there, two for a curve passing through; or a corner,
// two ends turning sharply) actually meet:
// the point nearest, in least squares, to the straight lines their pixels
// follow just outside the node's blob. The skeleton's junction is not that
// point: at an oblique T it slides along the host toward the obtuse side,
// and at a shallow X the two lines' skeletons merge over a length. Nodes
// whose arms are not straight, nearly parallel, or whose point lies far
// from the skeleton's keep the joint fit's.
std::map<int, Vec2> JunctionPoints(const TopoGraph& graph, const std::vector<Work>& works) {
  std::map<int, std::vector<Arm>> arms;
  std::map<int, int> count;
  auto add = [&](int v, const Work& w, int from, int step) {
    ++count[v];
    Arm a;
    if (ArmOf(w, graph.nodes[v].position, from, step, &a)) arms[v].push_back(a);
  };
  for (const Work& w : works) {
    if (w.pts.size() < 2) continue;
    const int n = static_cast<int>(w.pts.size());
    add(w.start_node, w, 0, 1);
    add(w.end_node, w, n - 1, -1);
    for (int joint : w.joints) {
      const Vec2 at = graph.nodes[joint].position;
      int k = 0;
      for (int i = 1; i < n; ++i) {
        if ((w.pts[i] - at).squaredNorm() < (w.pts[k] - at).squaredNorm()) k = i;
      }
      add(joint, w, k, 1);
      add(joint, w, k, -1);
    }
  }
  std::map<int, Vec2> out;
  for (const auto& [v, list] : arms) {
    // Two arms: a corner (SplitAtCorners), where the skeleton cuts the
    // vertex of an acute turn short. Not a loop's node or another bend:
    // arms along an arc meet off it.
    if (count[v] < (graph.nodes[v].corner ? 2 : 3)) continue;
    if (static_cast<int>(list.size()) < count[v]) continue;
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (const Arm& arm : list) {
      const Eigen::Matrix2d across =
          Eigen::Matrix2d::Identity() - arm.direction * arm.direction.transpose();
      a += across;
      b += across * arm.centre;
    }
    // Nearly parallel arms leave the point along them undetermined.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(a);
    if (eig.eigenvalues()(0) < 0.05 * list.size()) continue;
    const Vec2 p = a.ldlt().solve(b);
    // The lines must meet near one point: curved arms do not.
    double width = 0, spread = 0;
    for (const Arm& arm : list) {
      const Vec2 off = p - arm.centre;
      const double across = off.x() * arm.direction.y() - off.y() * arm.direction.x();
      spread += across * across;
      width = std::max(width, arm.width);
    }
    spread = std::sqrt(spread / list.size());
    if (spread > 0.1 * width + 0.5) continue;
    // Wider strokes: arms of a few widths reach where the strokes curve,
    // and their lines miss the junction (without this bound, drawings of
    // 14-24 px lost up to 0.21 of their junctions within 2 px; docs/sketch.md).
    if (width > kMaxJunctionArmWidthPx) continue;
    if ((p - graph.nodes[v].position).norm() <= std::max(3.0, 1.5 * width)) out[v] = p;
  }
  return out;
}

// Ends at a junction with no curve passing through it pinned to the point
// the strokes meet at (JunctionPoints), their other ends where they are.
void PinJunctionEnds(const std::map<int, Vec2>& points, const std::set<int>& passed,
                     std::vector<Work>* works) {
  for (Work& w : *works) {
    if (w.frozen) continue;
    const auto s = points.find(w.start_node);
    const auto e = points.find(w.end_node);
    const bool pin_s = s != points.end() && !passed.count(w.start_node);
    const bool pin_e = e != points.end() && !passed.count(w.end_node);
    if (!pin_s && !pin_e) continue;
    const Vec2 start = pin_s ? s->second : w.curve.front();
    const Vec2 end = pin_e ? e->second : w.curve.back();
    for (int i = 0; i < 2; ++i) {
      w.curve = FitPoints(w.pts, w.w, w.t, w.degree, &start, &end, nullptr);
      Reparametrize(w.curve, w.pts, &w.t);
    }
    w.curve = FitPoints(w.pts, w.w, w.t, w.degree, &start, &end, nullptr);
  }
}

// The stroke a curve draws: its centreline and the median of its pixels'
// widths.
double StrokeWidth(const Work& w) {
  if (w.ink_width > 0) return w.ink_width;
  if (w.thickness.empty()) return 1;
  std::vector<double> t = w.thickness;
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return std::max(1.0, t[t.size() / 2]);
}

// Junctions of strokes up to this width (px, read off the ink) keep the
// point their arms give (JunctionPoints); wider ones are moved to the ink.
// A thin stroke's binarized ink places it only to a pixel, and overdrawn
// sketchy strokes are ragged at that scale: on 2 px sketchy drawings
// junctions within 2 px fell from 0.91 to 0.82 without this bound, while
// the arms' lines are exact there. Wider strokes are where the arms curve
// and the skeleton's junction slides (docs/sketch.md).
constexpr double kMinInkJunctionWidthPx = 6;

// Each curve's stroke width read off the ink: twice the distance from its
// weighted pixels to the paper, less the pixel the distance counts, median
// over the curve. The skeleton's thickness is not that width where thin
// lines were thinned as open curves (it can read 15-27 px on a 2 px line).
void InkWidths(const cv::Mat& ink, std::vector<Work>* works) {
  cv::Mat dist;
  cv::distanceTransform(ink, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (Work& w : *works) {
    std::vector<double> widths;
    for (size_t i = 0; i < w.pts.size(); ++i) {
      if (w.w[i] == 0) continue;
      const int x = static_cast<int>(std::floor(w.pts[i].x()));
      const int y = static_cast<int>(std::floor(w.pts[i].y()));
      if (x < 0 || y < 0 || x >= dist.cols || y >= dist.rows) continue;
      widths.push_back(2.0 * dist.at<float>(y, x) - 1.0);
    }
    if (widths.empty()) continue;
    std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
    w.ink_width = std::max(1.0, widths[widths.size() / 2]);
  }
}

// The ink window around a junction with every curve but `moving` drawn.
InkWindow WindowAround(const cv::Mat& ink, const Vec2& centre, double width,
                       const std::vector<Work>& works, const std::set<int>& moving) {
  InkWindow window(ink, centre, 1.5 * width + 3);
  for (size_t h = 0; h < works.size(); ++h) {
    if (!moving.count(static_cast<int>(h))) window.AddFixed(works[h].curve, StrokeWidth(works[h]));
  }
  return window;
}

// Junctions where curves end and none passes through: the point their
// ends share is the one where the strokes drawn from it best match the ink
// (InkWindow), found by a compass search from where the joint fit put it.
// The skeleton's branches and the joint fit's extrapolations both drift
// off the junction on wide strokes; the ink does not.
void EndJunctionsToInk(const TopoGraph& graph, const cv::Mat& ink, const std::set<int>& passed,
                       std::vector<Work>* works) {
  std::map<int, std::vector<int>> ends;  // node -> curves ending there
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    ends[w.start_node].push_back(static_cast<int>(h));
    if (w.end_node != w.start_node) ends[w.end_node].push_back(static_cast<int>(h));
  }
  for (const auto& [v, list] : ends) {
    if (v < 0 || passed.count(v) || list.size() < 3) continue;
    bool frozen = false;
    double width = 1;
    for (int h : list) {
      frozen = frozen || (*works)[h].frozen;
      width = std::max(width, StrokeWidth((*works)[h]));
    }
    if (frozen || width <= kMinInkJunctionWidthPx) continue;
    const Work& first = (*works)[list.front()];
    const Vec2 shared = first.start_node == v ? first.curve.front() : first.curve.back();
    const Vec2 node = graph.nodes[v].position;
    InkWindow window =
        WindowAround(ink, node, width, *works, std::set<int>(list.begin(), list.end()));
    auto drawn_at = [&](const Vec2& p, bool commit) {
      std::vector<std::pair<Bezier, double>> drawn;
      for (int h : list) {
        Work& w = (*works)[h];
        const Vec2 fs = w.start_node == v ? p : w.curve.front();
        const Vec2 fe = w.end_node == v ? p : w.curve.back();
        Bezier c = FitPoints(w.pts, w.w, w.t, w.degree, &fs, &fe, nullptr);
        if (commit) w.curve = c;
        drawn.push_back({std::move(c), StrokeWidth(w)});
      }
      return drawn;
    };
    auto fit = [&](const Vec2& p, bool commit) { return window.Mismatch(drawn_at(p, commit)); };
    window.FitWidths(drawn_at(shared, false));
    // The joint fit's point can lie far off when the data near it is
    // trimmed; the skeleton's node is a second start.
    Vec2 best_p = node;
    double best = fit(node, false);
    if ((shared - node).norm() <= width) {
      const double m = fit(shared, false);
      if (m < best) best = m, best_p = shared;
    }
    for (double step = std::max(1.0, 0.5 * width); step >= 0.25; step *= 0.5) {
      for (bool moved = true; moved;) {
        moved = false;
        for (const Vec2& d : {Vec2(step, 0), Vec2(-step, 0), Vec2(0, step), Vec2(0, -step)}) {
          const Vec2 p = best_p + d;
          if ((p - node).norm() > width) continue;
          const double m = fit(p, false);
          if (m < best - 1e-9) {
            best = m;
            best_p = p;
            moved = true;
          }
        }
      }
    }
    fit(best_p, true);
  }
}

// Constraint 2 of 4.2.3: ends at a node that another curve passes through
// are placed on that curve: at its point nearest where the strokes meet
// (JunctionPoints) when that is known, else at the t minimizing their
// fitting error.
void AttachTJunctions(const TopoGraph& graph, const std::map<int, Vec2>& meet,
                      const cv::Mat& ink, std::vector<Work>* works) {
  std::map<int, std::vector<std::pair<int, int>>> ends;  // node -> (curve, 0/1)
  std::map<int, std::vector<int>> passing;               // node -> curves
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    ends[w.start_node].push_back({static_cast<int>(h), 0});
    ends[w.end_node].push_back({static_cast<int>(h), 1});
  }
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    for (int joint : w.joints) passing[joint].push_back(static_cast<int>(h));
  }
  for (const auto& [v, list] : ends) {
    auto it = passing.find(v);
    if (it == passing.end()) continue;
    std::vector<std::pair<int, int>> movable;
    for (const auto& e : list) {
      if (!(*works)[e.first].frozen && e.first != it->second.front()) movable.push_back(e);
    }
    if (movable.empty()) continue;
    const Bezier host = (*works)[it->second.front()].curve;
    const auto m = meet.find(v);
    const double t0 = NearestParameter(host, m != meet.end() ? m->second : graph.nodes[v].position);
    // Each candidate point pins the moving ends; the other end of each
    // moving curve stays where the joint solve put it.
    auto cost = [&](double t, bool commit) {
      const Vec2 p = host.Eval(t);
      double total = 0;
      for (const auto& [h, which] : movable) {
        Work& w = (*works)[h];
        const Vec2 other = which == 0 ? w.curve.back() : w.curve.front();
        const Vec2* fs = which == 0 ? &p : &other;
        const Vec2* fe = which == 0 ? &other : &p;
        double sse = 0;
        const Bezier c = FitPoints(w.pts, w.w, w.t, w.degree, fs, fe, &sse);
        total += sse;
        if (commit) w.curve = c;
      }
      return total;
    };
    const int host_index = it->second.front();
    double width = StrokeWidth((*works)[host_index]);
    for (const auto& e : movable) width = std::max(width, StrokeWidth((*works)[e.first]));
    if (!ink.empty() && width > kMinInkJunctionWidthPx) {
      const double speed = std::max(1e-6, host.Derivative(t0).norm());
      const double span = std::max(3.0, 0.75 * width) / speed;
      std::set<int> moving;
      for (const auto& e : movable) moving.insert(e.first);
      InkWindow window = WindowAround(ink, host.Eval(t0), width, *works, moving);
      auto drawn_at = [&](double t) {
        const Vec2 p = host.Eval(std::clamp(t, 0.0, 1.0));
        std::vector<std::pair<Bezier, double>> drawn;
        for (const auto& [h, which] : movable) {
          const Work& w = (*works)[h];
          const Vec2 other = which == 0 ? w.curve.back() : w.curve.front();
          const Vec2* fs = which == 0 ? &p : &other;
          const Vec2* fe = which == 0 ? &other : &p;
          drawn.push_back({FitPoints(w.pts, w.w, w.t, w.degree, fs, fe, nullptr), StrokeWidth(w)});
        }
        return drawn;
      };
      auto mismatch = [&](double t) { return window.Mismatch(drawn_at(t)); };
      window.FitWidths(drawn_at(t0));
      constexpr int kGrid = 12;
      double best_t = t0, best = mismatch(t0);
      for (int k = 0; k <= kGrid; ++k) {
        const double t = t0 - span + 2 * span * k / kGrid;
        const double v = mismatch(t);
        if (v < best) best = v, best_t = t;
      }
      double refined_min = 0;
      const double refined = GoldenSection(mismatch, best_t - 2 * span / kGrid,
                                           best_t + 2 * span / kGrid, 12, &refined_min);
      cost(std::clamp(refined_min < best ? refined : best_t, 0.0, 1.0), true);
      continue;
    }
    if (m != meet.end()) {
      cost(t0, true);
      continue;
    }
    const double t = GoldenSection([&](double u) { return cost(u, false); },
                                   std::max(0.0, t0 - 0.15), std::min(1.0, t0 + 0.15), 30,
                                   nullptr);
    cost(t, true);
  }
}

// Residual of one pixel against a cubic whose control points are blocks.
struct PixelResidual {
  PixelResidual(const Vec2& p, double w, double t, int degree)
      : p_(p), sw_(std::sqrt(w)), t_(t), d_(degree) {}
  template <typename T>
  bool operator()(const T* c0, const T* c1, const T* c2, const T* c3, T* r) const {
    double b[4];
    Basis(d_, t_, b);
    const T* c[4] = {c0, c1, c2, c3};
    T x = T(0), y = T(0);
    for (int k = 0; k <= d_; ++k) {
      x += b[k] * c[k][0];
      y += b[k] * c[k][1];
    }
    r[0] = sw_ * (x - p_.x());
    r[1] = sw_ * (y - p_.y());
    return true;
  }
  Vec2 p_;
  double sw_, t_;
  int d_;
};

// sin of the angle between the incoming tangent (a - s) and outgoing (s - b):
// zero when a, s and b are collinear with s between them.
struct CollinearResidual {
  explicit CollinearResidual(double weight) : weight_(weight) {}
  template <typename T>
  bool operator()(const T* a, const T* s, const T* b, T* r) const {
    const T ux = s[0] - a[0], uy = s[1] - a[1];
    const T vx = b[0] - s[0], vy = b[1] - s[1];
    const T nu = ceres::sqrt(ux * ux + uy * uy + T(1e-12));
    const T nv = ceres::sqrt(vx * vx + vy * vy + T(1e-12));
    r[0] = weight_ * (ux * vy - uy * vx) / (nu * nv);
    return true;
  }
  double weight_;
};

void AlignTangents(std::vector<Work>* works, double max_angle_deg) {
  std::map<int, std::vector<std::pair<int, int>>> ends;
  for (size_t h = 0; h < works->size(); ++h) {
    const Work& w = (*works)[h];
    ends[w.start_node].push_back({static_cast<int>(h), 0});
    ends[w.end_node].push_back({static_cast<int>(h), 1});
  }
  // Ends put on a passing curve (T-junctions) stay there.
  std::set<int> joints;
  for (const Work& w : *works) {
    joints.insert(w.joints.begin(), w.joints.end());
  }
  const double cos_limit = std::cos(max_angle_deg * M_PI / 180);
  for (const auto& [v, list] : ends) {
    if (list.size() != 2 || joints.count(v)) continue;
    const auto [h1, e1] = list[0];
    const auto [h2, e2] = list[1];
    if (h1 == h2) continue;
    Work& w1 = (*works)[h1];
    Work& w2 = (*works)[h2];
    if (w1.frozen || w2.frozen || w1.degree < 2 || w2.degree < 2) continue;
    auto inner = [](const Work& w, int end) {
      const auto& c = w.curve.control_points();
      return end == 0 ? c[1] : c[c.size() - 2];
    };
    const Vec2 s = e1 == 0 ? w1.curve.front() : w1.curve.back();
    const Vec2 u = (s - inner(w1, e1)).normalized();
    const Vec2 t = (inner(w2, e2) - s).normalized();
    if (u.dot(t) < cos_limit) continue;  // a real corner
    // Control points as blocks; the far ends stay fixed (connectivity
    // elsewhere), the shared point and inner points move.
    std::vector<std::array<double, 2>> c1, c2;
    const Bezier cubic1 = w1.curve.ToCubic(), cubic2 = w2.curve.ToCubic();
    for (const auto& p : cubic1.control_points()) c1.push_back({p.x(), p.y()});
    for (const auto& p : cubic2.control_points()) c2.push_back({p.x(), p.y()});
    const int s1 = e1 == 0 ? 0 : 3, s2 = e2 == 0 ? 0 : 3;
    c2[s2] = c1[s1];  // one shared block
    ceres::Problem problem;
    auto add = [&](const Work& w, std::vector<std::array<double, 2>>& c, double* shared, int si) {
      double* blocks[4];
      for (int k = 0; k < 4; ++k) blocks[k] = k == si ? shared : c[k].data();
      for (size_t i = 0; i < w.pts.size(); ++i) {
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PixelResidual, 2, 2, 2, 2, 2>(
                new PixelResidual(w.pts[i], w.w[i], w.t[i], 3)),
            nullptr, blocks[0], blocks[1], blocks[2], blocks[3]);
      }
      problem.SetParameterBlockConstant(c[3 - si].data());
    };
    double* shared = c1[s1].data();
    add(w1, c1, shared, s1);
    add(w2, c2, shared, s2);
    double weight = 0;
    for (double x : w1.w) weight += x;
    for (double x : w2.w) weight += x;
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CollinearResidual, 1, 2, 2, 2>(
            new CollinearResidual(1000 * std::sqrt(weight))),
        nullptr, c1[s1 == 0 ? 1 : 2].data(), shared, c2[s2 == 0 ? 1 : 2].data());
    ceres::Solver::Options options;
    options.max_num_iterations = 100;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) continue;
    auto to_curve = [](const std::vector<std::array<double, 2>>& c, const double* sh, int si) {
      std::vector<Vec2> pts;
      for (int k = 0; k < 4; ++k) pts.emplace_back(k == si ? sh[0] : c[k][0], k == si ? sh[1] : c[k][1]);
      return Bezier(pts);
    };
    w1.curve = to_curve(c1, shared, s1);
    w2.curve = to_curve(c2, shared, s2);
    w1.degree = w2.degree = 3;
  }
}

}  // namespace

Status FinalizeOptions::Check() const {
  std::ostringstream err;
  if (reparametrize_iterations < 0) {
    err << "FinalizeOptions.reparametrize_iterations = " << reparametrize_iterations
        << " must be >= 0";
  } else if (!(tangent_angle_deg > 0 && tangent_angle_deg < 90)) {
    err << "FinalizeOptions.tangent_angle_deg = " << tangent_angle_deg << " must be in (0, 90)";
  } else if (!(min_curve_length_px >= 0)) {
    err << "FinalizeOptions.min_curve_length_px = " << min_curve_length_px << " must be >= 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

std::vector<FinalCurve> FinalizeCurves(const TopoGraph& graph,
                                       const std::vector<HyperEdge>& hyperedges,
                                       const std::vector<bool>& frozen_edge,
                                       const std::vector<Bezier>& initial_curves,
                                       double max_thickness_px,
                                       const FinalizeOptions& options, const cv::Mat& ink) {
  std::vector<Work> works(hyperedges.size());
  for (size_t h = 0; h < hyperedges.size(); ++h) {
    Work& w = works[h];
    Gather(graph, hyperedges[h], max_thickness_px, &w);
    w.degree = hyperedges[h].degree;
    for (int e : w.segments) w.frozen = w.frozen || frozen_edge[e];
    if (w.frozen && w.segments.size() == 1) {
      // A frozen segment keeps its initial curve, oriented like the hyperedge.
      Bezier c = initial_curves[w.segments[0]];
      if (hyperedges[h].edges[0].reversed) {
        std::vector<Vec2> p = c.control_points();
        std::reverse(p.begin(), p.end());
        c = Bezier(p);
      }
      w.curve = c;
      w.degree = c.degree();
      w.t = ChordLengthParameters(w.pts);
      continue;
    }
    Refit(&w, options.reparametrize_iterations, nullptr, nullptr);
  }
  if (options.connect_ends) {
    for (int pass = 0; pass < 2; ++pass) {
      SolveShared(&works);
      for (Work& w : works) {
        if (!w.frozen) Reparametrize(w.curve, w.pts, &w.t);
      }
    }
    SolveShared(&works);
  }
  std::set<int> passed;  // nodes some curve passes through
  for (const Work& w : works) passed.insert(w.joints.begin(), w.joints.end());
  std::map<int, Vec2> meet;
  if (options.connect_ends && options.meet_at_junctions) {
    meet = JunctionPoints(graph, works);
    PinJunctionEnds(meet, passed, &works);
  }
  const cv::Mat no_ink;
  const cv::Mat& junction_ink = options.junctions_to_ink ? ink : no_ink;
  if (!junction_ink.empty()) InkWidths(junction_ink, &works);
  if (!junction_ink.empty() && options.connect_ends) {
    EndJunctionsToInk(graph, junction_ink, passed, &works);
  }
  if (options.attach_t_junctions) AttachTJunctions(graph, meet, junction_ink, &works);
  if (options.tangent_continuity) AlignTangents(&works, options.tangent_angle_deg);

  std::vector<FinalCurve> out;
  for (const Work& w : works) {
    if (!w.frozen && w.curve.Length() < options.min_curve_length_px) continue;
    FinalCurve& f = out.emplace_back();
    f.curve = w.curve;
    f.segments = w.segments;
    f.frozen = w.frozen;
    f.free_start = w.start_node >= 0 && graph.nodes[w.start_node].degree == 1;
    f.free_end = w.end_node >= 0 && graph.nodes[w.end_node].degree == 1;
  }
  return out;
}

}  // namespace parsimony::models::sketch
