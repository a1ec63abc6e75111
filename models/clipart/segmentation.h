// Stages 1-2 of the clipart model (thesis 5.1 "Pre-segmentation", 5.2.2):
// the image cut into smooth colour regions, each eroded for fitting, their
// adjacency graph, and the X-junctions where four regions meet.
//
// Automatic segmentation is region growing with a floating range: a pixel
// joins its 4-neighbour's region when their colours differ by at most
// `color_tolerance` in every channel. On flat-shaded and gradient-filled art
// this keeps a whole linear gradient in one region (a colour quantization
// cuts it into bands, each of which would need its own layer). Smooth
// pixels (all 8 neighbours within the tolerance) grow first, and edge
// pixels join the closest region after, so that a chain of small steps
// along an anti-aliased edge does not join two regions. Mean shift
// (OpenCV's pyrMeanShiftFiltering, `mean_shift`) smooths photographs first.
// Regions too small or too thin to hold a pixel after erosion (anti-aliased
// edges, noise) merge into their most similar neighbour.
#ifndef PARSIMONY_MODELS_CLIPART_SEGMENTATION_H_
#define PARSIMONY_MODELS_CLIPART_SEGMENTATION_H_

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/status.h"
#include "models/clipart/layer.h"

namespace parsimony::models::clipart {

struct SegmentationOptions {
  // Largest per-channel difference (8-bit levels) between 4-neighbours of
  // one region. Range: [0, 255].
  int color_tolerance = 4;
  // Smooth with mean shift first (photographs); spatial and colour radii.
  bool mean_shift = false;
  double mean_shift_spatial_px = 6;
  double mean_shift_color = 18;
  // Regions smaller than this fraction of the image (or than min_region_px)
  // merge into a neighbour. Range: [0, 0.1].
  double min_region_fraction = 2e-4;
  int min_region_px = 16;
  // Erosion of each region before fitting (border pixels mix colours). Range:
  // [0, 16].
  int erosion_px = 3;
  // More regions than this is refused (the search grows with them). >= 1.
  int max_regions = 400;
  // Pixel samples per region for the tree search, and for the final refit.
  int search_samples = 192;
  int refit_samples = 512;

  Status Check() const;
};

struct Region {
  int64_t area = 0;            // pixels
  int64_t interior_area = 0;   // pixels left after erosion
  Color mean = Color::Zero();  // of its interior
  int64_t image_border_px = 0; // pixels on the image's edge
  std::vector<Sample> samples;        // for the search
  std::vector<Sample> refit_samples;  // for the final refit
};

// Four regions around one point, in cyclic order (each adjacent to the
// next); thesis: a semi-transparent layer crossing the boundary of two
// others.
struct XJunction {
  std::array<int, 4> regions{};
  cv::Point2d at;
};

struct Segmentation {
  int width = 0, height = 0;
  Frame frame;
  cv::Mat labels;    // CV_32S, region index per pixel
  cv::Mat interior;  // CV_8U, 255 where a pixel is used for fitting
  std::vector<Region> regions;
  std::vector<std::vector<int>> neighbours;  // sorted, 4-adjacency
  std::vector<XJunction> xjunctions;
};

// Automatic segmentation of an 8-bit BGR image.
StatusOr<Segmentation> Segment(const cv::Mat& bgr, const SegmentationOptions& options,
                               uint64_t seed);

// The user's segmentation: `label_image` (8-bit, 1 or 3 channels, the
// image's size) holds one colour per region; each connected area of one
// colour is a region.
StatusOr<Segmentation> SegmentFromLabels(const cv::Mat& bgr, const cv::Mat& label_image,
                                         const SegmentationOptions& options, uint64_t seed);

// RGB in [0, 1] of the pixel (x, y) of an 8-bit BGR image.
inline Color PixelColor(const cv::Mat& bgr, int x, int y) {
  const cv::Vec3b& p = bgr.at<cv::Vec3b>(y, x);
  return {p[2] / 255.0, p[1] / 255.0, p[0] / 255.0};
}

}  // namespace parsimony::models::clipart

#endif  // PARSIMONY_MODELS_CLIPART_SEGMENTATION_H_
