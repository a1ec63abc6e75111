// ---------------------------------------------------------------------------
// Fitting (thesis 4.1.1, eq. 4.1) and recursive edge splitting.
// ---------------------------------------------------------------------------
#include "models/sketch/fit.h"

#include <algorithm>
#include <cmath>
#include <deque>

#include <Eigen/Dense>
#include <glog/logging.h>

namespace parsimony::models::sketch {
namespace {

// kBernstein[d][k][j]: coefficient of u^j in the Bernstein polynomial
// B_k^d(u) = C(d, k) u^k (1 - u)^(d - k).
struct BernsteinTable {
  double c[4][4][4] = {};
  BernsteinTable() {
    const double binom[4][4] = {{1, 0, 0, 0}, {1, 1, 0, 0}, {1, 2, 1, 0}, {1, 3, 3, 1}};
    for (int d = 0; d <= 3; ++d) {
      for (int k = 0; k <= d; ++k) {
        for (int i = 0; i <= d - k; ++i) {
          c[d][k][k + i] = binom[d][k] * binom[d - k][i] * ((i % 2) ? -1.0 : 1.0);
        }
      }
    }
  }
};
const BernsteinTable kBernstein;

constexpr double kBinom[7][7] = {
    {1, 0, 0, 0, 0, 0, 0},     {1, 1, 0, 0, 0, 0, 0},      {1, 2, 1, 0, 0, 0, 0},
    {1, 3, 3, 1, 0, 0, 0},     {1, 4, 6, 4, 1, 0, 0},      {1, 5, 10, 10, 5, 1, 0},
    {1, 6, 15, 20, 15, 6, 1}};

// Power sums of a hyperedge in its global parameter t in [0, 1].
struct PowerSums {
  double s[7] = {};   // sum w t^n
  Vec2 p[4];          // sum w t^n p
  double q = 0;       // sum w |p|^2
  int count = 0;
  double length = 0;
};

PowerSums SumsOf(const std::vector<OrientedEdge>& edges,
                 const std::vector<EdgeMoments>& moments, int max_degree) {
  PowerSums sums;
  for (auto& v : sums.p) v.setZero();
  double total = 0;
  for (const OrientedEdge& e : edges) total += moments[e.edge].length_px;
  sums.length = total;
  const int max_n = 2 * max_degree;
  double offset = 0;
  for (const OrientedEdge& e : edges) {
    const EdgeMoments& m = moments[e.edge];
    const double a = total > 0 ? offset / total : 0.0;
    const double b = total > 0 ? m.length_px / total : 0.0;
    offset += m.length_px;
    // t = alpha + beta * s with s the edge's own normalized arc length.
    const double alpha = e.reversed ? a + b : a;
    const double beta = e.reversed ? -b : b;
    double apow[7], bpow[7];
    apow[0] = bpow[0] = 1;
    for (int i = 1; i <= max_n; ++i) {
      apow[i] = apow[i - 1] * alpha;
      bpow[i] = bpow[i - 1] * beta;
    }
    for (int n = 0; n <= max_n; ++n) {
      double acc = 0;
      for (int i = 0; i <= n; ++i) acc += kBinom[n][i] * apow[n - i] * bpow[i] * m.m[i];
      sums.s[n] += acc;
    }
    for (int n = 0; n <= max_degree; ++n) {
      Vec2 acc = Vec2::Zero();
      for (int i = 0; i <= n; ++i) acc += (kBinom[n][i] * apow[n - i] * bpow[i]) * m.mp[i];
      sums.p[n] += acc;
    }
    sums.q += m.q;
    sums.count += m.count;
  }
  return sums;
}

// The N×N top-left system of a·x = rhs by LDLT; false when it is not
// clearly positive definite (a degree too high for the pixels).
template <int N>
bool SolveFixed(const Eigen::Matrix4d& a, const Eigen::Matrix<double, 4, 2>& rhs,
                Eigen::Matrix<double, 4, 2>* x) {
  const Eigen::LDLT<Eigen::Matrix<double, N, N>> ldlt(a.template topLeftCorner<N, N>());
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Matrix<double, N, 1> diag = ldlt.vectorD();
  if (diag.minCoeff() <= 1e-12 * std::max(1e-300, diag.maxCoeff())) return false;
  // Column by column: a matrix right-hand side takes Eigen's general
  // triangular solver, a vector its fixed-size one.
  for (int col = 0; col < 2; ++col) {
    const Eigen::Matrix<double, N, 1> b = rhs.template block<N, 1>(0, col);
    x->template block<N, 1>(0, col) = ldlt.solve(b);
  }
  return true;
}

// Solves the degree-d normal equations from power sums. Returns false when
// the system is degenerate.
bool SolveFromSums(const PowerSums& sums, int d, std::array<Vec2, 4>* control,
                   double* sse) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 2> rhs = Eigen::Matrix<double, 4, 2>::Zero();
  const auto& c = kBernstein.c[d];
  for (int k = 0; k <= d; ++k) {
    for (int l = 0; l <= d; ++l) {
      double v = 0;
      for (int i = k; i <= d; ++i) {
        if (c[k][i] == 0) continue;
        for (int j = l; j <= d; ++j) v += c[k][i] * c[l][j] * sums.s[i + j];
      }
      a(k, l) = v;
    }
    Vec2 r = Vec2::Zero();
    for (int i = k; i <= d; ++i) r += c[k][i] * sums.p[i];
    rhs.row(k) = r.transpose();
  }
  const int n = d + 1;
  if (sums.count < n) return false;
  // Fixed sizes: this runs for every proposal of the sketch chain, and a
  // dynamic LDLT's heap allocations were a third of its time.
  Eigen::Matrix<double, 4, 2> x;
  bool solved = false;
  switch (n) {
    case 2: solved = SolveFixed<2>(a, rhs, &x); break;
    case 3: solved = SolveFixed<3>(a, rhs, &x); break;
    case 4: solved = SolveFixed<4>(a, rhs, &x); break;
    default: return false;
  }
  if (!solved) return false;
  double err = sums.q;
  for (int k = 0; k < n; ++k) {
    (*control)[k] = x.row(k).transpose();
    err -= 2 * (*control)[k].dot(rhs.row(k).transpose());
  }
  for (int k = 0; k < n; ++k) {
    for (int l = 0; l < n; ++l) err += a(k, l) * (*control)[k].dot((*control)[l]);
  }
  *sse = std::max(0.0, err);
  return true;
}

Bezier Elevate(const std::array<Vec2, 4>& c, int from, int to) {
  std::vector<Vec2> pts(c.begin(), c.begin() + from + 1);
  if (from == 0) pts.push_back(pts[0]);
  Bezier b(pts);
  if (to == b.degree()) return b;
  if (to == 3) return b.ToCubic();
  // 1 -> 2
  return Bezier({pts[0], (pts[0] + pts[1]) / 2, pts[1]});
}

}  // namespace

