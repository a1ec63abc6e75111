// ---------------------------------------------------------------------------
// Line networks by Delaunay point process (thesis 6.3.1, eq. 6.9-6.10).
// ---------------------------------------------------------------------------
#include "models/dpp/lines.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

namespace parsimony::models::dpp {

Status LineNetworkOptions::Check() const {
  std::ostringstream err;
  if (!(alpha > 0 && alpha < 1)) {
    err << "LineNetworkOptions.alpha = " << alpha << " must be in (0, 1)";
  } else if (!(mu > 0)) {
    err << "LineNetworkOptions.mu = " << mu << " must be > 0";
  } else if (!(gamma > 0 && gamma < 1)) {
    err << "LineNetworkOptions.gamma = " << gamma << " must be in (0, 1)";
  } else if (!(beta >= 0)) {
    err << "LineNetworkOptions.beta = " << beta << " must be >= 0";
  } else if (!(length_a > 0) || !(angle_a > 0)) {
    err << "LineNetworkOptions: the sigmoid steepnesses length_a and angle_a must be > 0";
  } else if (!(length_b_px > 0)) {
    err << "LineNetworkOptions.length_b_px = " << length_b_px << " must be > 0";
  } else if (!(angle_b > 0 && angle_b <= 1)) {
    err << "LineNetworkOptions.angle_b = " << angle_b << " must be in (0, 1]";
  } else if (!(smoothing_px >= 0) || !(band_px >= 0.5)) {
    err << "LineNetworkOptions: smoothing_px must be >= 0 and band_px >= 0.5";
  } else if (!(max_loop_width_px >= 0)) {
    err << "LineNetworkOptions.max_loop_width_px = " << max_loop_width_px << " must be >= 0";
  } else if (!(gradient_percentile > 0 && gradient_percentile <= 100)) {
    err << "LineNetworkOptions.gradient_percentile = " << gradient_percentile
        << " must be in (0, 100]";
  } else {
    ProcessOptions p = process;
    p.edge_marks = true;
    return p.Check();
  }
  return InvalidArgument(err.str());
}

Status LineRunOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(model.Check());
  return anneal.Check();
}

namespace {

cv::Mat Gray32(const cv::Mat& image) {
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  cv::Mat f;
  gray.convertTo(f, CV_32F, 1.0 / 255);
  return f;
}

// The bilinear blend of rows r0 and r1 at columns x0 and x1.
inline float Blend(const float* r0, const float* r1, int x0, int x1, float fx, float fy) {
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x1]);
}

float Bilinear(const cv::Mat& m, double x, double y) {
  // Pixel centres are at integer + 0.5.
  x -= 0.5;
  y -= 0.5;
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, m.cols - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, m.rows - 1);
  const int x1 = std::min(x0 + 1, m.cols - 1), y1 = std::min(y0 + 1, m.rows - 1);
  const float fx = static_cast<float>(std::clamp(x - x0, 0.0, 1.0));
  const float fy = static_cast<float>(std::clamp(y - y0, 0.0, 1.0));
  return Blend(m.ptr<float>(y0), m.ptr<float>(y1), x0, x1, fx, fy);
}

}  // namespace

