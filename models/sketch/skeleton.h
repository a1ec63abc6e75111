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
  // elsewhere): twice the number of growth steps that reached the pixel.
  cv::Mat thickness;
};

// `gray` is CV_8UC1 (paper light, ink dark). A page without ink gives an
// empty skeleton, not an error. Errors only for bad options or input type.
StatusOr<Skeleton> ExtractSkeleton(const cv::Mat& gray,
                                   const SkeletonOptions& options);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_SKELETON_H_