double PixelWeight(double thickness_px, double max_thickness_px) {
  if (max_thickness_px <= 0) return 1.0;
  return 1.0 - 0.5 * std::clamp(thickness_px / max_thickness_px, 0.0, 1.0);
}

std::vector<double> JunctionTrimWeights(const TopoGraph& graph, int e) {
  const TopoGraph::Edge& edge = graph.edges[e];
  const auto& pts = edge.pixels.points;
  const int n = static_cast<int>(pts.size());
  std::vector<double> w(n, 1.0);
  const int max_trim = static_cast<int>(0.4 * n);
  for (int end = 0; end < 2; ++end) {
    const int node = end == 0 ? edge.from : edge.to;
    if (graph.nodes[node].degree < 3) continue;
    const int first = end == 0 ? 0 : n - 1;
    const double radius = std::max(2.0, edge.pixels.thickness[first]);
    const Vec2 centre = graph.nodes[node].position;
    for (int k = 0; k < max_trim; ++k) {
      const int i = end == 0 ? k : n - 1 - k;
      if ((pts[i] - centre).norm() > radius) break;
      w[i] = 0;
    }
  }
  return w;
}

EdgeMoments ComputeMoments(const PixelChain& chain, double max_thickness_px,
                           const std::vector<double>& multipliers) {
  EdgeMoments m;
  for (auto& v : m.mp) v.setZero();
  const std::vector<double> s = ChordLengthParameters(chain.points);
  double length = 0;
  for (size_t i = 1; i < chain.points.size(); ++i) {
    length += (chain.points[i] - chain.points[i - 1]).norm();
  }
  m.length_px = length;
  for (size_t i = 0; i < chain.points.size(); ++i) {
    const double w = PixelWeight(chain.thickness[i], max_thickness_px) *
                     (multipliers.empty() ? 1.0 : multipliers[i]);
    const Vec2& p = chain.points[i];
    double sp = 1;
    for (int j = 0; j <= 6; ++j) {
      m.m[j] += w * sp;
      if (j <= 3) m.mp[j] += (w * sp) * p;
      sp *= s[i];
    }
    m.q += w * p.squaredNorm();
  }
  m.count = static_cast<int>(chain.points.size());
  return m;
}