LineEnergy::LineEnergy(const cv::Mat& image, const LineNetworkOptions& options)
    : options_(options) {
  cv::Mat gray = Gray32(image);
  const LinePolarity polarity = ResolvePolarity(options.polarity, image);
  if (options.smoothing_px > 0) cv::GaussianBlur(gray, gray, cv::Size(), options.smoothing_px);
  cv::Mat gx, gy;
  // Sobel / 8: the derivative per pixel.
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::Mat magnitude;
  cv::magnitude(gx, gy, magnitude);
  std::vector<float> values(magnitude.begin<float>(), magnitude.end<float>());
  const size_t k = std::min(values.size() - 1,
                            static_cast<size_t>(options.gradient_percentile / 100 * values.size()));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  // A blank image has no gradient to normalize: keep the raw scale.
  const double scale = values[k] > 1e-4 ? 1.0 / values[k] : 1.0;
  gx *= scale;
  gy *= scale;
  // The summand of eq. 6.9 depends on the edge's direction, so it cannot be
  // summed once per pixel; it can per direction: kOrientations maps, and an
  // edge reads one along its length, one sample per pixel (the hot loop of
  // every birth). The direction is off by at most half a step (7.5°),
  // which changes |∇I·n| of a well-aligned edge by under 1 %.
  //
  // The pixels an edge of a line network covers: the line it stands for is
  // a stroke of unknown half-width s, and its gradient lies on the stroke's
  // two sides, at ±s along the normal, pointing away from the centre (a
  // dark line) or towards it (a light one). The summand at p is
  // exp(−µ |∇I·n|) of the weaker of the two sides, for the best s in
  // [0.5, band_px] and the better polarity. An edge along the centre of a
  // line then scores like one along a single contour does in eq. 6.9, and
  // an edge along one flank, which sees a gradient on one side only, gets
  // nothing: edges follow centerlines, not the flanks of thick lines.
  const int scales = std::max(1, static_cast<int>(std::lround(options.band_px / 0.5)));
  for (int o = 0; o < kOrientations; ++o) {
    const double theta = M_PI * o / kOrientations;
    const double nx = -std::sin(theta), ny = std::cos(theta);
    cv::Mat out_grad(gray.size(), CV_32F), in_grad(gray.size(), CV_32F);  // E+, E−
    for (int y = 0; y < gray.rows; ++y) {
      const float* rx = gx.ptr<float>(y);
      const float* ry = gy.ptr<float>(y);
      float* ep = out_grad.ptr<float>(y);
      float* em = in_grad.ptr<float>(y);
      for (int x = 0; x < gray.cols; ++x) {
        const double g = rx[x] * nx + ry[x] * ny;
        ep[x] = static_cast<float>(std::exp(-options.mu * std::max(0.0, g)));
        em[x] = static_cast<float>(std::exp(-options.mu * std::max(0.0, -g)));
      }
    }
    cv::Mat best(gray.size(), CV_32F, cv::Scalar(1));
    for (int k = 1; k <= scales; ++k) {
      const double sh = 0.5 * k;
      // shifted(x) = map(x ± s n).
      auto shift = [&](const cv::Mat& m, double sign) {
        cv::Mat out;
        const cv::Matx23d t(1, 0, sign * sh * nx, 0, 1, sign * sh * ny);
        cv::warpAffine(m, out, t, m.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                       cv::BORDER_REPLICATE);
        return out;
      };
      const cv::Mat plus_out = shift(out_grad, +1), minus_in = shift(in_grad, -1);
      const cv::Mat plus_in = shift(in_grad, +1), minus_out = shift(out_grad, -1);
      cv::Mat dark, light;
      cv::max(plus_out, minus_in, dark);   // dark line: ∇I·n > 0 beyond +s, < 0 beyond −s
      cv::max(plus_in, minus_out, light);  // light line: the reverse
      if (polarity != LinePolarity::kLight) cv::min(best, dark, best);
      if (polarity != LinePolarity::kDark) cv::min(best, light, best);
    }
    summand_[o] = best;
  }
  // Births where some direction sees a line: 1 − the best summand.
  cv::Mat lowest = summand_[0].clone();
  for (int o = 1; o < kOrientations; ++o) cv::min(lowest, summand_[o], lowest);
  line_strength_ = 1 - lowest;
}

LinePolarity ResolvePolarity(LinePolarity polarity, const cv::Mat& image) {
  if (polarity != LinePolarity::kAuto) return polarity;
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  // The median of a 256-bin histogram.
  int hist[256] = {0};
  for (int y = 0; y < gray.rows; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int x = 0; x < gray.cols; ++x) ++hist[row[x]];
  }
  const int64_t half = static_cast<int64_t>(gray.total()) / 2;
  int64_t seen = 0;
  int median = 0;
  while (median < 255 && (seen += hist[median]) <= half) ++median;
  return median >= 128 ? LinePolarity::kDark : LinePolarity::kLight;
}

