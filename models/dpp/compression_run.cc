// Running the compression model (annealing from a start sized by the point
// cap, then the final deterministic steps), and decoding points to pixels.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include <glog/logging.h>

#include "models/dpp/compression.h"
#include "models/dpp/process.h"
#include "models/dpp/triangle_moments.h"

namespace parsimony::models::dpp {

namespace {

// The end of every run: positions on the format's grid, then the joint
// colour optimum for that geometry (the chain moves one colour at a time
// around its local optimum; the joint one is never worse).
CompressedImage Finish(const std::shared_ptr<CompressionProblem>& problem,
                       const CompressionModel::Snapshot& state) {
  CompressionModel best(problem);
  best.Restore(state);
  best.SnapToGrid(problem->options.position_step_px);
  best.RefitColors();
  return best.Result();
}

// Anneals replicas of `start` as `options` say (from the refinement
// temperature when `refine`), then Finish.
CompressedImage AnnealAndFinish(const std::shared_ptr<CompressionProblem>& problem,
                                const CompressionModel& start, const CompressRunOptions& options,
                                bool refine, ParallelExecutor& executor,
                                const TemperingCallback& callback, RunSummary* summary) {
  std::vector<CompressionModel> replicas(options.num_chains, start);
  AnnealOptions anneal;
  anneal.proposals = options.proposals;
  anneal.initial_temperature =
      refine ? std::min(options.initial_temperature, options.refine_initial_temperature)
             : options.initial_temperature;
  anneal.final_temperature = options.final_temperature;
  anneal.num_chains = options.num_chains;
  anneal.seed = options.seed;
  anneal.image_id = options.image_id;
  auto run = RunTempering(replicas, AnnealTempering(anneal, 2.0), executor, callback);
  if (summary) *summary = run.summary;
  return Finish(problem, run.best_state);
}

}  // namespace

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
  if (greedy) start.GrowGreedily(cap, /*tested=*/false);
  // From a greedy start the chain refines: hotter than the refinement
  // temperature, it first undoes the placement (measured on 512 x 512
  // clipart and Kodak at 1000 points: SSIM 0.9926 / 0.355 from 1e-5,
  // 0.9936 / 0.352 from 1e-6, in 30 % less time).
  return AnnealAndFinish(problem, start, options, /*refine=*/greedy, executor, callback, summary);
}

Status CheckCompressionOf(const cv::Mat& image, const CompressedImage& points,
                          const char* caller) {
  if (points.width != image.cols || points.height != image.rows || points.points.size() < 4 ||
      points.colors.size() != points.points.size()) {
    return InvalidArgument(std::string(caller) +
                           ": the points are not a compression of this image");
  }
  // The four corners first, in any order (the model holds them fixed).
  bool seen[4] = {false, false, false, false};
  for (int i = 0; i < 4; ++i) {
    const double x = points.points[i][0], y = points.points[i][1];
    const bool corner = (x == 0 || x == points.width) && (y == 0 || y == points.height);
    const int k = PointSet::CornerIndex(x, y);
    if (!corner || seen[k]) {
      return InvalidArgument(std::string(caller) +
                             ": the first four points must be the image's corners");
    }
    seen[k] = true;
  }
  return Status::Ok();
}

StatusOr<CompressedImage> GreedyPoints(const cv::Mat& image, int points,
                                       const CompressionOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  CompressionOptions o = options;
  o.max_points = std::max(0, points);
  auto problem = std::make_shared<CompressionProblem>(image, o);
  CompressionModel model(problem);
  model.GrowGreedily(o.max_points, /*tested=*/false);
  return model.Result();
}

StatusOr<CompressedImage> CompressImageFrom(const cv::Mat& image, const CompressedImage& start,
                                            const CompressRunOptions& options,
                                            ParallelExecutor& executor,
                                            const TemperingCallback& callback,
                                            RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  PARSIMONY_RETURN_IF_ERROR(CheckCompressionOf(image, start, "CompressImageFrom"));
  auto problem = std::make_shared<CompressionProblem>(image, options.model);
  CompressionModel model(problem);
  model.Restore({start.points, start.colors});
  const int cap = options.model.max_points;
  if (cap >= 0 && model.num_points() < cap) model.GrowGreedily(cap, /*tested=*/false);
  if (cap >= 0 && model.num_points() > cap) model.RemoveCheapest(model.num_points() - cap);
  return AnnealAndFinish(problem, model, options, /*refine=*/true, executor, callback, summary);
}

double ResidualError(const cv::Mat& image, int points) {
  CompressionOptions o;
  o.max_points = points;
  auto problem = std::make_shared<CompressionProblem>(image, o);
  CompressionModel model(problem);
  model.GrowGreedily(points, /*tested=*/false);
  return model.Mse() * image.cols * image.rows * problem->channels;
}

StatusOr<CompressedImage> RefineRegion(const cv::Mat& image, const CompressedImage& points,
                                       const cv::Rect2d& free_region,
                                       const CompressRunOptions& options,
                                       ParallelExecutor& executor) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp compression", 2));
  PARSIMONY_RETURN_IF_ERROR(CheckCompressionOf(image, points, "RefineRegion"));
  CompressionOptions o = options.model;
  o.max_points = static_cast<int>(points.points.size()) - 4;
  auto problem = std::make_shared<CompressionProblem>(image, o);
  problem->free_region = free_region;
  problem->has_fixed = true;
  CompressionModel start(problem);
  start.Restore({points.points, points.colors});
  return AnnealAndFinish(problem, start, options, /*refine=*/true, executor, {}, nullptr);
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
    internal::ForEachPixelCentre(
        f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point(), w, h,
        [&](int x, int y, const double* l) {
          uint8_t* px = out.ptr<uint8_t>(y) + x * channels;
          for (int ch = 0; ch < channels; ++ch) {
            double v = 0;
            for (int k = 0; k < 3; ++k) v += l[k] * f->vertex(k)->info().color[ch];
            px[ch] = cv::saturate_cast<uint8_t>(255 * v);
          }
        });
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