ChainFit FitFromMoments(const std::vector<OrientedEdge>& edges,
                        const std::vector<EdgeMoments>& moments, int degree) {
  CHECK(degree >= 1 && degree <= 3);
  const PowerSums sums = SumsOf(edges, moments, degree);
  ChainFit fit;
  fit.weight = sums.s[0];
  fit.count = sums.count;
  std::array<Vec2, 4> control;
  for (int d = degree; d >= 1; --d) {
    double sse = 0;
    if (SolveFromSums(sums, d, &control, &sse)) {
      fit.curve = Elevate(control, d, degree);
      fit.sse = sse;
      return fit;
    }
  }
  // All pixels at one place: a point.
  control[0] = sums.s[0] > 0 ? Vec2(sums.p[0] / sums.s[0]) : Vec2::Zero();
  fit.curve = Elevate(control, 0, degree);
  fit.sse = std::max(0.0, sums.q - sums.s[0] * control[0].squaredNorm());
  return fit;
}

void FitErrorsAllDegrees(const std::vector<OrientedEdge>& edges,
                         const std::vector<EdgeMoments>& moments,
                         std::array<double, 4>* errors) {
  const PowerSums sums = SumsOf(edges, moments, 3);
  std::array<Vec2, 4> control;
  double fallback = -1;
  for (int d = 1; d <= 3; ++d) {
    double sse = 0;
    if (SolveFromSums(sums, d, &control, &sse)) {
      fallback = sse;
    } else if (fallback >= 0) {
      sse = fallback;  // the lower degree's fit, elevated
    } else {
      const Vec2 mean = sums.s[0] > 0 ? Vec2(sums.p[0] / sums.s[0]) : Vec2::Zero();
      sse = std::max(0.0, sums.q - sums.s[0] * mean.squaredNorm());
    }
    (*errors)[d] = sums.s[0] > 0 ? sse / sums.s[0] : 0.0;
  }
  (*errors)[0] = 0;
}

std::vector<double> ChordLengthParameters(const std::vector<Vec2>& points) {
  std::vector<double> t(points.size(), 0.0);
  for (size_t i = 1; i < points.size(); ++i) {
    t[i] = t[i - 1] + (points[i] - points[i - 1]).norm();
  }
  if (!t.empty() && t.back() > 0) {
    const double total = t.back();
    for (double& v : t) v /= total;
  }
  return t;
}

