#include "models/clipart/layer.h"

#include <array>
#include <cmath>
#include <memory>

#include <ceres/ceres.h>
#include <Eigen/Dense>
#include <glog/logging.h>

namespace parsimony::models::clipart {
namespace {

// Colour and opacity of a layer's parameters at normalized (qx, qy), not
// clamped: the fits keep them in [0, 1] with penalty residuals instead, so
// that the gradient the SVG draws between its two stops is the one fitted
// (a fit free to saturate a channel would paint outside the range, which
// the 2-stop gradient cannot show).
template <typename T>
void EvalLayer(const T* v, const T& cos_theta, const T& sin_theta, bool opaque, double qx,
               double qy, T* rgb, T* alpha) {
  const T s = cos_theta * qx + sin_theta * qy;
  for (int c = 0; c < 3; ++c) rgb[c] = v[1 + c] + v[4 + c] * s;
  *alpha = opaque ? T(1) : v[7] + v[8] * s;
}

// How far x is outside [0, 1], times the penalty weight.
constexpr double kRangeWeight = 4.0;
template <typename T>
T OutOfRange(const T& x) {
  if (x < T(0)) return -kRangeWeight * x;
  if (x > T(1)) return kRangeWeight * (x - T(1));
  return T(0);
}

// Residuals of one region: its samples against the composite of its stack,
// every layer of the stack a parameter block.
struct StackCost {
  const std::vector<Sample>* samples;
  std::vector<bool> opaque;  // per block
  double weight;

  static constexpr int kMaxStack = 64;
  // Residuals per sample: 3 colour errors, then 4 range penalties per layer.
  int PerSample() const { return 3 + 4 * static_cast<int>(opaque.size()); }

  template <typename T>
  bool operator()(T const* const* blocks, T* residuals) const {
    const int per = PerSample();
    // cos and sin of each orientation once, not per sample.
    T trig[2 * kMaxStack];
    CHECK_LE(opaque.size(), static_cast<size_t>(kMaxStack));
    for (size_t b = 0; b < opaque.size(); ++b) {
      trig[2 * b] = cos(blocks[b][0]);
      trig[2 * b + 1] = sin(blocks[b][0]);
    }
    for (size_t i = 0; i < samples->size(); ++i) {
      const Sample& s = (*samples)[i];
      T* r = residuals + per * i;
      T out[3], rgb[3], a;
      EvalLayer(blocks[0], trig[0], trig[1], true, s.q.x(), s.q.y(), out, &a);
      for (int c = 0; c < 3; ++c) r[3 + c] = OutOfRange(out[c]);
      r[6] = T(0);
      for (size_t b = 1; b < opaque.size(); ++b) {
        EvalLayer(blocks[b], trig[2 * b], trig[2 * b + 1], opaque[b], s.q.x(), s.q.y(), rgb, &a);
        T* p = r + 3 + 4 * b;
        for (int c = 0; c < 3; ++c) p[c] = OutOfRange(rgb[c]);
        p[3] = OutOfRange(a);
        for (int c = 0; c < 3; ++c) out[c] = a * rgb[c] + (T(1) - a) * out[c];
      }
      for (int c = 0; c < 3; ++c) r[c] = weight * (out[c] - s.color[c]);
    }
    return true;
  }
};

// Residuals of a semi-transparent layer over known colours.
struct OverCost {
  const std::vector<Sample>* samples;
  const std::vector<Color>* background;

  static constexpr int kPerSample = 7;  // 3 colour errors, 4 range penalties

  template <typename T>
  bool operator()(const T* v, T* residuals) const {
    const T ct = cos(v[0]), st = sin(v[0]);
    for (size_t i = 0; i < samples->size(); ++i) {
      const Sample& s = (*samples)[i];
      T* r = residuals + kPerSample * i;
      T rgb[3], a;
      EvalLayer(v, ct, st, false, s.q.x(), s.q.y(), rgb, &a);
      for (int c = 0; c < 3; ++c) {
        r[c] = a * rgb[c] + (T(1) - a) * (*background)[i][c] - s.color[c];
        r[3 + c] = OutOfRange(rgb[c]);
      }
      r[6] = OutOfRange(a);
    }
    return true;
  }
};

ceres::Solver::Options SolverOptions(int max_iterations) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = max_iterations;
  o.num_threads = 1;  // the scheduler owns the threads
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.function_tolerance = 1e-7;
  return o;
}

double OverError(const LayerParams& l, const std::vector<Sample>& samples,
                 const std::vector<Color>& background) {
  double e = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const double s = l.S(samples[i].q);
    const double a = l.AlphaAt(s);
    e += (a * l.ColorAt(s) + (1 - a) * background[i] - samples[i].color).squaredNorm();
  }
  return samples.empty() ? 0 : e / samples.size();
}

}  // namespace

