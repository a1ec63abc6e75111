#include "models/clipart/clipart.h"

#include <chrono>
#include <cmath>
#include <sstream>

namespace parsimony::models::clipart {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

Status ClipartOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(segmentation.Check());
  PARSIMONY_RETURN_IF_ERROR(search.Check());
  PARSIMONY_RETURN_IF_ERROR(finalize.Check());
  return Status::Ok();
}

StatusOr<ClipartResult> VectorizeClipart(const cv::Mat& bgr, const cv::Mat& label_image,
                                         const ClipartOptions& options,
                                         ParallelExecutor& executor) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    return InvalidArgument("clipart takes an 8-bit colour image");
  }
  auto t = std::chrono::steady_clock::now();
  StatusOr<Segmentation> seg =
      label_image.empty() ? Segment(bgr, options.segmentation, options.seed)
                          : SegmentFromLabels(bgr, label_image, options.segmentation, options.seed);
  if (!seg.ok()) return seg.status();
  ClipartResult out;
  out.width = bgr.cols;
  out.height = bgr.rows;
  out.regions = static_cast<int>(seg->regions.size());
  out.xjunctions = static_cast<int>(seg->xjunctions.size());
  out.segment_seconds = SecondsSince(t);

  SearchOptions search = options.search;
  search.seed = options.seed;
  for (const Vec2& p : options.opaque_points) {
    const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
    if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) {
      std::ostringstream err;
      err << "--opaque " << p.x() << "," << p.y() << " is outside the " << bgr.cols << "x"
          << bgr.rows << " image";
      return InvalidArgument(err.str());
    }
    search.opaque_regions.push_back(seg->labels.at<int>(y, x));
  }
  t = std::chrono::steady_clock::now();
  StatusOr<SearchResult> found = SearchLayers(*seg, search, executor);
  if (!found.ok()) return found.status();
  out.search_seconds = SecondsSince(t);
  out.energy = found->terms;
  out.roots = found->roots;
  out.nodes = found->nodes;
  out.trace = found->trace;
  out.leaves = found->leaves;
  out.expansions = found->expansions;
  out.summary = found->summary;
  out.tree_seconds = found->tree_seconds;
  out.merge_seconds = found->merge_seconds;
  out.refit_seconds = found->refit_seconds;

  t = std::chrono::steady_clock::now();
  FinalizeOptions finalize = options.finalize;
  finalize.border_radius_px = options.segmentation.erosion_px;
  StatusOr<Finalized> final = FinalizeLayers(bgr, *seg, found->best, finalize);
  if (!final.ok()) return final.status();
  out.layers = std::move(final->layers);
  out.labels = final->labels;
  out.render = final->render;
  out.finalize_seconds = SecondsSince(t);
  return out;
}

}  // namespace parsimony::models::clipart