double LineEnergy::DataTerm(const Vec2& p, const Vec2& q) const {
  // The same samples, summed in the same order, whichever way the edge is
  // handed over: the energy must not depend on CGAL's orientation of it,
  // to the last bit.
  const bool swap = std::make_pair(q.x(), q.y()) < std::make_pair(p.x(), p.y());
  const Vec2& a = swap ? q : p;
  const Vec2& b = swap ? p : q;
  const Vec2 d = b - a;
  const double length = d.norm();
  if (length < 1e-9) return 1 - options_.gamma;
  const cv::Mat& m = summand_[Orientation(d)];
  const int steps = std::max(1, static_cast<int>(std::ceil(length)));
  double sum = 0;
  // The hot loop of every proposal. Inside the image's 1 px rim (both ends,
  // hence every sample) no clamp changes a value, so this path gives what
  // Bilinear gives, bit for bit, without its clamps.
  const double lo = 1.5, hi_x = m.cols - 1.5, hi_y = m.rows - 1.5;
  if (std::min(a.x(), b.x()) >= lo && std::max(a.x(), b.x()) < hi_x &&
      std::min(a.y(), b.y()) >= lo && std::max(a.y(), b.y()) < hi_y) {
    const float* data = m.ptr<float>(0);
    const size_t stride = m.step1();
    for (int s = 0; s < steps; ++s) {
      const Vec2 c = a + d * ((s + 0.5) / steps);
      const double x = c.x() - 0.5, y = c.y() - 0.5;
      const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
      const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
      const float* r0 = data + y0 * stride;
      sum += Blend(r0, r0 + stride, x0, x0 + 1, fx, fy);
    }
  } else {
    for (int s = 0; s < steps; ++s) {
      const Vec2 c = a + d * ((s + 0.5) / steps);
      sum += Bilinear(m, c.x(), c.y());
    }
  }
  return sum / steps - options_.gamma;
}

int LineEnergy::Orientation(const Vec2& direction) {
  double theta = std::atan2(direction.y(), direction.x());
  if (theta < 0) theta += M_PI;
  return static_cast<int>(std::lround(theta / (M_PI / kOrientations))) % kOrientations;
}

double LineEnergy::Support(const Vec2& p, const Vec2& direction) const {
  return Bilinear(summand_[Orientation(direction)], p.x(), p.y()) - options_.gamma;
}

void LineEnergy::ExtendFreeEnds(std::vector<Polyline>* lines) const {
  // Free ends: polyline ends that no other polyline end shares.
  std::map<std::pair<double, double>, int> count;
  for (const Polyline& l : *lines) {
    if (l.closed) {
      // A loop from a junction back to it: its vertices are no free ends.
      for (const Vec2& p : l.points) count[{p.x(), p.y()}] += 2;
      continue;
    }
    if (l.points.size() < 2) continue;
    ++count[{l.points.front().x(), l.points.front().y()}];
    ++count[{l.points.back().x(), l.points.back().y()}];
  }
  const int width = line_strength_.cols, height = line_strength_.rows;
  auto extend = [&](const Vec2& inner, Vec2* end) {
    const Vec2 d = *end - inner;
    if (d.norm() < 1e-9) return;
    const Vec2 u = d / d.norm();
    // March in 1 px steps while the line goes on (the summand of eq. 6.9
    // below γ: the gradient still runs along), at most b.
    Vec2 p = *end;
    for (int k = 0; k < static_cast<int>(options_.length_b_px); ++k) {
      const Vec2 q = p + u;
      if (q.x() <= 0 || q.y() <= 0 || q.x() >= width || q.y() >= height) break;
      if (Support(q, u) >= 0) break;
      p = q;
    }
    *end = p;
  };
  for (Polyline& l : *lines) {
    if (l.closed || l.points.size() < 2) continue;
    const size_t n = l.points.size();
    const bool front_free = count[{l.points.front().x(), l.points.front().y()}] == 1;
    const bool back_free = count[{l.points.back().x(), l.points.back().y()}] == 1;
    if (front_free) extend(l.points[1], &l.points[0]);
    if (back_free) extend(l.points[n - 2], &l.points[n - 1]);
  }
}

