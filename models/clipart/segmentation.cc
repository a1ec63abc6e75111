#include "models/clipart/segmentation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "engine/rng.h"

namespace parsimony::models::clipart {
namespace {

// Regions of 4-connected pixels whose neighbours differ by at most `tol` in
// every channel (floating range: the colour may drift along a gradient).
//
// Pairwise steps alone leak: an anti-aliased edge, or a shape's tip that
// fades over several pixels, offers a path of small steps from one colour
// to the other, and one such path joins two layers' regions (on a generated
// clipart, a pink shape seen through two semi-transparent layers joined the
// layers' own regions). So a pixel one of whose 8 neighbours differs by
// more than `tol` is an edge pixel, and regions grow over the other, smooth
// pixels first; a path now leaks only where colours blend over more than
// contrast / tol pixels. Edge pixels then join, over at most kEdgeDepth
// steps, the neighbouring region closest in colour, so that regions keep
// their extent (the merge of thin regions after this measures it: left as
// strips of their own, edge pixels made a shape's tip too thin to keep);
// edge pixels farther from any smooth pixel (noise, steep ramps) grow among
// themselves as before.
cv::Mat GrowRegions(const cv::Mat& image, int tol) {
  // An anti-aliased edge marks the pixels on both sides of its blend: a
  // band about three pixels wide.
  constexpr int kEdgeDepth = 3;
  const int w = image.cols, h = image.rows, ch = image.channels();
  cv::Mat labels(h, w, CV_32S, cv::Scalar(-1));
  auto distance = [&](int a, int b) {
    const uint8_t* pa = image.data + static_cast<size_t>(a) * ch;
    const uint8_t* pb = image.data + static_cast<size_t>(b) * ch;
    int d = 0;
    for (int c = 0; c < ch; ++c) d = std::max(d, std::abs(int{pa[c]} - int{pb[c]}));
    return d;
  };
  auto neighbours4 = [&](int p, int nb[4]) {
    const int x = p % w, y = p / w;
    nb[0] = x > 0 ? p - 1 : -1;
    nb[1] = x + 1 < w ? p + 1 : -1;
    nb[2] = y > 0 ? p - w : -1;
    nb[3] = y + 1 < h ? p + w : -1;
  };
  std::vector<uint8_t> edge(static_cast<size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int p = y * w + x;
      for (int ny = std::max(0, y - 1); ny <= std::min(h - 1, y + 1) && !edge[p]; ++ny) {
        for (int nx = std::max(0, x - 1); nx <= std::min(w - 1, x + 1); ++nx) {
          if (distance(p, ny * w + nx) > tol) edge[p] = 1;
        }
      }
    }
  }
  int* lab = labels.ptr<int>();
  int next = 0;
  std::vector<int> queue;
  auto grow = [&](uint8_t kind) {
    for (int start = 0; start < w * h; ++start) {
      if (lab[start] >= 0 || edge[start] != kind) continue;
      lab[start] = next;
      queue.assign(1, start);
      for (size_t head = 0; head < queue.size(); ++head) {
        int nb[4];
        neighbours4(queue[head], nb);
        for (int q : nb) {
          if (q >= 0 && lab[q] < 0 && edge[q] == kind && distance(queue[head], q) <= tol) {
            lab[q] = next;
            queue.push_back(q);
          }
        }
      }
      ++next;
    }
  };
  grow(0);
  for (int depth = 0; depth < kEdgeDepth; ++depth) {
    std::vector<std::pair<int, int>> joins;
    for (int p = 0; p < w * h; ++p) {
      if (lab[p] >= 0) continue;
      int nb[4], best = -1, best_d = 1 << 30;
      neighbours4(p, nb);
      for (int q : nb) {
        if (q < 0 || lab[q] < 0) continue;
        const int dq = distance(p, q);
        if (dq < best_d) {
          best_d = dq;
          best = lab[q];
        }
      }
      if (best >= 0) joins.emplace_back(p, best);
    }
    for (const auto& [p, l] : joins) lab[p] = l;
  }
  grow(1);
  return labels;
}

// 255 where every 4-neighbour has the same label.
cv::Mat NotBoundary(const cv::Mat& labels) {
  const int w = labels.cols, h = labels.rows;
  cv::Mat out(h, w, CV_8U, cv::Scalar(255));
  for (int y = 0; y < h; ++y) {
    const int* row = labels.ptr<int>(y);
    const int* below = y + 1 < h ? labels.ptr<int>(y + 1) : nullptr;
    for (int x = 0; x < w; ++x) {
      const bool right = x + 1 < w && row[x + 1] != row[x];
      const bool down = below && below[x] != row[x];
      if (right) out.at<uint8_t>(y, x) = out.at<uint8_t>(y, x + 1) = 0;
      if (down) out.at<uint8_t>(y, x) = out.at<uint8_t>(y + 1, x) = 0;
    }
  }
  return out;
}

cv::Mat Interior(const cv::Mat& labels, int erosion_px) {
  if (erosion_px == 0) return cv::Mat(labels.size(), CV_8U, cv::Scalar(255));
  cv::Mat dist;
  cv::distanceTransform(NotBoundary(labels), dist, cv::DIST_L2, 3);
  return dist > erosion_px;
}

// Renumbers labels 0..n-1 in raster order of first appearance.
int Compact(cv::Mat& labels) {
  std::map<int, int> ids;
  int* lab = labels.ptr<int>();
  for (int i = 0; i < labels.cols * labels.rows; ++i) {
    auto it = ids.emplace(lab[i], static_cast<int>(ids.size())).first;
    lab[i] = it->second;
  }
  return static_cast<int>(ids.size());
}

struct Stats {
  std::vector<int64_t> area, interior;
  std::vector<Color> sum;
  std::vector<std::map<int, int64_t>> border;  // neighbour -> shared edges
};

Stats Measure(const cv::Mat& bgr, const cv::Mat& labels, const cv::Mat& interior, int n) {
  Stats s;
  s.area.assign(n, 0);
  s.interior.assign(n, 0);
  s.sum.assign(n, Color::Zero());
  s.border.resize(n);
  const int w = labels.cols, h = labels.rows;
  for (int y = 0; y < h; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < w; ++x) {
      const int l = row[x];
      ++s.area[l];
      s.sum[l] += PixelColor(bgr, x, y);
      if (interior.at<uint8_t>(y, x)) ++s.interior[l];
      if (x + 1 < w && row[x + 1] != l) {
        ++s.border[l][row[x + 1]];
        ++s.border[row[x + 1]][l];
      }
      if (y + 1 < h) {
        const int d = labels.at<int>(y + 1, x);
        if (d != l) {
          ++s.border[l][d];
          ++s.border[d][l];
        }
      }
    }
  }
  return s;
}