Bezier FitPoints(const std::vector<Vec2>& points, const std::vector<double>& weights,
                 const std::vector<double>& t, int degree, const Vec2* fix_start,
                 const Vec2* fix_end, double* sse) {
  CHECK(degree >= 1 && degree <= 3);
  CHECK_EQ(points.size(), t.size());
  CHECK_EQ(points.size(), weights.size());
  const int n = degree + 1;
  const auto& c = kBernstein.c[degree];
  auto basis = [&](double u, double* out) {
    for (int k = 0; k < n; ++k) {
      double v = 0, up = 1;
      for (int j = 0; j <= degree; ++j) {
        v += c[k][j] * up;
        up *= u;
      }
      out[k] = v;
    }
  };
  // Unknowns: the control points that are not fixed.
  std::vector<int> free_index;
  for (int k = 0; k < n; ++k) {
    if ((k == 0 && fix_start) || (k == degree && fix_end)) continue;
    free_index.push_back(k);
  }
  std::vector<Vec2> control(n, Vec2::Zero());
  if (fix_start) control[0] = *fix_start;
  if (fix_end) control[degree] = *fix_end;
  const int m = static_cast<int>(free_index.size());
  if (m > 0) {
    Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(m, m);
    Eigen::MatrixXd atb = Eigen::MatrixXd::Zero(m, 2);
    double b[4];
    for (size_t i = 0; i < points.size(); ++i) {
      basis(t[i], b);
      Vec2 target = points[i];
      if (fix_start) target -= b[0] * *fix_start;
      if (fix_end) target -= b[degree] * *fix_end;
      for (int r = 0; r < m; ++r) {
        const double br = b[free_index[r]] * weights[i];
        for (int s = 0; s < m; ++s) ata(r, s) += br * b[free_index[s]];
        atb(r, 0) += br * target.x();
        atb(r, 1) += br * target.y();
      }
    }
    // A tiny ridge keeps short or straight chains solvable; it only matters
    // where the data do not determine a control point.
    const double ridge = 1e-9 * std::max(1e-12, ata.trace());
    Eigen::MatrixXd reg = ata;
    for (int r = 0; r < m; ++r) reg(r, r) += ridge;
    // The ridge pulls toward the chord, not toward the origin.
    const Vec2 p0 = fix_start ? *fix_start : points.front();
    const Vec2 p1 = fix_end ? *fix_end : points.back();
    for (int r = 0; r < m; ++r) {
      const Vec2 prior = p0 + (p1 - p0) * (static_cast<double>(free_index[r]) / degree);
      atb(r, 0) += ridge * prior.x();
      atb(r, 1) += ridge * prior.y();
    }
    const Eigen::MatrixXd x = reg.ldlt().solve(atb);
    for (int r = 0; r < m; ++r) control[free_index[r]] = Vec2(x(r, 0), x(r, 1));
  }
  Bezier curve(control);
  if (sse) {
    double e = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      e += weights[i] * (curve.Eval(t[i]) - points[i]).squaredNorm();
    }
    *sse = e;
  }
  return curve;
}

void Reparametrize(const Bezier& curve, const std::vector<Vec2>& points,
                   std::vector<double>* t) {
  const int d = curve.degree();
  std::vector<Vec2> deriv2;
  // Second-derivative control points for the Newton step.
  const auto& p = curve.control_points();
  for (int i = 0; i + 2 <= d; ++i) deriv2.push_back(d * (d - 1) * (p[i + 2] - 2 * p[i + 1] + p[i]));
  for (size_t i = 0; i < points.size(); ++i) {
    double u = (*t)[i];
    const Vec2 diff = curve.Eval(u) - points[i];
    const Vec2 d1 = curve.Derivative(u);
    Vec2 d2 = Vec2::Zero();
    if (deriv2.size() == 1) {
      d2 = deriv2[0];
    } else if (deriv2.size() == 2) {
      d2 = (1 - u) * deriv2[0] + u * deriv2[1];
    }
    const double num = diff.dot(d1);
    const double den = d1.squaredNorm() + diff.dot(d2);
    if (std::fabs(den) > 1e-12) u -= num / den;
    (*t)[i] = std::clamp(u, 0.0, 1.0);
  }
  // Parameters stay ordered along the chain, and the chain's ends stay the
  // curve's ends: otherwise the fit may slide along an extension of itself
  // and overshoot the drawn line.
  if (!t->empty()) {
    t->front() = 0;
    t->back() = 1;
  }
  for (size_t i = 1; i < t->size(); ++i) (*t)[i] = std::max((*t)[i], (*t)[i - 1]);
}

