// Stage 1 of the sketch model: the skeleton of a line drawing (thesis 4.1.1,
// "Extracting the skeleton"; trapped-ball segmentation after Zhang et al.
// 2009, region frontiers after Liu et al. 2015).
//
// The stages, each a function below:
//   Binarize            ink = dark pixels (Otsu or a fixed threshold)
//   TrapBalls           seed regions = components of the paper eroded by the
//                       ball, grown back by the ball (the opening of the paper)
//   GrowRegions         the regions grown into everything the ball did not
//                       reach (ink, gaps, slivers) until they meet
//   Frontier            pixels where two regions meet, thinned
//   AddOpenCurves       ink far from that skeleton, and SelfContacts near it
//                       (a region meeting itself across the ink), thinned and
//                       joined to it
//   PruneSpurs, RemoveRedundantPixels
//                       stubs and staircases thinning leaves, removed
//
// Thinning (models/sketch/thinning.h) is Zhang-Suen with
// cv::ximgproc::thinning's rule and result (tested), on the contour pixels
// only: ximgproc visits the whole page on every pass, 10-60 ms on
// 1024 x 1024 against well under 1 ms.
//
// Region growth is a Euclidean nearest-region transform (OpenCV's Voronoi
// distance transform) instead of a step-by-step BFS: a pixel's nearest
// labelled pixel is reached through unlabelled pixels only (anything nearer
// on the way would be nearer), so it is the front of an ordered growth with
// Euclidean steps, and it gives the same thickness along lines of any
// direction, where 4- or 8-neighbour steps are off by up to 41 %.
#include "models/sketch/skeleton.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "models/sketch/dots.h"
#include "models/sketch/thinning.h"

namespace parsimony::models::sketch {
namespace {

using internal::BinaryGrid;
using internal::kRingDx;
using internal::kRingDy;
using internal::TakeDots;
using internal::Thin;

// With Otsu, a page whose gray levels span less than this is uniform: paper
// if light, ink if dark. Otsu would otherwise split sensor noise.
constexpr double kMinOtsuContrast = 24;
// Least thickness of a skeleton pixel: where the growth distance is below 1
// (a frontier through paper, where the trapped ball closed a gap).
constexpr float kMinThicknessPx = 1.0f;
// Line thickness at a pixel `steps` growth steps from the paper: the ink
// next to the paper is step 1, and a line of w pixels (w odd) has its centre
// at step (w + 1) / 2, so twice the steps is one pixel too many.
inline float ThicknessFromSteps(float steps) {
  return std::max(kMinThicknessPx, 2 * steps - 1);
}
// Slack in pixels when joining an open curve to the region skeleton.
constexpr double kJoinSlackPx = 2.0;

// OpenCV's Voronoi distance transform (DIST_LABEL_PIXEL) labels every pixel
// with the label of its nearest source pixel, and a source keeps its own: so
// the sources name the labels. Table from label to the source's linear index
// (-1 for labels no source has), with no assumption on the numbering.
template <typename IsSource>
std::vector<int> SourceOfLabel(const cv::Mat& labels, IsSource is_source) {
  const int* l = labels.ptr<int>(0);
  const int size = labels.rows * labels.cols;
  int max_label = 0;
  for (int i = 0; i < size; ++i) {
    if (is_source(i)) max_label = std::max(max_label, l[i]);
  }
  std::vector<int> table(static_cast<size_t>(max_label) + 1, -1);
  for (int i = 0; i < size; ++i) {
    if (is_source(i)) table[l[i]] = i;
  }
  return table;
}

// For every pixel, the distance to and the nearest pixel of `sources`
// (CV_8UC1, non-zero at sources).
class NearestSource {
 public:
  explicit NearestSource(const cv::Mat& sources) {
    if (cv::countNonZero(sources) == 0) {
      dist_ = cv::Mat(sources.size(), CV_32FC1,
                      cv::Scalar(std::numeric_limits<float>::infinity()));
      labels_ = cv::Mat(sources.size(), CV_32SC1, cv::Scalar(0));
      source_of_label_.assign(1, -1);
      return;
    }
    cv::distanceTransform(sources == 0, dist_, labels_, cv::DIST_L2, cv::DIST_MASK_5,
                          cv::DIST_LABEL_PIXEL);
    const uint8_t* s = sources.ptr<uint8_t>(0);
    source_of_label_ = SourceOfLabel(labels_, [s](int i) { return s[i] != 0; });
  }