double LineEnergy::LengthPenalty(const Vec2& a, const Vec2& b) const {
  return Sigmoid((b - a).norm(), options_.length_a, options_.length_b_px);
}

double LineEnergy::ConnectivityPenalty(const VertexView& v) const {
  // On the stack: this runs for every vertex of every proposal's star.
  constexpr size_t kInline = 16;
  Vec2 inline_dirs[kInline];
  std::vector<Vec2> more;
  size_t count = 0;
  for (size_t i = 0; i < v.neighbours.size(); ++i) {
    if (!v.edge_marks[i]) continue;
    const Vec2 d = v.neighbours[i] - v.position;
    const double n = d.norm();
    if (n <= 1e-12) continue;
    if (count < kInline) {
      inline_dirs[count] = d / n;
    } else {
      if (more.empty()) more.assign(inline_dirs, inline_dirs + kInline);
      more.push_back(d / n);
    }
    ++count;
  }
  if (count == 0) return 0;
  if (count == 1) return 1;
  const Vec2* dirs = more.empty() ? inline_dirs : more.data();
  // Each pair of active edges leaving p pays 1 − S_{a,b}(cos θ): close to
  // 1 when the two run side by side. Summed over pairs, not only the
  // sharpest: with the maximum alone, a vertex that already has one sharp
  // pair takes any number of further near-parallel edges for free, and
  // fans of long edges along one stroke win (docs/dpp.md). A vertex with
  // two edges pays what the thesis' term gives.
  double penalty = 0;
  for (size_t i = 0; i < count; ++i) {
    for (size_t j = i + 1; j < count; ++j) {
      penalty += 1 - Sigmoid(dirs[i].dot(dirs[j]), options_.angle_a, options_.angle_b);
    }
  }
  return penalty;
}

double LineEnergy::Edge(const EdgeView& e) const {
  double u = options_.alpha * LengthPenalty(e.a, e.b);
  if (e.mark) u += (1 - options_.alpha) * DataTerm(e.a, e.b);
  return u;
}

double LineEnergy::Vertex(const VertexView& v) const {
  return options_.alpha * options_.beta * ConnectivityPenalty(v);
}

double LineEnergy::EdgeMarkProbability(const Vec2& a, const Vec2& b) const {
  // 12 makes a data term of −0.25 (a good edge) ~95 % likely, +0.5 (no
  // gradient) ~0.25 %.
  return 1.0 / (1.0 + std::exp(12 * DataTerm(a, b)));
}

std::vector<double> BirthWeights(const cv::Mat& magnitude) {
  cv::Mat blurred;
  cv::GaussianBlur(magnitude, blurred, cv::Size(), 1.5);
  const double floor = 0.1 * cv::mean(blurred)[0] + 1e-6;
  std::vector<double> w;
  w.reserve(blurred.total());
  for (int y = 0; y < blurred.rows; ++y) {
    const float* row = blurred.ptr<float>(y);
    for (int x = 0; x < blurred.cols; ++x) w.push_back(row[x] + floor);
  }
  return w;
}

