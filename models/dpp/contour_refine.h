// The last stage of `dpp contour`: the outline the Delaunay process found,
// refined to the pixels along it by a graph cut (OpenCV's GrabCut), then
// traced back into polygons. The process decides what the object is (the
// strokes' reach, the colour models, a few dozen vertices); a polygon of
// that many vertices cannot follow fur, feet or a cluttered edge, which a
// cut over the pixels near it can.
#ifndef PARSIMONY_MODELS_DPP_CONTOUR_REFINE_H_
#define PARSIMONY_MODELS_DPP_CONTOUR_REFINE_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"
#include "engine/status.h"

namespace parsimony::models::dpp {

struct RefineOptions {
  // Half-width (px) of the band around the outline that the cut may
  // relabel; 0: no refinement (the process' polygon as it is). Pixels
  // deeper inside stay object, farther outside background.
  int band_px = 25;
  // GrabCut rounds (colour models refit, cut again); >= 1.
  int iterations = 3;
  // Douglas-Peucker tolerance (px) of the traced polygons at the default
  // α (ExtractContour scales it by √(α / 0.05)); >= 0.
  double tolerance_px = 1.0;

  Status Check() const;
};

// `mask` (CV_8UC1, 255 object) refined within options.band_px of its
// boundary by GrabCut on `image` (CV_8UC1 or CV_8UC3), `object` and
// `background` (CV_8UC1, non-zero at the scribbles' pixels) held as they
// are. Unless `anywhere`, parts of the result with no object pixel are
// dropped (what the strokes reach is the object). Deterministic.
cv::Mat RefineObjectMask(const cv::Mat& image, const cv::Mat& mask, const cv::Mat& object,
                         const cv::Mat& background, bool anywhere, const RefineOptions& options);

// The 8-connected parts of `mask` (CV_8UC1, non-zero in) that hold a
// non-zero pixel of `marks` (CV_8UC1, same size), 255 there and 0
// elsewhere: what the blue strokes reach.
cv::Mat PartsReached(const cv::Mat& mask, const cv::Mat& marks);

// The boundary of `mask` (CV_8UC1, non-zero object) as closed rings in the
// orientation of ContourResult::rings (outer rings positive signed area in
// x-right/y-up terms, holes negative), simplified to `tolerance_px`. Traced
// at twice the resolution, so that the rings lie a quarter pixel inside the
// pixels' edges rather than on the boundary pixels' centres.
std::vector<Polyline> RingsOfMask(const cv::Mat& mask, double tolerance_px);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_CONTOUR_REFINE_H_
