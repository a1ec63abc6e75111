#include "models/clipart/finalize.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <potracelib.h>

namespace parsimony::models::clipart {
namespace {

// Border pixels (outside every region's interior) to the region, among
// those within the erosion radius, whose stack fits them best.
cv::Mat AssignBorders(const cv::Mat& bgr, const Segmentation& seg, const Decomposition& d,
                      int radius) {
  cv::Mat out = seg.labels.clone();
  const int w = seg.width, h = seg.height;
  std::vector<std::vector<const LayerParams*>> stacks(seg.regions.size());
  for (size_t r = 0; r < seg.regions.size(); ++r) stacks[r] = d.Layers(d.stacks[r]);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (seg.interior.at<uint8_t>(y, x)) continue;
      int candidates[16];
      int n = 0;
      for (int dy = -radius; dy <= radius && n < 16; ++dy) {
        for (int dx = -radius; dx <= radius && n < 16; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const int l = seg.labels.at<int>(yy, xx);
          if (std::find(candidates, candidates + n, l) == candidates + n) candidates[n++] = l;
        }
      }
      if (n <= 1) continue;
      const Color c = PixelColor(bgr, x, y);
      const Eigen::Vector2d q = seg.frame.Normalize(x + 0.5, y + 0.5);
      int best = seg.labels.at<int>(y, x);
      double best_e = (Composite(stacks[best], q) - c).squaredNorm();
      for (int k = 0; k < n; ++k) {
        const double e = (Composite(stacks[candidates[k]], q) - c).squaredNorm();
        if (e < best_e) {
          best_e = e;
          best = candidates[k];
        }
      }
      out.at<int>(y, x) = best;
    }
  }
  return out;
}

cv::Mat LayerMask(const cv::Mat& labels, const std::vector<bool>& has) {
  cv::Mat mask(labels.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x) m[x] = has[row[x]] ? 255 : 0;
  }
  return mask;
}

// Holes of an opaque layer whose every pixel shows an opaque layer above
// it become part of it.
void ExtendUnder(cv::Mat& mask, const cv::Mat& labels, const Decomposition& d, int layer) {
  const int pos = d.Position(layer);
  cv::Mat outside = mask == 0, components;
  const int n = cv::connectedComponents(outside, components, 4, CV_32S);
  std::vector<bool> ok(n, true);
  ok[0] = false;  // the layer itself
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      const int c = components.at<int>(y, x);
      if (c == 0 || !ok[c]) continue;
      const bool edge = x == 0 || y == 0 || x + 1 == mask.cols || y + 1 == mask.rows;
      if (edge || d.Position(d.stacks[labels.at<int>(y, x)][0]) < pos) ok[c] = false;
    }
  }
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      if (ok[components.at<int>(y, x)]) mask.at<uint8_t>(y, x) = 255;
    }
  }
}

// The opaque layer's mask grown by `px` into pixels whose own opaque layer
// is drawn above it. Two opaque layers that abut along an edge both
// antialias it, and what is under them shows through the seam (a hairline
// of the background round every shape); with the lower layer tucked under
// the upper one, the seam shows the lower layer's own colour.
void TuckUnder(cv::Mat& mask, const cv::Mat& labels, const Decomposition& d, int layer, int px) {
  if (px <= 0) return;
  const int pos = d.Position(layer);
  cv::Mat grown;
  cv::dilate(mask, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * px + 1, 2 * px + 1}));
  for (int y = 0; y < mask.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    const uint8_t* g = grown.ptr<uint8_t>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] || !g[x]) continue;
      if (d.Position(d.stacks[row[x]][0]) > pos) m[x] = 255;
    }
  }
}

LinearGradient GradientOver(const LayerParams& l, const cv::Mat& mask, const Frame& frame,
                            double* min_alpha, double* max_alpha) {
  double lo = 1e300, hi = -1e300;
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const double s = l.S(frame.Normalize(x + 0.5, y + 0.5));
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
  }
  if (lo > hi) lo = hi = 0;
  const Eigen::Vector2d o(std::cos(l.theta()), std::sin(l.theta()));
  const Eigen::Vector2d centre(frame.cx, frame.cy);
  LinearGradient g;
  g.p0 = centre + frame.scale * lo * o;
  g.p1 = centre + frame.scale * hi * o;
  const Color c0 = l.ColorAt(lo), c1 = l.ColorAt(hi);
  g.from = {c0[0], c0[1], c0[2], l.AlphaAt(lo)};
  g.to = {c1[0], c1[1], c1[2], l.AlphaAt(hi)};
  *min_alpha = std::min(g.from.a, g.to.a);
  *max_alpha = std::max(g.from.a, g.to.a);
  if (hi - lo < 1e-9) g.p1 = g.p0;
  return g;
}

}  // namespace