double LayerParams::S(const Eigen::Vector2d& q) const {
  return std::cos(v[0]) * q.x() + std::sin(v[0]) * q.y();
}

Color LayerParams::ColorAt(double s) const {
  Color c;
  for (int k = 0; k < 3; ++k) c[k] = std::clamp(v[1 + k] + v[4 + k] * s, 0.0, 1.0);
  return c;
}

double LayerParams::AlphaAt(double s) const {
  return opaque ? 1.0 : std::clamp(v[7] + v[8] * s, 0.0, 1.0);
}

LayerParams LayerParams::Solid(const Color& c) {
  LayerParams l;
  l.v = {0, c[0], c[1], c[2], 0, 0, 0, 1, 0};
  l.opaque = true;
  return l;
}

Color Composite(const std::vector<const LayerParams*>& stack, const Eigen::Vector2d& q) {
  DCHECK(!stack.empty());
  Color out = stack[0]->ColorAt(stack[0]->S(q));
  for (size_t i = 1; i < stack.size(); ++i) {
    const double s = stack[i]->S(q);
    const double a = stack[i]->AlphaAt(s);
    out = a * stack[i]->ColorAt(s) + (1 - a) * out;
  }
  return out;
}

namespace {

// Calls f(i, colour) for the stack's colour at every sample. Each layer's
// orientation cosine and sine are taken once, not once per sample: per
// sample they were a fifth of the polish's time.
template <typename F>
void ForEachComposite(const std::vector<const LayerParams*>& stack,
                      const std::vector<Sample>& samples, F&& f) {
  DCHECK(!stack.empty());
  std::vector<std::array<double, 2>> trig(stack.size());
  for (size_t k = 0; k < stack.size(); ++k) {
    trig[k] = {std::cos(stack[k]->theta()), std::sin(stack[k]->theta())};
  }
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector2d& q = samples[i].q;
    Color out = stack[0]->ColorAt(trig[0][0] * q.x() + trig[0][1] * q.y());
    for (size_t k = 1; k < stack.size(); ++k) {
      const double s = trig[k][0] * q.x() + trig[k][1] * q.y();
      const double a = stack[k]->AlphaAt(s);
      out = a * stack[k]->ColorAt(s) + (1 - a) * out;
    }
    f(i, out);
  }
}

}  // namespace

std::vector<Color> Composite(const std::vector<const LayerParams*>& stack,
                             const std::vector<Sample>& samples) {
  std::vector<Color> out(samples.size());
  ForEachComposite(stack, samples, [&](size_t i, const Color& c) { out[i] = c; });
  return out;
}

double StackError(const std::vector<const LayerParams*>& stack,
                  const std::vector<Sample>& samples) {
  double e = 0;
  ForEachComposite(stack, samples,
                   [&](size_t i, const Color& c) { e += (c - samples[i].color).squaredNorm(); });
  return samples.empty() ? 0 : e / samples.size();
}