// Merges regions that are too small, or too thin to keep a pixel after
// erosion, into their most similar neighbour, until none is left. Returns
// the pixels that changed region: they join their neighbour's domain, but
// they are not its colour (a sliver of another layer poking out under a
// shape, a speck of noise), and fitted as if they were they pull the
// neighbour's layers off the truth. Colour distance does not tell such a
// sliver from the thin rim of a shaded shape (0.06-0.08 against 0.09 in
// squared RGB on the generated cliparts and an emoji), so none is fitted.
cv::Mat MergeSmall(const cv::Mat& bgr, cv::Mat& labels, const SegmentationOptions& o) {
  const int64_t min_area = std::max<int64_t>(
      o.min_region_px, static_cast<int64_t>(o.min_region_fraction * labels.total()));
  cv::Mat merged(labels.size(), CV_8U, cv::Scalar(0));
  for (int pass = 0; pass < 32; ++pass) {
    const int n = Compact(labels);
    if (n == 1) return merged;
    const Stats s = Measure(bgr, labels, Interior(labels, o.erosion_px), n);
    auto small = [&](int r) { return s.area[r] < min_area || s.interior[r] == 0; };
    std::vector<int> target(n);
    std::iota(target.begin(), target.end(), 0);
    bool any = false;
    for (int r = 0; r < n; ++r) {
      if (!small(r) || s.border[r].empty()) continue;
      const Color mean = s.sum[r] / s.area[r];
      int best = -1;
      double best_d = 1e300;
      for (const auto& [q, len] : s.border[r]) {
        // Prefer regions that stay; among small ones only larger ones, so
        // that merges never form a cycle.
        const bool ok = !small(q) || s.area[q] > s.area[r] || (s.area[q] == s.area[r] && q < r);
        if (!ok) continue;
        const double d = (s.sum[q] / s.area[q] - mean).squaredNorm() + (small(q) ? 10.0 : 0.0);
        if (d < best_d) {
          best_d = d;
          best = q;
        }
      }
      if (best >= 0) {
        target[r] = best;
        any = true;
      }
    }
    if (!any) return merged;
    auto root = [&](int r) {
      while (target[r] != r) r = target[r];
      return r;
    };
    int* lab = labels.ptr<int>();
    uint8_t* moved = merged.ptr<uint8_t>();
    for (size_t i = 0; i < labels.total(); ++i) {
      const int to = root(lab[i]);
      if (to != lab[i]) moved[i] = 255;
      lab[i] = to;
    }
  }
  return merged;
}

