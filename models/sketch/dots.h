// Dots of a line drawing, taken out of its skeleton (models/sketch/skeleton.cc).
// Internal to the sketch model.
#ifndef PARSIMONY_MODELS_SKETCH_DOTS_H_
#define PARSIMONY_MODELS_SKETCH_DOTS_H_

#include <vector>

#include <opencv2/core.hpp>

#include "models/sketch/skeleton.h"

namespace parsimony::models::sketch::internal {

// Dots: ink components that kept at most two skeleton pixels (a disc thins
// to one or two), which the graph would drop as isolated pixels or make a
// one-step edge of; their pixels leave `skeleton`. Their shape from the
// ink's second moments: a segment of length L and width w has variances
// L²/12 and w²/12 along and across, so the centerline of a capsule-shaped
// dot is sqrt(12 var_along) - sqrt(12 var_across) long. `gray` (CV_8UC1,
// or empty) tells a small ring from a blot (InkDot::ring_radius).
std::vector<InkDot> TakeDots(const cv::Mat& ink, const cv::Mat& gray, cv::Mat* skeleton);

}  // namespace parsimony::models::sketch::internal

#endif  // PARSIMONY_MODELS_SKETCH_DOTS_H_