namespace {

double CubicSse(const std::vector<Vec2>& pts, const std::vector<double>& w, size_t lo,
                size_t hi) {
  std::vector<Vec2> p(pts.begin() + lo, pts.begin() + hi + 1);
  std::vector<double> ww(w.begin() + lo, w.begin() + hi + 1);
  double sse = 0;
  FitPoints(p, ww, ChordLengthParameters(p), 3, nullptr, nullptr, &sse);
  return sse;
}

}  // namespace

namespace {

// Splits edge e at pixel index k: a new node there; the edge keeps its
// first part, the new edge (last in graph->edges) takes the rest.
void SplitEdgeAt(int e, size_t k, TopoGraph* graph) {
  const PixelChain& chain = graph->edges[e].pixels;
  TopoGraph::Node node;
  node.position = chain.points[k];
  node.degree = 2;
  graph->nodes.push_back(node);
  const int v = static_cast<int>(graph->nodes.size()) - 1;
  TopoGraph::Edge right;
  right.from = v;
  right.to = graph->edges[e].to;
  right.pixels.points.assign(chain.points.begin() + k, chain.points.end());
  right.pixels.thickness.assign(chain.thickness.begin() + k, chain.thickness.end());
  TopoGraph::Edge& left = graph->edges[e];
  left.to = v;
  left.pixels.points.resize(k + 1);
  left.pixels.thickness.resize(k + 1);
  graph->edges.push_back(std::move(right));
}

}  // namespace

int SplitAtCorners(const SplitOptions& options, TopoGraph* graph) {
  if (options.corner_angle_deg <= 0) return 0;
  const double cos_max = std::cos(options.corner_angle_deg * M_PI / 180);
  int splits = 0;
  const size_t num_edges = graph->edges.size();
  for (size_t e = 0; e < num_edges; ++e) {
    const PixelChain& chain = graph->edges[e].pixels;
    const long n = static_cast<long>(chain.points.size());
    // A closed loop's chain starts and ends at its node: its turns are
    // measured around it, the node's too.
    const bool loop = graph->edges[e].from == graph->edges[e].to && n > 4 &&
                      (chain.points.front() - chain.points.back()).norm() < 1.5;
    const long period = n - 1;
    auto wrap = [&](long i) { return loop ? ((i % period) + period) % period : i; };
    auto at = [&](long i) -> const Vec2& { return chain.points[wrap(i)]; };
    // The turn at i between the chords to the pixels `reach` away on either
    // side: a stroke's skeleton wobbles within its width, so the chords
    // reach past it.
    std::vector<double> turn(n, 1.0);  // cosine; 1 = straight
    std::vector<long> reach(n, 0);
    for (long i = 0; i < n; ++i) {
      const long k = std::max<long>(options.min_pixels,
                                    std::lround(1.5 * chain.thickness[i]));
      reach[i] = k;
      // The turn (an angle) at the reach and at twice it. A corner turns
      // within a short stretch, so the wider chords see about the same
      // turn, and they see it in full where a thin line's skeleton
      // rounds the corner over more than the reach (a 50 degree turn of a
      // 2 px line measures 40 at the reach); an arc keeps turning, about
      // twice as much at twice the reach, and is not a corner.
      double angle[2] = {0, 0};
      for (int scale = 1; scale <= 2; ++scale) {
        const long ks = scale * k;
        if (!loop && (i - ks < 0 || i + ks >= n)) break;
        if (loop && 2 * ks >= period) break;
        const Vec2 u = at(i) - at(i - ks);
        const Vec2 v = at(i + ks) - at(i);
        if (u.norm() < 1e-9 || v.norm() < 1e-9) break;
        angle[scale - 1] = std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
      }
      if (angle[1] > 1.5 * angle[0]) continue;
      turn[i] = std::cos(std::max(angle[0], angle[1]));
    }
    // Corners: the sharpest turn of each run sharper than the bound, at
    // least a reach from the chain's ends and from each other.
    std::vector<size_t> corners;
    const long last = loop ? period : n;  // a loop's last pixel is its first
    bool node_is_corner = false;
    for (long i = 0; i < last; ++i) {
      if (turn[i] > cos_max) continue;
      bool sharpest = true;
      for (long j = i - reach[i]; j <= i + reach[i]; ++j) {
        const long jj = wrap(j);
        if (jj < 0 || jj >= last) continue;
        if (turn[jj] < turn[i] || (turn[jj] == turn[i] && jj < i)) sharpest = false;
      }
      if (!sharpest) continue;
      if (i < options.min_pixels || i > n - 1 - options.min_pixels) {
        // Within a few pixels of a loop's node: the node is the corner.
        node_is_corner = node_is_corner || loop;
        continue;
      }
      if (!corners.empty() && i - static_cast<long>(corners.back()) < reach[i]) continue;
      corners.push_back(static_cast<size_t>(i));
    }
    // A loop turning sharply at its own node needs no split there.
    if (node_is_corner) graph->nodes[graph->edges[e].from].corner = true;
    // From the last, so that earlier indices stay valid in edge e.
    for (auto it = corners.rbegin(); it != corners.rend(); ++it) {
      SplitEdgeAt(static_cast<int>(e), *it, graph);
      graph->nodes.back().corner = true;
      ++splits;
    }
  }
  return splits;
}

