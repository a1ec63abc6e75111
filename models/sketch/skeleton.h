// Stage 1 of the sketch model (thesis 4.1.1, "Extracting the skeleton"):
// binarize, trapped-ball segmentation of the paper into regions, regions
// grown into the ink until they meet, skeleton = pixels where two or more
// regions meet, local line thickness from the number of growth steps, and
// open curves (ink far from that skeleton) thinned and joined to it.
//
// Deterministic (no threads of its own, no randomness); no file IO.
// Thread-safe: it touches no state but its arguments. About 25-130 ms for a
// 1024 x 1024 drawing (the spread is the allocator's page faults).
#ifndef PARSIMONY_MODELS_SKETCH_SKELETON_H_
#define PARSIMONY_MODELS_SKETCH_SKELETON_H_

#include <opencv2/core.hpp>

#include <vector>

#include "engine/geometry.h"
#include "engine/status.h"

namespace parsimony::models::sketch {

struct SkeletonOptions {
  // Ink threshold on 8-bit gray: a pixel darker than this is ink. -1: Otsu.
  // Range: -1 or 1..255.
  int threshold = -1;
  // Radius in pixels of the trapped ball: gaps in the lines narrower than
  // about twice this do not leak one region into another. Range: 1..64.
  int ball_radius_px = 3;
  // Detect open curves: ink farther than the local thickness from the
  // region skeleton, and, nearer, ink where one region meets itself (a
  // stroke's end on a line, an X crossing with one region in opposite
  // corners); thinned and joined to the region skeleton. Off for drawings
  // made of closed regions.
  bool open_curves = true;

  Status Check() const;
};

// An ink blob that thinning reduces to a point or two (a dot, a full stop,
// a pupil filled in): no line of the skeleton stands for it, so it is kept
// apart, and the energy decides whether it is a curve (hypergraph.h,
// DotEnergy).
struct InkDot {
  Vec2 centre;             // the ink's centroid (pixel centres at +0.5)
  Vec2 axis{1, 0};         // unit direction of its longest extent
  double half_length = 0;  // half the centerline of an elongated dot (0: round)
  double area_px = 0;      // its ink pixels
  // > 0 for a ring: a round dot whose centre is visibly lighter than its
  // darkest circle (a small loop that binarization filled), the radius of
  // its ink's darkness-weighted mean distance from the centre.
  double ring_radius = 0;
};

struct Skeleton {
  // CV_8UC1, 255 where the drawing has ink.
  cv::Mat ink;
  // CV_32SC1 region labels after growth (1..num_regions; every pixel
  // labelled once regions have grown into the ink). Labels follow the
  // raster order of the regions' first pixels. All 0 when there is no
  // region (a page of ink, or one too small for the ball).
  cv::Mat regions;
  int num_regions = 0;
  // CV_8UC1, 255 on the one-pixel-wide centerlines (8-connected): region
  // frontiers plus the thinned open curves joined to them. One pixel wide
  // in the strict sense: no pixel can go without changing the topology
  // unless it ends a line, so a pixel with three or more 8-neighbours is a
  // junction. An X crossing may come out as two junctions a few pixels
  // apart; stubs shorter than half the local thickness are pruned.
  cv::Mat skeleton;
  // CV_32FC1, local line thickness in pixels at skeleton pixels (0
  // elsewhere): twice the number of growth steps that reached the pixel,
  // less one (the ink next to the paper is step 1, so a line w pixels wide,
  // w odd, is w thick), and at least 1. Steps are Euclidean (chamfer 5x5):
  // the estimate does not depend on the line's direction. On open curves,
  // steps are the distance to the nearest paper reached by the ball.
  cv::Mat thickness;
  // Ink components (8-connected) with at most two skeleton pixels, which
  // are taken off the skeleton; in raster order of their first pixel.
  std::vector<InkDot> dots;
};

// `gray` is CV_8UC1 (paper light, ink dark), any size, ROIs allowed. A page
// without ink (or, with Otsu, of nearly one gray level: below 24 levels of
// contrast a light page is blank, a dark one all ink) gives an empty
// skeleton, not an error; an all-ink page gives a degenerate one (the
// thinned page). Errors: kInvalidArgument for bad options or an empty or
// non-CV_8UC1 image, kInternal if OpenCV throws.
StatusOr<Skeleton> ExtractSkeleton(const cv::Mat& gray,
                                   const SkeletonOptions& options);

// The gray level below which a pixel of `gray` is ink, as ExtractSkeleton
// decides it: options.threshold, or Otsu's on the whole image. A large scan
// split into tiles binarizes every tile with this one level (each tile's
// own histogram would shift it from tile to tile). A page of nearly one gray
// level gives 1 when it is light (no ink) and 255 when it is dark.
int InkThreshold(const cv::Mat& gray, const SkeletonOptions& options);

// The grey level of `gray` (CV_8UC1) at p, bilinear between pixel centres
// (at +0.5); the border repeats.
double GrayAt(const cv::Mat& gray, const Vec2& p);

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