LayerParams FitOpaque(const std::vector<Sample>& samples,
                      const std::vector<const LayerParams*>& above) {
  // I = P (c + G q) + Q, with P the transmission of the layers above and Q
  // what they add over black: three weighted linear problems.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Identity() * 1e-9;
  Eigen::Matrix3d atb = Eigen::Matrix3d::Zero();
  for (const Sample& s : samples) {
    double p = 1;
    Color q = Color::Zero();
    for (const LayerParams* l : above) {
      const double t = l->S(s.q), a = l->AlphaAt(t);
      q = a * l->ColorAt(t) + (1 - a) * q;
      p *= 1 - a;
    }
    const Eigen::Vector3d row(p, p * s.q.x(), p * s.q.y());
    ata += row * row.transpose();
    atb += row * (s.color - q).transpose();
  }
  LayerParams out;
  out.opaque = true;
  if (samples.size() < 6) {
    // Too few pixels for a gradient: the constant colour alone.
    Color mean = Color::Constant(0.5);
    if (ata(0, 0) > 1e-6) mean = atb.row(0).transpose() / ata(0, 0);
    return LayerParams::Solid(mean.cwiseMax(0).cwiseMin(1));
  }
  const Eigen::Matrix3d x = ata.ldlt().solve(atb);  // rows: constant, qx, qy
  Eigen::Matrix<double, 3, 2> g;
  g.col(0) = x.row(1).transpose();
  g.col(1) = x.row(2).transpose();
  Eigen::JacobiSVD<Eigen::Matrix<double, 3, 2>> svd(g, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector2d o = svd.matrixV().col(0);
  const Color c1 = svd.singularValues()[0] * svd.matrixU().col(0);
  out.v[0] = std::atan2(o.y(), o.x());
  for (int k = 0; k < 3; ++k) {
    out.v[1 + k] = x(0, k);
    out.v[4 + k] = c1[k];
  }
  out.v[7] = 1;
  out.v[8] = 0;
  return out;
}

bool SolidOver(const LayerParams& l, const std::vector<Sample>& samples) {
  if (l.opaque) return true;
  for (const Sample& s : samples) {
    if (l.AlphaAt(l.S(s.q)) <= kOpaqueAlpha) return false;
  }
  return true;
}

LayerParams FitTransparent(const std::vector<Sample>& samples, const std::vector<Color>& background,
                           int max_iterations) {
  CHECK_EQ(samples.size(), background.size());
  // The mean colour that explains the samples at opacity 0.5 (over one
  // background colour and opacity trade off; the layer's later regions
  // decide, when it is refitted there).
  constexpr double kGuess = 0.5;
  Color c = Color::Zero();
  for (size_t i = 0; i < samples.size(); ++i) {
    c += (samples[i].color - (1 - kGuess) * background[i]) / kGuess;
  }
  if (!samples.empty()) c /= samples.size();
  LayerParams start = LayerParams::Solid(c.cwiseMax(0).cwiseMin(1));
  start.opaque = false;
  start.v[7] = kGuess;
  if (samples.empty()) return start;
  LayerParams fit = start;
  auto* cost = new ceres::AutoDiffCostFunction<OverCost, ceres::DYNAMIC, LayerParams::kSize>(
      new OverCost{&samples, &background}, static_cast<int>(OverCost::kPerSample * samples.size()));
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, fit.v.data());
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(max_iterations), &problem, &summary);
  // The fit minimizes the penalized, unclamped residuals; the clamped error
  // is what counts.
  return OverError(fit, samples, background) < OverError(start, samples, background) ? fit : start;
}

bool DeriveXJunctionLayer(const std::vector<Sample>& samples, const std::vector<Color>& upper1,
                          const std::vector<Color>& upper2, const std::vector<Color>& lower1,
                          const std::vector<Color>& lower2, const std::vector<Color>& background,
                          LayerParams* out) {
  // Per-pixel 1 - A from eq. 5.8, weighted by how well it is determined
  // (|L1 - L2|²), then A fitted as a0 + g·q by weighted least squares.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Identity() * 1e-9;
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  double total_weight = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Color dl = lower1[i] - lower2[i];
    const double w = dl.squaredNorm();
    if (w < 1e-4) continue;
    const double a = 1 - (upper1[i] - upper2[i]).dot(dl) / w;
    const Eigen::Vector3d row(1, samples[i].q.x(), samples[i].q.y());
    ata += w * row * row.transpose();
    atb += w * row * a;
    total_weight += w;
  }
  if (samples.empty() || total_weight / samples.size() < 0.01) return false;
  const Eigen::Vector3d x = ata.ldlt().solve(atb);
  const Eigen::Vector2d g(x[1], x[2]);
  LayerParams l;
  l.opaque = false;
  const double gn = g.norm();
  l.v[0] = gn > 1e-9 ? std::atan2(g.y(), g.x()) : 0;
  l.v[7] = x[0];
  l.v[8] = gn;
  // Colour: A (c0 + c1 s) = I - (1 - A) B, linear in (c0, c1).
  Eigen::Matrix2d mtm = Eigen::Matrix2d::Identity() * 1e-9;
  Eigen::Matrix<double, 2, 3> mtb = Eigen::Matrix<double, 2, 3>::Zero();
  double max_alpha = 0, min_alpha = 1;
  for (size_t i = 0; i < samples.size(); ++i) {
    const double s = l.S(samples[i].q), a = l.AlphaAt(s);
    max_alpha = std::max(max_alpha, a);
    min_alpha = std::min(min_alpha, a);
    const Eigen::Vector2d row(a, a * s);
    mtm += row * row.transpose();
    mtb += row * (samples[i].color - (1 - a) * background[i]).transpose();
  }
  if (max_alpha < 0.02) return false;
  const Eigen::Matrix<double, 2, 3> c = mtm.ldlt().solve(mtb);
  for (int k = 0; k < 3; ++k) {
    l.v[1 + k] = c(0, k);
    l.v[4 + k] = c(1, k);
  }
  if (min_alpha > kOpaqueAlpha) l.opaque = true;
  *out = l;
  return true;
}