  // CV_32FC1, chamfer 5x5 approximation of the L2 distance; +inf without
  // sources.
  const cv::Mat& dist() const { return dist_; }
  // Linear index (y * cols + x) of the nearest source of the pixel with
  // linear index `i`; -1 without sources.
  int Nearest(int i) const { return source_of_label_[labels_.ptr<int>(0)[i]]; }

 private:
  cv::Mat dist_;
  cv::Mat labels_;
  std::vector<int> source_of_label_;
};

// Euclidean distance of every non-zero pixel of `fg` to the nearest zero
// pixel, the outside of the image counting as zero.
cv::Mat DistanceToBackground(const cv::Mat& fg) {
  cv::Mat padded, dist;
  cv::copyMakeBorder(fg, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::distanceTransform(padded, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return dist(cv::Rect(1, 1, fg.cols, fg.rows)).clone();
}

// Calls visit(pixels) for each connected component (4- or 8-connected) of
// the non-zero pixels of `mask`, a continuous CV_8UC1 image that this
// clears, in raster order of their first pixel; `pixels` are linear indices
// in breadth-first order. For sparse masks: no label image.
template <typename Visit>
void ForEachComponent(cv::Mat* mask, int connectivity, Visit visit) {
  CHECK(mask->isContinuous());
  const int rows = mask->rows, cols = mask->cols;
  const int k_step = connectivity == 4 ? 2 : 1;
  uint8_t* m = mask->ptr<uint8_t>(0);
  std::vector<int> component;
  for (int p = 0; p < rows * cols; ++p) {
    if (!m[p]) continue;
    component.assign(1, p);
    m[p] = 0;
    for (size_t head = 0; head < component.size(); ++head) {
      const int q = component[head];
      const int x = q % cols, y = q / cols;
      for (int k = 0; k < 8; k += k_step) {
        const int nx = x + kRingDx[k], ny = y + kRingDy[k];
        if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
        const int r = ny * cols + nx;
        if (m[r]) {
          m[r] = 0;
          component.push_back(r);
        }
      }
    }
    visit(component);
  }
}

// ---------------------------------------------------------------------------
// Binarization. Ink is dark.
cv::Mat Binarize(const cv::Mat& gray, int threshold) {
  cv::Mat ink;
  if (threshold >= 0) {
    cv::compare(gray, cv::Scalar(threshold), ink, cv::CMP_LT);
    return ink;
  }
  double lo = 0, hi = 0;
  cv::minMaxLoc(gray, &lo, &hi);
  if (hi - lo < kMinOtsuContrast) {
    // Otsu has nothing to separate: one uniform page.
    return cv::Mat(gray.size(), CV_8UC1, cv::Scalar(lo < 128 ? 255 : 0));
  }
  cv::threshold(gray, ink, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  return ink;
}

// ---------------------------------------------------------------------------
// Trapped-ball segmentation (thesis 4.1.1, after [ZCZ+09]): a ball of radius
// r rolled inside the paper cannot pass a gap narrower than about 2r, so the
// components of the paper eroded by the ball are the regions with their gaps
// closed. Components smaller than a ball (slivers between sketchy strokes,
// noise) make no region. Each seed grows back by the ball inside the paper
// (the opening of the paper); where two balls overlap, a pixel goes to the
// seed a breadth-first growth from the seeds reaches first.
struct TrappedBalls {
  cv::Mat eroded;   // CV_8UC1, the paper eroded by the ball (all components)
  cv::Mat opened;   // CV_8UC1, the labelled paper (seeds grown back)
  cv::Mat labels;   // CV_32SC1, 1..num_regions on `opened`, 0 elsewhere
  int num_regions = 0;
};

TrappedBalls TrapBalls(const cv::Mat& paper, int radius) {
  TrappedBalls out;
  const int rows = paper.rows, cols = paper.cols;
  const cv::Mat ball = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
  // Outside the page is paper: a line near the border still has paper
  // beyond it.
  cv::erode(paper, out.eroded, ball, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
            cv::Scalar(255));
  cv::Mat components;
  const int n = cv::connectedComponents(out.eroded, components, 8, CV_32S);
  std::vector<int> relabel(n, 0);
  for (int y = 0; y < rows; ++y) {
    const int* c = components.ptr<int>(y);
    for (int x = 0; x < cols; ++x) ++relabel[c[x]];  // areas, for now
  }
  const int min_area = cv::countNonZero(ball);
  for (int c = 1; c < n; ++c) relabel[c] = relabel[c] < min_area ? -1 : 0;
  // Labels in raster order of first appearance, whatever order the
  // (possibly parallel) labelling used; `components` becomes `labels` in
  // place.
  cv::Mat seeds = cv::Mat::zeros(paper.size(), CV_8UC1);
  for (int y = 0; y < rows; ++y) {
    int* c = components.ptr<int>(y);
    uint8_t* s = seeds.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (c[x] == 0) continue;
      if (relabel[c[x]] < 0) {
        c[x] = 0;
        continue;
      }
      if (relabel[c[x]] == 0) relabel[c[x]] = ++out.num_regions;
      c[x] = relabel[c[x]];
      s[x] = 255;
    }
  }
  out.labels = components;
  out.opened = cv::Mat::zeros(paper.size(), CV_8UC1);
  if (out.num_regions == 0) return out;
  cv::dilate(seeds, out.opened, ball, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
             cv::Scalar(0));
  out.opened &= paper;

  // The band the balls add around their centres, labelled breadth-first:
  // first the pixels next to a seed, then outwards. Every band pixel is
  // reached, through the ball that covers it.
  int* labels = out.labels.ptr<int>(0);
  const uint8_t* opened = out.opened.ptr<uint8_t>(0);
  const uint8_t* seed = seeds.ptr<uint8_t>(0);
  std::vector<int> queue;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const int p = y * cols + x;
      if (!opened[p] || seed[p]) continue;
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kRingDx[k], ny = y + kRingDy[k];
        if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
        const int q = ny * cols + nx;
        if (seed[q]) {
          labels[p] = labels[q];
          queue.push_back(p);
          break;
        }
      }
    }
  }
  for (size_t head = 0; head < queue.size(); ++head) {
    const int p = queue[head];
    const int x = p % cols, y = p / cols;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kRingDx[k], ny = y + kRingDy[k];
      if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
      const int q = ny * cols + nx;
      if (opened[q] && labels[q] == 0) {
        labels[q] = labels[p];
        queue.push_back(q);
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// Region growth (thesis 4.1.1: "we then iteratively dilate the regions until
// they meet"). Every pixel the balls did not reach takes the label of the
// nearest labelled pixel; `steps` is the growth distance, 0 on the opened
// paper, and `source` the linear index of that nearest labelled pixel (-1 on
// the opened paper). With no region at all (an all-ink page), `steps` is the
// distance to the paper or the page border, labels stay 0 and `source` -1.
void GrowRegions(const TrappedBalls& balls, const cv::Mat& ink, cv::Mat* regions,
                 cv::Mat* steps, cv::Mat* source) {
  if (balls.num_regions == 0) {
    *regions = cv::Mat(ink.size(), CV_32SC1, cv::Scalar(0));
    *source = cv::Mat(ink.size(), CV_32SC1, cv::Scalar(-1));
    *steps = DistanceToBackground(ink);
    return;
  }
  // The nearest labelled pixel of an unlabelled one is on the boundary of
  // the labelled set (a 4-neighbour inward would be nearer), so the boundary
  // alone is the source: a small label table. OpenCV's labels go straight
  // into `source`, then become linear indices.
  cv::Mat inner, sources_zero;
  cv::erode(balls.opened, inner,
            cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::bitwise_not(balls.opened, sources_zero);
  sources_zero |= inner;
  const int size = ink.rows * ink.cols;
  cv::distanceTransform(sources_zero, *steps, *source, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  const uint8_t* zero = sources_zero.ptr<uint8_t>(0);
  const std::vector<int> index_of_label =
      SourceOfLabel(*source, [zero](int i) { return zero[i] == 0; });
  int* src = source->ptr<int>(0);
  *regions = cv::Mat(ink.size(), CV_32SC1);
  const int* labels = balls.labels.ptr<int>(0);
  const uint8_t* opened = balls.opened.ptr<uint8_t>(0);
  int* r = regions->ptr<int>(0);
  float* d = steps->ptr<float>(0);
  for (int i = 0; i < size; ++i) {
    if (opened[i]) {
      r[i] = labels[i];
      src[i] = -1;
      d[i] = 0;
    } else {
      src[i] = index_of_label[src[i]];
      CHECK_GE(src[i], 0) << "distanceTransform label without a source";
      r[i] = labels[src[i]];
    }
  }
}

// ---------------------------------------------------------------------------
// Frontier: of every 4-adjacent pair of pixels with different regions, the
// one farther from its region (ties: the first in raster order). That keeps
// the frontier on the ink's centre (a one-pixel line has paper on both sides
// and is the farther of both pairs) and about one pixel wide before thinning.
cv::Mat Frontier(const cv::Mat& regions, const cv::Mat& steps) {
  cv::Mat frontier = cv::Mat::zeros(regions.size(), CV_8UC1);
  for (int y = 0; y < regions.rows; ++y) {
    const int* r = regions.ptr<int>(y);
    const int* r_down = y + 1 < regions.rows ? regions.ptr<int>(y + 1) : nullptr;
    const float* d = steps.ptr<float>(y);
    const float* d_down = r_down ? steps.ptr<float>(y + 1) : nullptr;
    uint8_t* f = frontier.ptr<uint8_t>(y);
    uint8_t* f_down = r_down ? frontier.ptr<uint8_t>(y + 1) : nullptr;
    for (int x = 0; x < regions.cols; ++x) {
      if (x + 1 < regions.cols && r[x + 1] != r[x]) {
        if (d[x] >= d[x + 1]) f[x] = 255; else f[x + 1] = 255;
      }
      if (r_down && r_down[x] != r[x]) {
        if (d[x] >= d_down[x]) f[x] = 255; else f_down[x] = 255;
      }
    }
  }
  return frontier;
}

// ---------------------------------------------------------------------------
// Self-contacts, an addition to the frontier rule: where a region meets
// itself across the ink, its growth fronts come from boundary points far
// apart (the two sides of a stroke) although the labels agree. That happens
// where an X crossing has the same region in opposite corners (the frontier
// alone gives two curves that kiss without touching) and on short pieces of
// stroke between two skeleton branches, too near the skeleton to count as
// open curves. Of each 4-adjacent pair in `near` with one region and
// sources on opposite sides (the directions to them more than 120 degrees
// apart: 180 on a stroke's centre line, less towards its end; along one
// side of a line they agree up to the chamfer's noise), the farther from the
// paper is marked.
constexpr double kSelfContactCos = -0.5;

cv::Mat SelfContacts(const cv::Mat& regions, const cv::Mat& steps, const cv::Mat& source,
                     const cv::Mat& near) {
  const int rows = regions.rows, cols = regions.cols;
  cv::Mat marks = cv::Mat::zeros(regions.size(), CV_8UC1);
  const int* r = regions.ptr<int>(0);
  const float* d = steps.ptr<float>(0);
  const int* src = source.ptr<int>(0);
  const uint8_t* n = near.ptr<uint8_t>(0);
  uint8_t* m = marks.ptr<uint8_t>(0);
  auto check = [&](int p, int q) {
    if (!n[q] || r[p] != r[q] || src[p] < 0 || src[q] < 0) return;
    const double px = src[p] % cols - p % cols, py = src[p] / cols - p / cols;
    const double qx = src[q] % cols - q % cols, qy = src[q] / cols - q / cols;
    const double dot = px * qx + py * qy;
    if (dot >= kSelfContactCos * std::sqrt((px * px + py * py) * (qx * qx + qy * qy))) return;
    m[d[p] >= d[q] ? p : q] = 255;
  };
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const int p = y * cols + x;
      if (!n[p]) continue;
      if (x + 1 < cols) check(p, p + 1);
      if (y + 1 < rows) check(p, p + cols);
    }
  }
  return marks;
}

// ---------------------------------------------------------------------------
// Holes to fill before thinning open curves: paper the ball never reached
// that is enclosed by ink (touches neither a region nor the page border),
// holds no ball, and is not round. Those are slivers between overlapping
// strokes; thinning would turn each into a loop. Holes a ball fits in, and
// round ones, are kept: a small closed loop stays a loop (loops of 8-12 px
// across at 2 px lines vanished before round holes were kept).
constexpr double kRoundHoleArea = 2.0;
cv::Mat EnclosedSlivers(const cv::Mat& paper, const TrappedBalls& balls) {
  const int rows = paper.rows, cols = paper.cols;
  cv::Mat leftover = paper.clone();
  leftover.setTo(0, balls.opened);
  // Distance of each leftover pixel to the nearest pixel outside it: the
  // radius of the largest disc a hole holds.
  const cv::Mat inside = DistanceToBackground(leftover);
  const float* radius = inside.ptr<float>(0);
  cv::Mat out = cv::Mat::zeros(paper.size(), CV_8UC1);
  const uint8_t* opened = balls.opened.ptr<uint8_t>(0);
  const uint8_t* eroded = balls.eroded.ptr<uint8_t>(0);
  uint8_t* o = out.ptr<uint8_t>(0);
  ForEachComponent(&leftover, 4, [&](const std::vector<int>& pixels) {
    float r = 0;
    for (int p : pixels) {
      const int x = p % cols, y = p / cols;
      if (x == 0 || y == 0 || x + 1 == cols || y + 1 == rows || eroded[p] ||
          opened[p - 1] || opened[p + 1] || opened[p - cols] || opened[p + cols]) {
        return;
      }
      r = std::max(r, radius[p]);
    }
    // A round hole is a small loop's inside (a pupil, a drawn dot's ring):
    // kept, thinning makes it a loop. A sliver between overlapping strokes
    // is long for its width: filled. The rule is one of shape, not size:
    // the hole's area against the disc it holds (at most 2: a hole about
    // 1.6 times longer than wide, or rounder).
    if (pixels.size() <= kRoundHoleArea * M_PI * r * r) return;
    for (int p : pixels) o[p] = 255;
  });
  return out;
}

// Whether pixel `to` is at most `steps` 8-neighbour steps from pixel `from`
// along `skeleton` (linear indices). A small breadth-first search.
bool WithinSkeletonSteps(const cv::Mat& skeleton, int from, int to, int steps) {
  const int rows = skeleton.rows, cols = skeleton.cols;
  const uint8_t* s = skeleton.ptr<uint8_t>(0);
  std::vector<int> seen{from};
  size_t layer_begin = 0;
  for (int depth = 0; depth <= steps; ++depth) {
    const size_t layer_end = seen.size();
    for (size_t i = layer_begin; i < layer_end; ++i) {
      const int p = seen[i];
      if (p == to) return true;
      if (depth == steps) continue;
      const int x = p % cols, y = p / cols;
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kRingDx[k], ny = y + kRingDy[k];
        if (nx < 0 || ny < 0 || nx >= cols || ny >= rows) continue;
        const int q = ny * cols + nx;
        if (s[q] && std::find(seen.begin(), seen.end(), q) == seen.end()) seen.push_back(q);
      }
    }
    layer_begin = layer_end;
    if (layer_begin == seen.size()) break;
  }
  return false;
}

// ---------------------------------------------------------------------------
// Open curves (thesis 4.1.1: "pixels of open curves [are] the ones that are
// at a distance greater than the local thickness of the closest skeleton
// point. We then compute the skeleton of these additional pixels using
// morphological thinning"). A stroke with paper on both sides has one region
// around it and no frontier: this is the only stage that sees it.
//
// Self-contacts (see SelfContacts) within the local thickness of the region
// skeleton join the open ink before thinning: they are the parts of open
// strokes too near the skeleton to be far, and the links of kissing curves.
//
// Each thinned piece is joined to the region skeleton from its ends (nearest
// first): an end within the local thickness + 2 px of its nearest skeleton
// pixel, or within the thickness of both lines + 2 px when the straight way
// there stays in ink, gets a straight 8-connected pixel line to it. Further
// ends of the same piece join too when they reach a part of the skeleton
// that is not, along the skeleton, next to where the piece already joins.
// Pieces with no such end stay separate.
void AddOpenCurves(const cv::Mat& ink, const cv::Mat& paper, const TrappedBalls& balls,
                   const cv::Mat& regions, const cv::Mat& steps, const cv::Mat& source,
                   cv::Mat* skeleton, cv::Mat* thickness) {
  const int rows = ink.rows, cols = ink.cols;
  const cv::Mat open_ink = ink | EnclosedSlivers(paper, balls);
  const cv::Mat region_skeleton = skeleton->clone();
  const NearestSource nearest(region_skeleton);
  const float* dist = nearest.dist().ptr<float>(0);
  const float* thick_data = thickness->ptr<float>(0);
  const float* step_data = steps.ptr<float>(0);
  cv::Mat far = cv::Mat::zeros(ink.size(), CV_8UC1);
  cv::Mat near = cv::Mat::zeros(ink.size(), CV_8UC1);
  {
    const uint8_t* o = open_ink.ptr<uint8_t>(0);
    uint8_t* f = far.ptr<uint8_t>(0);
    uint8_t* n = near.ptr<uint8_t>(0);
    for (int p = 0; p < rows * cols; ++p) {
      const int s = nearest.Nearest(p);
      const bool is_far = s < 0 || dist[p] > thick_data[s];
      if (o[p] && is_far) f[p] = 255;
      if (step_data[p] > 0 && !is_far) n[p] = 255;
    }
  }
  far |= SelfContacts(regions, steps, source, near);
  const cv::Mat pieces = Thin(far);

  // Ends of each piece: pixels with at most one neighbour in it; a piece
  // without one (a loop) offers its pixel nearest the skeleton.
  struct End {
    float dist;
    int piece;
    int index;
  };
  std::vector<End> ends;
  {
    const uint8_t* on = pieces.ptr<uint8_t>(0);
    cv::Mat unvisited = pieces.clone();
    int piece = 0;
    ForEachComponent(&unvisited, 8, [&](const std::vector<int>& pixels) {
      ++piece;
      bool has_end = false;
      End nearest_pixel{std::numeric_limits<float>::infinity(), piece, -1};
      for (int p : pixels) {
        const int x = p % cols, y = p / cols;
        int count = 0;
        for (int k = 0; k < 8; ++k) {
          const int nx = x + kRingDx[k], ny = y + kRingDy[k];
          if (nx >= 0 && ny >= 0 && nx < cols && ny < rows && on[ny * cols + nx]) ++count;
        }
        const End e{dist[p], piece, p};
        if (count <= 1) {
          ends.push_back(e);
          has_end = true;
        }
        if (e.dist < nearest_pixel.dist ||
            (e.dist == nearest_pixel.dist && e.index < nearest_pixel.index)) {
          nearest_pixel = e;
        }
      }
      if (!has_end && nearest_pixel.index >= 0) ends.push_back(nearest_pixel);
    });
  }
  std::sort(ends.begin(), ends.end(), [](const End& a, const End& b) {
    if (a.piece != b.piece) return a.piece < b.piece;
    if (a.dist != b.dist) return a.dist < b.dist;
    return a.index < b.index;
  });

  // Pieces go in first, so that joins only fill pixels around them.
  float* thick_out = thickness->ptr<float>(0);
  for (int y = 0; y < rows; ++y) {
    const uint8_t* p = pieces.ptr<uint8_t>(y);
    uint8_t* s = skeleton->ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (!p[x] || s[x]) continue;
      s[x] = 255;
      thick_out[y * cols + x] = ThicknessFromSteps(step_data[y * cols + x]);
    }
  }

  const uint8_t* opened = balls.opened.ptr<uint8_t>(0);
  std::vector<int> targets;  // skeleton pixels the current piece joins
  int current_piece = -1;
  for (const End& e : ends) {
    if (e.piece != current_piece) {
      current_piece = e.piece;
      targets.clear();
    }
    const int target = nearest.Nearest(e.index);
    if (target < 0) continue;  // no region skeleton at all
    const cv::Point from(e.index % cols, e.index / cols);
    const cv::Point to(target % cols, target / cols);
    const double dist = std::hypot(to.x - from.x, to.y - from.y);
    const double t_to = thick_data[target];
    const double t_from = ThicknessFromSteps(step_data[e.index]);
    bool join = dist <= t_to + kJoinSlackPx;
    if (!join && dist <= t_to + t_from + kJoinSlackPx) {
      join = true;
      cv::LineIterator it(ink.size(), from, to, 8);
      ++it;  // from the pixel after the end
      for (int i = 1; i + 1 < it.count && join; ++i, ++it) {
        const cv::Point p = it.pos();
        if (opened[p.y * cols + p.x]) join = false;
      }
    }
    if (!join) continue;
    const int reach = static_cast<int>(2 * (t_to + kJoinSlackPx)) + 2;
    bool new_place = true;
    for (int t : targets) {
      if (WithinSkeletonSteps(region_skeleton, t, target, reach)) new_place = false;
    }
    if (!new_place) continue;
    targets.push_back(target);
    cv::LineIterator it(ink.size(), from, to, 8);
    const int count = it.count;
    for (int i = 0; i < count; ++i, ++it) {
      const cv::Point p = it.pos();
      uint8_t& s = skeleton->at<uint8_t>(p);
      if (s) continue;
      s = 255;
      const double u = count > 1 ? double(i) / (count - 1) : 0.0;
      thickness->at<float>(p) = static_cast<float>((1 - u) * t_from + u * t_to);
    }
  }
}

StatusOr<Skeleton> Extract(const cv::Mat& gray, const SkeletonOptions& options) {
  Skeleton out;
  out.ink = Binarize(gray, options.threshold);
  const cv::Mat paper = out.ink == 0;
  out.skeleton = cv::Mat::zeros(gray.size(), CV_8UC1);
  out.thickness = cv::Mat::zeros(gray.size(), CV_32FC1);
  if (cv::countNonZero(out.ink) == 0) {
    // A blank page: one region, the paper, and nothing to skeletonize.
    out.regions = cv::Mat(gray.size(), CV_32SC1, cv::Scalar(1));
    out.num_regions = 1;
    return out;
  }

  const TrappedBalls balls = TrapBalls(paper, options.ball_radius_px);
  out.num_regions = balls.num_regions;
  cv::Mat steps, source;
  GrowRegions(balls, out.ink, &out.regions, &steps, &source);
  if (balls.num_regions >= 2) {
    out.skeleton = Thin(Frontier(out.regions, steps));
    const uint8_t* sk = out.skeleton.ptr<uint8_t>(0);
    const float* st = steps.ptr<float>(0);
    float* th = out.thickness.ptr<float>(0);
    for (int i = 0; i < gray.rows * gray.cols; ++i) {
      if (sk[i]) th[i] = ThicknessFromSteps(st[i]);
    }
  }
  if (options.open_curves) {
    AddOpenCurves(out.ink, paper, balls, out.regions, steps, source, &out.skeleton,
                  &out.thickness);
  }
  // Thinning leaves stubs at the corners of the ink; joins meet the
  // skeleton at staircase corners.
  BinaryGrid grid(out.skeleton);
  grid.PruneSpurs(out.thickness);
  grid.RemoveRedundantPixels();
  out.skeleton = grid.ToMat();
  out.dots = TakeDots(out.ink, gray, &out.skeleton);
  out.thickness.setTo(0, out.skeleton == 0);
  return out;
}

}  // namespace

namespace internal {

cv::Mat ZhangSuenThinning(const cv::Mat& mask) {
  CHECK_EQ(mask.type(), CV_8UC1);
  BinaryGrid grid(mask);
  grid.ZhangSuen();
  return grid.ToMat();
}

}  // namespace internal

double GrayAt(const cv::Mat& gray, const Vec2& p) {
  const double x = std::clamp(p.x() - 0.5, 0.0, gray.cols - 1.0);
  const double y = std::clamp(p.y() - 0.5, 0.0, gray.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), std::max(0, gray.cols - 2));
  const int y0 = std::min(static_cast<int>(y), std::max(0, gray.rows - 2));
  const int x1 = std::min(x0 + 1, gray.cols - 1), y1 = std::min(y0 + 1, gray.rows - 1);
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * gray.at<uint8_t>(y0, x0) + fx * gray.at<uint8_t>(y0, x1)) +
         fy * ((1 - fx) * gray.at<uint8_t>(y1, x0) + fx * gray.at<uint8_t>(y1, x1));
}

