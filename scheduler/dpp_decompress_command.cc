// `parsimony dpp decompress`: a .dpp file (io/dpp_format.h) rendered to PNG
// at any scale, and its triangles as SVG.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "io/dpp_format.h"
#include "io/image.h"
#include "io/svg.h"
#include "models/dpp/compression.h"
#include "scheduler/dpp_command.h"
#include "scheduler/dpp_sizing.h"
#include "scheduler/flags.h"

namespace parsimony::scheduler {
namespace {

namespace dpp = models::dpp;

// ---------------------------------------------------------------------------
// Triangles as SVG. SVG cannot interpolate three vertex colours, so each
// triangle gets a two-stop linear gradient: colour varies along one
// direction u only, c(x) = c̄ + B (u·(x - x̄)), x̄ and c̄ the vertex means.
// u and B minimize Σ_k |c_k - c̄ - B (u·d_k)|² over the vertices (d_k =
// p_k - x̄, e_k = c_k - c̄). For fixed u, B = Σ e_k t_k / Σ t_k² with
// t_k = u·d_k, and the best u maximizes uᵀ Dᵀ E Eᵀ D u / uᵀ Dᵀ D u (rows of D
// and E: d_k and e_k), a 2x2 generalized eigenproblem. That u is the
// direction of steepest change: when the three colours lie on one line in
// colour space (a grey triangle, a blend of two colours) it is the gradient
// of the triangle's affine colour (of its luminance, say) and the fit is
// exact; otherwise it weighs every channel's change (for an equilateral
// triangle, the top eigenvector of GᵀG, G the colour Jacobian), and the
// third colour's part that lies off the line is the residual.
// Because a triangle's area covariance is proportional to Σ d_k d_kᵀ, this
// vertex fit is also the least-squares fit of the affine colour over the
// triangle's area. The stops sit where the vertices project to the
// extremes of t, so "pad" never acts inside the triangle; stop colours are
// clamped to [0, 1].
// ---------------------------------------------------------------------------

// Vertex colours at most one 8-bit level apart get a flat fill: a gradient
// could show at most one band edge there.
constexpr double kFlatSpread = 1.5 / 255;

io::SvgPaint TrianglePaint(const std::array<Vec2, 3>& p,
                           const std::array<Eigen::Vector3d, 3>& c) {
  const Vec2 x_mean = (p[0] + p[1] + p[2]) / 3;
  const Eigen::Vector3d c_mean = (c[0] + c[1] + c[2]) / 3;
  const Eigen::Vector3d spread =
      c[0].cwiseMax(c[1]).cwiseMax(c[2]) - c[0].cwiseMin(c[1]).cwiseMin(c[2]);
  const auto flat = Rgba{c_mean[0], c_mean[1], c_mean[2], 1};
  if (spread.maxCoeff() < kFlatSpread) return flat;
  Eigen::Matrix<double, 3, 2> d;
  Eigen::Matrix3d e;
  for (int k = 0; k < 3; ++k) {
    d.row(k) = (p[k] - x_mean).transpose();
    e.row(k) = (c[k] - c_mean).transpose();
  }
  const Eigen::Matrix2d shape = d.transpose() * d;
  const Eigen::Matrix<double, 2, 3> de = d.transpose() * e;
  // A sliver (or a triangle of repeated points) has no direction to fit.
  if (!(shape.determinant() > 1e-9 * shape.trace() * shape.trace())) return flat;
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> solver(de * de.transpose(), shape);
  if (solver.info() != Eigen::Success) return flat;
  const Vec2 u = solver.eigenvectors().col(1).normalized();  // largest eigenvalue
  Eigen::Vector3d t;
  for (int k = 0; k < 3; ++k) t[k] = u.dot(d.row(k).transpose());
  const Eigen::Vector3d b = e.transpose() * t / t.squaredNorm();
  const double t0 = t.minCoeff(), t1 = t.maxCoeff();
  auto color = [&](double tk) {
    const Eigen::Vector3d v = (c_mean + b * tk).cwiseMax(0.0).cwiseMin(1.0);
    return Rgba{v[0], v[1], v[2], 1};
  };
  LinearGradient g;
  g.p0 = x_mean + t0 * u;
  g.p1 = x_mean + t1 * u;
  g.from = color(t0);
  g.to = color(t1);
  return g;
}

// The triangles of `points` at `scale` x their coordinates on a
// width x height canvas, one closed path each. Antialiased, two triangles
// sharing an edge each cover the pixels on it partly, and the background
// shows through as hairline seams. The document asks for
// shape-rendering="crispEdges" instead: each pixel goes to the triangle
// holding its centre, which is also how RenderPoints samples, and edges
// between triangles are not image edges (colour is nearly continuous across
// them), so nothing is lost. Measured with rsvg-convert on a 128 x 96
// test image against the PNG decode: SSIM 0.969 with crispEdges, 0.900 with
// a 0.5 px stroke in each triangle's own paint instead (seams still show),
// 0.956 with a 1 px stroke, 0.50 with neither. A renderer that ignores the
// hint shows the seams.
io::SvgDocument TriangleSvg(const io::PointImage& points,
                            const std::vector<std::array<int, 3>>& triangles, double scale,
                            int width, int height) {
  io::SvgDocument doc;
  doc.width_px = width;
  doc.height_px = height;
  doc.shape_rendering = io::SvgShapeRendering::kCrispEdges;
  for (const auto& tri : triangles) {
    std::array<Vec2, 3> p;
    std::array<Eigen::Vector3d, 3> c;
    for (int k = 0; k < 3; ++k) {
      const io::ColoredPoint& v = points.points[tri[k]];
      p[k] = Vec2(v.x * scale, v.y * scale);
      c[k] = Eigen::Vector3d(v.r, v.g, v.b) / 255.0;
    }
    io::SvgPath path;
    path.polylines.push_back(Polyline{{p[0], p[1], p[2]}, true});
    path.fill = TrianglePaint(p, c);
    doc.elements.push_back(std::move(path));
  }
  return doc;
}

class DppDecompressCommand final : public Command {
 public:
  void RegisterFlags(FlagParser& flags) override {
    flags.AddDouble("scale", &scale_, "render at this multiple of the stored size",
                    Bounds::OpenClosed(0, 16));
    flags.AddString("svg", &svg_,
                    "also write the triangles as SVG here, at the decoded size, one linear "
                    "gradient each (for single runs: in a batch every job writes this file)");
  }
  Status CheckOptions() const override { return Status::Ok(); }
  std::vector<NamedPath> ExtraOutputs() const override { return {{"--svg", svg_, ".svg"}}; }
  StatusOr<nlohmann::json> Run(const JobContext& ctx) override {
    StatusOr<io::PointImage> in = io::ReadPointImage(ctx.input);
    if (!in.ok()) return in.status();
    const double out_pixels = in->width * scale_ * in->height * scale_;
    if (out_pixels > static_cast<double>(ctx.load.max_pixels)) {
      return ResourceExhausted(ctx.input + ": decoding at --scale " + FormatNumber(scale_) +
                               " makes " + FormatNumber(std::round(out_pixels)) +
                               " pixels, more than --max-pixels allows; lower --scale");
    }
    const double stored_pixels = static_cast<double>(in->width) * in->height;
    if (!in->residual.empty() && stored_pixels > static_cast<double>(ctx.load.max_pixels)) {
      return ResourceExhausted(ctx.input + ": its residual layer decodes at the stored size, " +
                               FormatNumber(stored_pixels) +
                               " pixels, more than --max-pixels allows; raise --max-pixels");
    }
    bool gray = true;
    const dpp::CompressedImage points = FromPointImage(*in, &gray);
    // RenderPoints' size.
    const int width = std::max(1, static_cast<int>(std::lround(in->width * scale_)));
    const int height = std::max(1, static_cast<int>(std::lround(in->height * scale_)));
    if (!ctx.output.empty()) {
      PARSIMONY_RETURN_IF_ERROR(io::WritePng(ctx.output, RenderFile(*in, scale_)));
    }
    nlohmann::json result = {{"brief", ctx.input + ": " + std::to_string(width) + "x" +
                                           std::to_string(height) + " from " +
                                           std::to_string(in->points.size()) + " points"},
                             {"width", width},
                             {"height", height},
                             {"points", in->points.size()}};
    if (!svg_.empty()) {
      if (!in->residual.empty()) {
        std::fprintf(stderr,
                     "parsimony: warning: %s: the SVG holds the points' triangles only, not the "
                     "file's residual layer (compress with --point-share 1 for a file whose SVG "
                     "shows all of it)\n",
                     ctx.input.c_str());
      }
      // Triangulated as RenderPoints does, scaled first, so that the SVG
      // splits cocircular quadruples by the same diagonals as the PNG.
      dpp::CompressedImage scaled = points;
      for (auto& p : scaled.points) p = {p[0] * scale_, p[1] * scale_};
      const std::vector<std::array<int, 3>> triangles = dpp::TriangulatePoints(scaled);
      PARSIMONY_RETURN_IF_ERROR(
          io::WriteSvg(svg_, TriangleSvg(*in, triangles, scale_, width, height)));
      result["svg"] = svg_;
      result["triangles"] = triangles.size();
    }
    return result;
  }

 private:
  double scale_ = 1.0;
  std::string svg_;
};

}  // namespace

std::unique_ptr<Command> MakeDppDecompressCommand() {
  return std::make_unique<DppDecompressCommand>();
}

}  // namespace parsimony::scheduler
