// Generated photo-like images for the compression tests: smooth noise at
// two scales and discs with soft and hard edges, detail everywhere, so that
// every byte of a budget can buy quality (a clipart saturates).
#ifndef PARSIMONY_TESTS_SUPPORT_PHOTOS_H_
#define PARSIMONY_TESTS_SUPPORT_PHOTOS_H_

#include <cstdint>

#include <opencv2/core.hpp>

namespace parsimony::testing {

// A size x size CV_8UC3 image from `seed`.
cv::Mat PhotoLike(int size, uint64_t seed);

// A scene of textured surfaces, as photographs have them: a smoothly lit
// background and polygons (hard edges), each filled with its own colour and
// a luminance texture (a grating of random period 3-12 px and orientation,
// or fine noise), over a width x height CV_8UC3 image from `seed`.
cv::Mat TexturedScene(int width, int height, uint64_t seed);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_PHOTOS_H_