int InkThreshold(const cv::Mat& gray, const SkeletonOptions& options) {
  if (options.threshold >= 0) return options.threshold;
  double lo = 0, hi = 0;
  cv::minMaxLoc(gray, &lo, &hi);
  if (hi - lo < kMinOtsuContrast) return lo < 128 ? 255 : 1;
  cv::Mat ink;
  // THRESH_BINARY_INV makes ink of gray <= t, so "darker than" t + 1.
  const double t = cv::threshold(gray, ink, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  return std::clamp(static_cast<int>(t) + 1, 1, 255);
}

Status SkeletonOptions::Check() const {
  if (threshold != -1 && (threshold < 1 || threshold > 255)) {
    return InvalidArgument("SkeletonOptions.threshold = " + std::to_string(threshold) +
                           " must be -1 (Otsu) or in 1..255");
  }
  if (ball_radius_px < 1 || ball_radius_px > 64) {
    return InvalidArgument("SkeletonOptions.ball_radius_px = " +
                           std::to_string(ball_radius_px) + " must be in 1..64");
  }
  return Status::Ok();
}

StatusOr<Skeleton> ExtractSkeleton(const cv::Mat& gray, const SkeletonOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  if (gray.empty()) return InvalidArgument("ExtractSkeleton: the image is empty");
  if (gray.type() != CV_8UC1) {
    return InvalidArgument("ExtractSkeleton: the image must be 8-bit gray (CV_8UC1), not " +
                           cv::typeToString(gray.type()));
  }
  try {
    return Extract(gray, options);
  } catch (const cv::Exception& e) {
    return Internal(std::string("ExtractSkeleton: OpenCV failed: ") + e.what());
  }
}

}  // namespace parsimony::models::sketch