Status FinalizeOptions::Check() const {
  std::ostringstream err;
  if (border_radius_px < 0 || border_radius_px > 16) {
    err << "FinalizeOptions.border_radius_px = " << border_radius_px << " must be in [0, 16]";
  } else if (tuck_under_px < 0 || tuck_under_px > 8) {
    err << "FinalizeOptions.tuck_under_px = " << tuck_under_px << " must be in [0, 8]";
  } else if (turd_size_px < 0) {
    err << "FinalizeOptions.turd_size_px = " << turd_size_px << " must be >= 0";
  } else if (!(alpha_max >= 0 && alpha_max <= 1.334)) {
    err << "FinalizeOptions.alpha_max = " << alpha_max << " must be in [0, 1.334]";
  } else if (!(opt_tolerance >= 0)) {
    err << "FinalizeOptions.opt_tolerance = " << opt_tolerance << " must be >= 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

StatusOr<std::vector<BezierPath>> TraceMask(const cv::Mat& mask, const FinalizeOptions& options) {
  CHECK_EQ(mask.type(), CV_8U);
  constexpr int kBits = 8 * sizeof(potrace_word);
  potrace_bitmap_t bitmap;
  bitmap.w = mask.cols;
  bitmap.h = mask.rows;
  bitmap.dy = (mask.cols + kBits - 1) / kBits;
  std::vector<potrace_word> words(static_cast<size_t>(bitmap.dy) * mask.rows, 0);
  bitmap.map = words.data();
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* row = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (row[x]) {
        words[static_cast<size_t>(y) * bitmap.dy + x / kBits] |=
            potrace_word{1} << (kBits - 1 - x % kBits);
      }
    }
  }
  std::unique_ptr<potrace_param_t, void (*)(potrace_param_t*)> param(potrace_param_default(),
                                                                    potrace_param_free);
  if (!param) return Internal("potrace: out of memory");
  param->turdsize = options.turd_size_px;
  param->alphamax = options.alpha_max;
  param->opticurve = 1;
  param->opttolerance = options.opt_tolerance;
  std::unique_ptr<potrace_state_t, void (*)(potrace_state_t*)> state(
      potrace_trace(param.get(), &bitmap), potrace_state_free);
  if (!state || state->status != POTRACE_STATUS_OK) return Internal("potrace failed to trace");
  std::vector<BezierPath> out;
  for (const potrace_path_t* p = state->plist; p; p = p->next) {
    const potrace_curve_t& c = p->curve;
    if (c.n == 0) continue;
    BezierPath path;
    path.closed = true;
    auto v = [](const potrace_dpoint_t& d) { return Vec2(d.x, d.y); };
    Vec2 at = v(c.c[c.n - 1][2]);
    for (int i = 0; i < c.n; ++i) {
      if (c.tag[i] == POTRACE_CURVETO) {
        path.pieces.emplace_back(std::vector<Vec2>{at, v(c.c[i][0]), v(c.c[i][1]), v(c.c[i][2])});
      } else {
        path.pieces.emplace_back(std::vector<Vec2>{at, v(c.c[i][1])});
        path.pieces.emplace_back(std::vector<Vec2>{v(c.c[i][1]), v(c.c[i][2])});
      }
      at = v(c.c[i][2]);
    }
    out.push_back(std::move(path));
  }
  return out;
}

StatusOr<Finalized> FinalizeLayers(const cv::Mat& bgr, const Segmentation& seg,
                                   const Decomposition& d, const FinalizeOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  Finalized out;
  out.labels = AssignBorders(bgr, seg, d, std::max(1, options.border_radius_px));

  out.render = cv::Mat(bgr.size(), CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const Color c = Composite(d.Layers(d.stacks[out.labels.at<int>(y, x)]),
                                seg.frame.Normalize(x + 0.5, y + 0.5));
      out.render.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * c[2]),
                                                 cv::saturate_cast<uint8_t>(255 * c[1]),
                                                 cv::saturate_cast<uint8_t>(255 * c[0]));
    }
  }

  for (int l : d.order) {
    std::vector<bool> has(seg.regions.size(), false);
    ClipartLayer layer;
    for (size_t r = 0; r < d.stacks.size(); ++r) {
      if (std::find(d.stacks[r].begin(), d.stacks[r].end(), l) != d.stacks[r].end()) {
        has[r] = true;
        ++layer.regions;
      }
    }
    cv::Mat mask = LayerMask(out.labels, has);
    layer.opaque = d.layers[l].opaque;
    if (options.extend_under && layer.opaque) ExtendUnder(mask, out.labels, d, l);
    if (layer.opaque) TuckUnder(mask, out.labels, d, l, options.tuck_under_px);
    layer.area_px = cv::countNonZero(mask);
    if (layer.area_px == 0) continue;
    StatusOr<std::vector<BezierPath>> outline = TraceMask(mask, options);
    if (!outline.ok()) return outline.status();
    layer.shape.outline = std::move(*outline);
    layer.shape.fill =
        GradientOver(d.layers[l], mask, seg.frame, &layer.min_opacity, &layer.max_opacity);
    layer.mask = mask;
    out.layers.push_back(std::move(layer));
  }
  return out;
}

}  // namespace parsimony::models::clipart