std::vector<XJunction> FindXJunctions(const Segmentation& seg) {
  const cv::Mat& labels = seg.labels;
  const int w = labels.cols, h = labels.rows;
  const cv::Mat boundary = NotBoundary(labels);
  std::map<std::array<int, 4>, cv::Point> found;
  // The window reaches 4 px from the point: the region growing hands the
  // thin tips of regions at a crossing (all edge pixels) to their
  // neighbours, so the four regions meet a few pixels apart (with 2 px, a
  // generated clipart's shape lost both its X-junctions and came out
  // semi-transparent; over 50 generated cliparts 4 px gave 88 of 95
  // opacities within 0.05 against 82 with 2 px, the true layer count on 46
  // against 47).
  constexpr int R = 4;
  for (int y = R; y + R < h; ++y) {
    for (int x = R; x + R < w; ++x) {
      if (boundary.at<uint8_t>(y, x)) continue;
      std::array<int, 4> set{};
      int n = 0;
      bool more = false;
      for (int dy = -R; dy <= R && !more; ++dy) {
        for (int dx = -R; dx <= R; ++dx) {
          const int l = labels.at<int>(y + dy, x + dx);
          if (std::find(set.begin(), set.begin() + n, l) != set.begin() + n) continue;
          if (n == 4) {
            more = true;
            break;
          }
          set[n++] = l;
        }
      }
      if (more || n != 4) continue;
      std::sort(set.begin(), set.end());
      found.emplace(set, cv::Point(x, y));
    }
  }
  std::vector<XJunction> out;
  for (const auto& [set, at] : found) {
    // Cyclic order by the angle of each region's pixels around the point.
    std::array<std::pair<double, int>, 4> angle{};
    for (int k = 0; k < 4; ++k) {
      double sx = 0, sy = 0;
      for (int dy = -4; dy <= 4; ++dy) {
        for (int dx = -4; dx <= 4; ++dx) {
          const int xx = at.x + dx, yy = at.y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          if (labels.at<int>(yy, xx) == set[k]) {
            sx += dx;
            sy += dy;
          }
        }
      }
      angle[k] = {std::atan2(sy, sx), set[k]};
    }
    std::sort(angle.begin(), angle.end());
    XJunction j;
    for (int k = 0; k < 4; ++k) j.regions[k] = angle[k].second;
    bool cycle = true;
    for (int k = 0; k < 4 && cycle; ++k) {
      const auto& nb = seg.neighbours[j.regions[k]];
      cycle = std::binary_search(nb.begin(), nb.end(), j.regions[(k + 1) % 4]);
    }
    if (!cycle) continue;
    j.at = cv::Point2d(at.x + 0.5, at.y + 0.5);
    out.push_back(j);
  }
  return out;
}