std::vector<Polyline> ChainActiveEdges(const DelaunayProcess& process) {
  const Delaunay& dt = process.triangulation();
  // Adjacency by vertex id, in id order: deterministic whatever the memory
  // layout of the triangulation.
  std::map<uint32_t, std::vector<uint32_t>> adjacent;
  std::map<uint32_t, Vec2> position;
  for (auto it = dt.finite_edges_begin(); it != dt.finite_edges_end(); ++it) {
    VertexHandle a = it->first->vertex(Delaunay::ccw(it->second));
    VertexHandle b = it->first->vertex(Delaunay::cw(it->second));
    if (!process.EdgeMark(a, b)) continue;
    adjacent[a->info().id].push_back(b->info().id);
    adjacent[b->info().id].push_back(a->info().id);
    position[a->info().id] = Vec2(a->point().x(), a->point().y());
    position[b->info().id] = Vec2(b->point().x(), b->point().y());
  }
  for (auto& [id, n] : adjacent) std::sort(n.begin(), n.end());
  std::set<uint64_t> used;
  std::vector<Polyline> lines;
  auto walk = [&](uint32_t start, uint32_t next) {
    Polyline line;
    line.points.push_back(position[start]);
    uint32_t prev = start, cur = next;
    used.insert(DelaunayProcess::EdgeKey(prev, cur));
    while (true) {
      line.points.push_back(position[cur]);
      const auto& n = adjacent[cur];
      if (n.size() != 2 || cur == start) break;
      const uint32_t nxt = n[0] == prev ? n[1] : n[0];
      if (used.count(DelaunayProcess::EdgeKey(cur, nxt))) break;
      used.insert(DelaunayProcess::EdgeKey(cur, nxt));
      prev = cur;
      cur = nxt;
    }
    line.closed = cur == start && line.points.size() > 2;
    if (line.closed) line.points.pop_back();
    lines.push_back(line);
  };
  for (const auto& [id, n] : adjacent) {
    if (n.size() == 2) continue;
    for (uint32_t m : n) {
      if (!used.count(DelaunayProcess::EdgeKey(id, m))) walk(id, m);
    }
  }
  // What remains are loops through vertices of degree 2.
  for (const auto& [id, n] : adjacent) {
    for (uint32_t m : n) {
      if (!used.count(DelaunayProcess::EdgeKey(id, m))) walk(id, m);
    }
  }
  return lines;
}

namespace {

double PathLength(const Polyline& l) {
  double length = 0;
  const size_t n = l.points.size();
  for (size_t i = 0; i + 1 < n + (l.closed ? 1 : 0); ++i) {
    length += (l.points[(i + 1) % n] - l.points[i]).norm();
  }
  return length;
}

}  // namespace

int CollapseThinLoops(double max_width_px, DelaunayProcess* process,
                      std::vector<Polyline>* lines) {
  using Key = std::pair<double, double>;
  auto key = [](const Vec2& p) { return Key(p.x(), p.y()); };
  // The mean width of a closed polygon, 2·area / perimeter: a loop that
  // goes out along a stroke and comes back beside itself encloses nothing.
  auto width = [](const std::vector<Vec2>& ring) {
    double area2 = 0, perimeter = 0;
    for (size_t i = 0; i < ring.size(); ++i) {
      const Vec2& p = ring[i];
      const Vec2& q = ring[(i + 1) % ring.size()];
      area2 += p.x() * q.y() - q.x() * p.y();
      perimeter += (q - p).norm();
    }
    return perimeter > 0 ? std::fabs(area2) / perimeter : 0.0;
  };
  std::map<Key, int> ends;
  for (const Polyline& l : *lines) {
    if (l.points.size() < 2) continue;
    ++ends[key(l.points.front())];
    if (!l.closed) ++ends[key(l.points.back())];
  }
  // Segments to unmark, as pairs of points.
  std::vector<std::pair<Vec2, Vec2>> drop;
  for (const Polyline& l : *lines) {
    if (!l.closed || l.points.size() < 3 || width(l.points) > max_width_px) continue;
    // Out from the vertex it hangs from (a ring: from its point farthest
    // from the first) to the point farthest from there; the way back goes.
    const size_t n = l.points.size();
    auto farthest_from = [&](size_t from) {
      size_t best = from;
      for (size_t i = 0; i < n; ++i) {
        if ((l.points[i] - l.points[from]).squaredNorm() >
            (l.points[best] - l.points[from]).squaredNorm()) {
          best = i;
        }
      }
      return best;
    };
    const size_t start = ends[key(l.points.front())] > 1 ? 0 : farthest_from(0);
    const size_t tip = farthest_from(start);
    for (size_t i = tip; i != start; i = (i + 1) % n) {
      drop.push_back({l.points[i], l.points[(i + 1) % n]});
    }
  }
  // Bubbles: two chains between the same two vertices, side by side; the
  // longer goes.
  std::map<std::pair<Key, Key>, const Polyline*> between;
  for (const Polyline& l : *lines) {
    if (l.closed || l.points.size() < 2) continue;
    Key a = key(l.points.front()), b = key(l.points.back());
    if (a == b) continue;
    if (b < a) std::swap(a, b);
    auto [it, inserted] = between.emplace(std::make_pair(a, b), &l);
    if (inserted) continue;
    const Polyline* other = it->second;
    std::vector<Vec2> ring = l.points;
    const bool same_way = key(other->points.front()) == key(l.points.front());
    if (same_way) {
      ring.insert(ring.end(), other->points.rbegin() + 1, other->points.rend() - 1);
    } else {
      ring.insert(ring.end(), other->points.begin() + 1, other->points.end() - 1);
    }
    if (width(ring) > max_width_px) continue;
    const bool shorter = PathLength(l) < PathLength(*other);
    const Polyline* loser = shorter ? other : &l;
    for (size_t i = 0; i + 1 < loser->points.size(); ++i) {
      drop.push_back({loser->points[i], loser->points[i + 1]});
    }
    if (shorter) it->second = &l;
  }
  if (drop.empty()) return 0;
  std::map<Key, VertexHandle> handle;
  const Delaunay& dt = process->triangulation();
  for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v) {
    handle[Key(v->point().x(), v->point().y())] = v;
  }
  std::vector<std::pair<VertexHandle, VertexHandle>> edges;
  for (const auto& [p, q] : drop) edges.push_back({handle.at(key(p)), handle.at(key(q))});
  process->SetEdgeMarks(edges, 0);
  *lines = ChainActiveEdges(*process);
  return static_cast<int>(edges.size());
}

