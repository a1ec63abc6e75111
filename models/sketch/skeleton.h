// Stage 1 of the sketch model (thesis 4.1.1, "Extracting the skeleton"):
// binarize, trapped-ball segmentation of the paper into regions, regions
// grown into the ink until they meet, skeleton = pixels where two or more
// regions meet, local line thickness from the number of growth steps, and
// open curves (ink far from that skeleton) thinned and joined to it.
#ifndef PARSIMONY_MODELS_SKETCH_SKELETON_H_
#define PARSIMONY_MODELS_SKETCH_SKELETON_H_

#include <opencv2/core.hpp>

#include "engine/status.h"

namespace parsimony::models::sketch {

struct SkeletonOptions {
  // Ink threshold on 8-bit gray: a pixel darker than this is ink. -1: Otsu.
  // Range: -1 or 1..255.
  int threshold = -1;
  // Radius in pixels of the trapped ball: gaps in the lines narrower than
  // about twice this do not leak one region into another. Range: 1..64.
  int ball_radius_px = 3;
  // Detect open curves (ink farther than the local thickness from the
  // region skeleton); off for drawings made of closed regions.
  bool open_curves = true;

  Status Check() const;
};

struct Skeleton {
  // CV_8UC1, 255 where the drawing has ink.
  cv::Mat ink;
  // CV_32SC1 region labels after growth (1..num_regions; every pixel
  // labelled once regions have grown into the ink).
  cv::Mat regions;
  int num_regions = 0;
  // CV_8UC1, 255 on the one-pixel-wide centerlines (8-connected): region
  // frontiers plus the thinned open curves joined to them.
  cv::Mat skeleton;
  // CV_32FC1, local line thickness in pixels at skeleton pixels (0
  // elsewhere): twice the number of growth steps that reached the pixel,
  // less one (the ink next to the paper is step 1, so a line w pixels wide,
  // w odd, is w thick), and at least 1. Steps are Euclidean (chamfer 5x5):
  // the estimate does not depend on the line's direction. On open curves,
  // steps are the distance to the nearest paper reached by the ball.
  cv::Mat thickness;
};

// `gray` is CV_8UC1 (paper light, ink dark). A page without ink gives an
// empty skeleton, not an error. Errors only for bad options or input type.
StatusOr<Skeleton> ExtractSkeleton(const cv::Mat& gray,
                                   const SkeletonOptions& options);

namespace internal {

// Zhang-Suen thinning of `mask` (CV_8UC1, non-zero = foreground), 255 on the
// result. Same rule and result as cv::ximgproc::thinning(THINNING_ZHANGSUEN)
// except that the outside of the image counts as background (ximgproc never
// thins the border rows and columns); it visits only the contour, so it
// costs in proportion to the ink, not the page. Exposed for tests.
cv::Mat ZhangSuenThinning(const cv::Mat& mask);

}  // namespace internal

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_SKELETON_H_
