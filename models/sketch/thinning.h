// Thinning for the sketch skeleton (models/sketch/skeleton.cc): a binary
// image on a flat buffer whose passes visit only the pixels that can change.
// Internal to the sketch model.
#ifndef PARSIMONY_MODELS_SKETCH_THINNING_H_
#define PARSIMONY_MODELS_SKETCH_THINNING_H_

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace parsimony::models::sketch::internal {

// Ring of the 8 neighbours in the order E, NE, N, NW, W, SW, S, SE: even
// entries are the 4-neighbours (the order Yokoi's connectivity number uses).
constexpr int kRingDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kRingDy[8] = {0, -1, -1, -1, 0, 1, 1, 1};

// A binary image on a flat buffer with a one-pixel empty border (so that
// neighbours need no bound checks) and the list of its pixels, for the
// thinning passes: they visit the few pixels that can change, not the page.
class BinaryGrid {
 public:
  explicit BinaryGrid(const cv::Mat& mask);

  // Fills holes (4-connected background enclosed by the pixels) of at most
  // `max_area` pixels. Thinning keeps every hole as a loop, and the masks
  // thinned here (frontiers, self-contacts next to open ink) can enclose a
  // pixel or two by accident; a real hole that small holds no ball.
  void FillSmallHoles(int max_area);

  // Zhang & Suen (CACM 27(3), 1984) with the rule and stopping test of
  // cv::ximgproc::thinning(THINNING_ZHANGSUEN), whose result it reproduces
  // (tested) except at the image border, which ximgproc never thins. Only
  // pixels with a background neighbour can go, so each sub-iteration looks
  // at the current contour alone.
  void ZhangSuen();

  // Deletes, in raster order until nothing changes, every pixel with two or
  // more neighbours whose removal keeps the topology (Yokoi's
  // 8-connectivity number is 1): staircase corners, corners of 2x2 blocks,
  // one-pixel bumps, which Zhang-Suen leaves. Line ends (one neighbour) and
  // pixels a line runs through (connectivity 2 or more) stay, so lines do
  // not shrink; afterwards a pixel with three or more 8-neighbours is a real
  // junction, which graph building counts on.
  void RemoveRedundantPixels();

  // Deletes spurs: chains from an endpoint to a junction (a pixel with 3+
  // neighbours) of at most max(2, t) pixels, t the thickness at the
  // junction (`thickness`: CV_32FC1, unpadded). Thinning leaves such stubs
  // at corners of the ink; a real branch that short is a bump. One pass over
  // the endpoints there are at the start: what a deletion exposes stays.
  void PruneSpurs(const cv::Mat& thickness);

  // 255 on the pixels, 0 elsewhere.
  cv::Mat ToMat() const;

 private:
  int Neighbours(int p) const;
  bool HasBackgroundNeighbour(int p) const;
  bool ZhangSuenDeletable(int p, int sub) const;
  bool Redundant(int p) const;
  void Compact();

  int cols_, rows_, stride_;
  int ring_[8];
  std::vector<uint8_t> on_;
  std::vector<int> pixels_;
};

// One pixel wide, 8-connected centrelines of `mask` (small holes filled
// first, redundant pixels removed).
cv::Mat Thin(const cv::Mat& mask);

}  // namespace parsimony::models::sketch::internal

#endif  // PARSIMONY_MODELS_SKETCH_THINNING_H_