StatusOr<LineNetwork> ExtractLineNetwork(const cv::Mat& image, const LineRunOptions& options,
                                         ParallelExecutor& executor,
                                         const TemperingCallback& callback,
                                         RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp lines", 8));
  auto energy = std::make_shared<LineEnergy>(image, options.model);
  ProcessOptions po = options.model.process;
  po.edge_marks = true;
  po.face_marks = false;
  auto problem = std::make_shared<ProcessProblem>(
      image.cols, image.rows, BirthWeights(energy->line_strength()), energy, po);
  const DelaunayProcess::Snapshot best =
      Anneal(problem, options.anneal, executor, callback, summary);
  DelaunayProcess process(problem);
  process.Restore(best);
  LineNetwork out;
  if (options.model.drop_unsupported_edges) {
    std::vector<std::pair<VertexHandle, VertexHandle>> drop;
    const Delaunay& dt = process.triangulation();
    for (auto it = dt.finite_edges_begin(); it != dt.finite_edges_end(); ++it) {
      VertexHandle a = it->first->vertex(Delaunay::ccw(it->second));
      VertexHandle b = it->first->vertex(Delaunay::cw(it->second));
      if (!process.EdgeMark(a, b)) continue;
      const Vec2 pa(a->point().x(), a->point().y()), pb(b->point().x(), b->point().y());
      if (energy->DataTerm(pa, pb) > 0) drop.push_back({a, b});
    }
    process.SetEdgeMarks(drop, 0);
    out.num_dropped_edges = static_cast<int>(drop.size());
  }
  out.lines = ChainActiveEdges(process);
  if (options.model.max_loop_width_px > 0) {
    for (int pass = 0; pass < 3; ++pass) {
      const int dropped =
          CollapseThinLoops(options.model.max_loop_width_px, &process, &out.lines);
      if (dropped == 0) break;
      out.num_dropped_edges += dropped;
    }
  }
  if (options.model.extend_free_ends) energy->ExtendFreeEnds(&out.lines);
  out.num_points = process.num_points();
  out.num_active_edges = static_cast<int>(best.edges.size()) - out.num_dropped_edges;
  return out;
}

}  // namespace parsimony::models::dpp