PolynomialField::PolynomialField(const std::vector<Sample>& samples, int degree)
    : degree_(degree) {
  const int terms = (degree + 1) * (degree + 2) / 2;
  Eigen::MatrixXd a(samples.size(), terms);
  Eigen::MatrixXd b(samples.size(), 3);
  for (size_t i = 0; i < samples.size(); ++i) {
    int t = 0;
    for (int d = 0; d <= degree; ++d) {
      for (int k = 0; k <= d; ++k) {
        a(i, t++) = std::pow(samples[i].q.x(), d - k) * std::pow(samples[i].q.y(), k);
      }
    }
    b.row(i) = samples[i].color.transpose();
  }
  coefficients_ = a.colPivHouseholderQr().solve(b);
}

Color PolynomialField::At(const Eigen::Vector2d& q) const {
  if (coefficients_.size() == 0) return Color::Constant(0.5);
  Color out = Color::Zero();
  int t = 0;
  for (int d = 0; d <= degree_; ++d) {
    for (int k = 0; k <= d; ++k) {
      out += coefficients_.row(t++).transpose() * std::pow(q.x(), d - k) * std::pow(q.y(), k);
    }
  }
  return out;
}

void RefitLayers(std::vector<LayerParams>& layers, const std::vector<int>& free,
                 const std::vector<std::vector<int>>& stacks,
                 const std::vector<const std::vector<Sample>*>& samples, int max_iterations,
                 const std::vector<double>* areas) {
  CHECK_EQ(stacks.size(), samples.size());
  // Pixels per sample in each region, relative to the mean over regions:
  // the residual weight is its square root.
  std::vector<double> weight(stacks.size(), 1.0);
  if (areas) {
    CHECK_EQ(areas->size(), stacks.size());
    double pixels = 0, count = 0;
    for (size_t r = 0; r < stacks.size(); ++r) {
      if (stacks[r].empty() || samples[r]->empty()) continue;
      pixels += (*areas)[r];
      count += samples[r]->size();
    }
    for (size_t r = 0; r < stacks.size() && pixels > 0; ++r) {
      if (samples[r]->empty()) continue;
      weight[r] = std::sqrt(((*areas)[r] / samples[r]->size()) / (pixels / count));
    }
  }
  std::vector<bool> is_free(layers.size(), false);
  for (int l : free) is_free[l] = true;
  ceres::Problem problem;
  std::vector<bool> added(layers.size(), false);
  for (size_t r = 0; r < stacks.size(); ++r) {
    const std::vector<int>& stack = stacks[r];
    if (stack.empty() || samples[r]->empty()) continue;
    bool touches = false;
    for (int l : stack) touches = touches || is_free[l];
    if (!touches) continue;
    auto* functor = new StackCost{samples[r], {}, weight[r]};
    auto* cost = new ceres::DynamicAutoDiffCostFunction<StackCost>(functor);
    std::vector<double*> blocks;
    for (size_t b = 0; b < stack.size(); ++b) {
      // Only the bottom layer of a stack is drawn opaque; an opaque layer
      // can sit under others, never above them.
      functor->opaque.push_back(b == 0 || layers[stack[b]].opaque);
      cost->AddParameterBlock(LayerParams::kSize);
      blocks.push_back(layers[stack[b]].v.data());
    }
    cost->SetNumResiduals(static_cast<int>(functor->PerSample() * samples[r]->size()));
    problem.AddResidualBlock(cost, nullptr, blocks);
    for (int l : stack) added[l] = true;
  }
  for (size_t l = 0; l < layers.size(); ++l) {
    if (!added[l]) continue;
    if (!is_free[l]) {
      problem.SetParameterBlockConstant(layers[l].v.data());
    } else if (layers[l].opaque) {
      problem.SetManifold(layers[l].v.data(),
                          new ceres::SubsetManifold(LayerParams::kSize, {7, 8}));
    }
  }
  if (problem.NumResidualBlocks() == 0) return;
  ceres::Solver::Summary summary;
  ceres::Solver::Options o = SolverOptions(max_iterations);
  // Each region's rows touch only its own stack's layers: the normal
  // equations are sparse, and a dense QR of the whole Jacobian would cost
  // (rows x all parameters²) per iteration.
  // (The sparse solver's symbolic analysis costs more than it saves on the
  // few layers refitted during the search.)
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  if (free.size() > 6 &&
      (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
       ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE))) {
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  }
  ceres::Solve(o, &problem, &summary);
}

}  // namespace parsimony::models::clipart