int SplitEdges(const SplitOptions& options, double max_thickness_px, TopoGraph* graph) {
  std::deque<int> queue;
  for (size_t e = 0; e < graph->edges.size(); ++e) queue.push_back(static_cast<int>(e));
  int splits = 0;
  while (!queue.empty()) {
    const int e = queue.front();
    queue.pop_front();
    const PixelChain& chain = graph->edges[e].pixels;
    const size_t n = chain.points.size();
    if (n < static_cast<size_t>(2 * options.min_pixels + 1)) continue;
    std::vector<double> w(n);
    double wsum = 0;
    for (size_t i = 0; i < n; ++i) {
      w[i] = PixelWeight(chain.thickness[i], max_thickness_px);
      wsum += w[i];
    }
    const double sse = CubicSse(chain.points, w, 0, n - 1);
    if (std::sqrt(sse / wsum) <= options.max_rms_px) continue;
    // Coarse-to-fine search of the split index minimizing the two fits'
    // summed error: 16 samples, then halving steps around the best.
    const size_t lo = options.min_pixels, hi = n - 1 - options.min_pixels;
    auto cost = [&](size_t k) {
      return CubicSse(chain.points, w, 0, k) + CubicSse(chain.points, w, k, n - 1);
    };
    size_t best = lo;
    double best_cost = cost(lo);
    const size_t step0 = std::max<size_t>(1, (hi - lo) / 16);
    for (size_t k = lo + step0; k <= hi; k += step0) {
      const double c = cost(k);
      if (c < best_cost) {
        best_cost = c;
        best = k;
      }
    }
    for (size_t step = step0 / 2; step >= 1; step /= 2) {
      for (long k : {static_cast<long>(best) - static_cast<long>(step),
                     static_cast<long>(best) + static_cast<long>(step)}) {
        if (k < static_cast<long>(lo) || k > static_cast<long>(hi)) continue;
        const double c = cost(static_cast<size_t>(k));
        if (c < best_cost) {
          best_cost = c;
          best = static_cast<size_t>(k);
        }
      }
    }
    SplitEdgeAt(e, best, graph);
    queue.push_back(e);
    queue.push_back(static_cast<int>(graph->edges.size()) - 1);
    ++splits;
  }
  return splits;
}

}  // namespace parsimony::models::sketch