StatusOr<Segmentation> Finish(const cv::Mat& bgr, cv::Mat labels, const SegmentationOptions& o,
                              uint64_t seed) {
  const cv::Mat merged = MergeSmall(bgr, labels, o);
  const int n = Compact(labels);
  if (n > o.max_regions) {
    std::ostringstream err;
    err << "the image segments into " << n << " regions, more than --max-regions "
        << o.max_regions << ": raise --max-regions, smooth it with --mean-shift, raise "
        << "--color-tolerance, or give a coarser --segmentation";
    return InvalidArgument(err.str());
  }
  Segmentation seg;
  seg.width = bgr.cols;
  seg.height = bgr.rows;
  seg.frame = Frame(bgr.cols, bgr.rows);
  seg.labels = labels;
  seg.interior = Interior(labels, o.erosion_px);
  const Stats s = Measure(bgr, labels, seg.interior, n);
  seg.regions.resize(n);
  seg.neighbours.resize(n);
  // The pixels fitted: the interior less what merged in. Merged pixels stay
  // in the interior that the finalization keeps where it is: a thin piece
  // was merged into the neighbour most like it, which is where it is drawn.
  std::vector<std::vector<int>> pixels(n), fallback(n);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int l = labels.at<int>(y, x);
      if (x == 0 || y == 0 || x + 1 == labels.cols || y + 1 == labels.rows) {
        ++seg.regions[l].image_border_px;
      }
      // A region left without interior (nothing to merge into) keeps all
      // its pixels.
      if (seg.interior.at<uint8_t>(y, x) || s.interior[l] == 0) {
        (merged.at<uint8_t>(y, x) ? fallback : pixels)[l].push_back(y * labels.cols + x);
      }
    }
  }
  // A region whose every interior pixel merged in (nothing else of it left).
  for (int r = 0; r < n; ++r) {
    if (pixels[r].empty()) pixels[r].swap(fallback[r]);
  }
  Rng rng(StreamKey{seed, 0, 0, 0, 0x5345474d});  // "SEGM"
  // All of a region's pixels when it has few, else `count` drawn at random.
  auto draw = [&](const std::vector<int>& from, int count) {
    std::vector<Sample> out;
    const int m = static_cast<int>(from.size());
    for (int k = 0; k < std::min(m, count); ++k) {
      const int p = m <= count ? from[k] : from[rng.UniformInt(static_cast<uint64_t>(m))];
      const int x = p % labels.cols, y = p / labels.cols;
      out.push_back({seg.frame.Normalize(x + 0.5, y + 0.5), PixelColor(bgr, x, y)});
    }
    return out;
  };
  for (int r = 0; r < n; ++r) {
    Region& region = seg.regions[r];
    region.area = s.area[r];
    region.interior_area = static_cast<int64_t>(pixels[r].size());
    region.samples = draw(pixels[r], o.search_samples);
    region.refit_samples = draw(pixels[r], o.refit_samples);
    region.mean = Color::Zero();
    for (const Sample& x : region.refit_samples) region.mean += x.color;
    if (!region.refit_samples.empty()) region.mean /= region.refit_samples.size();
    for (const auto& [q, len] : s.border[r]) seg.neighbours[r].push_back(q);
  }
  seg.xjunctions = FindXJunctions(seg);
  return seg;
}

}  // namespace

Status SegmentationOptions::Check() const {
  std::ostringstream err;
  if (color_tolerance < 0 || color_tolerance > 255) {
    err << "SegmentationOptions.color_tolerance = " << color_tolerance << " must be in [0, 255]";
  } else if (!(min_region_fraction >= 0 && min_region_fraction <= 0.1)) {
    err << "SegmentationOptions.min_region_fraction = " << min_region_fraction
        << " must be in [0, 0.1]";
  } else if (erosion_px < 0 || erosion_px > 16) {
    err << "SegmentationOptions.erosion_px = " << erosion_px << " must be in [0, 16]";
  } else if (max_regions < 1) {
    err << "SegmentationOptions.max_regions = " << max_regions << " must be >= 1";
  } else if (search_samples < 8 || refit_samples < 8) {
    err << "SegmentationOptions.search_samples and refit_samples must be >= 8";
  } else if (!(mean_shift_spatial_px > 0 && mean_shift_color > 0)) {
    err << "SegmentationOptions.mean_shift radii must be > 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

StatusOr<Segmentation> Segment(const cv::Mat& bgr, const SegmentationOptions& options,
                               uint64_t seed) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  CHECK_EQ(bgr.type(), CV_8UC3);
  cv::Mat source = bgr;
  if (options.mean_shift) {
    cv::pyrMeanShiftFiltering(bgr, source, options.mean_shift_spatial_px, options.mean_shift_color);
  }
  if (!source.isContinuous()) source = source.clone();
  return Finish(bgr, GrowRegions(source, options.color_tolerance), options, seed);
}

StatusOr<Segmentation> SegmentFromLabels(const cv::Mat& bgr, const cv::Mat& label_image,
                                         const SegmentationOptions& options, uint64_t seed) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  CHECK_EQ(bgr.type(), CV_8UC3);
  if (label_image.size() != bgr.size()) {
    std::ostringstream err;
    err << "the segmentation is " << label_image.cols << "x" << label_image.rows
        << " but the image is " << bgr.cols << "x" << bgr.rows
        << ": give a label image of the image's size";
    return InvalidArgument(err.str());
  }
  if (label_image.depth() != CV_8U) {
    return InvalidArgument("the segmentation must be an 8-bit image, one colour per region");
  }
  return Finish(bgr, GrowRegions(label_image.isContinuous() ? label_image : label_image.clone(), 0),
                options, seed);
}

}  // namespace parsimony::models::clipart
