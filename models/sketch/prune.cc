#include "models/sketch/prune.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <glog/logging.h>

namespace parsimony::models::sketch {
namespace {

double Length(const PixelChain& c) {
  double l = 0;
  for (size_t i = 1; i < c.points.size(); ++i) l += (c.points[i] - c.points[i - 1]).norm();
  return l;
}

// Unit direction of the edge leaving node v, over its first few pixels.
Vec2 DirectionFrom(const TopoGraph::Edge& e, int v) {
  const auto& p = e.pixels.points;
  const bool forward = e.from == v;
  const Vec2 origin = forward ? p.front() : p.back();
  const double reach = std::min(10.0, 0.5 * Length(e.pixels));
  Vec2 target = origin;
  double walked = 0;
  for (size_t i = 1; i < p.size(); ++i) {
    const Vec2& a = forward ? p[i - 1] : p[p.size() - i];
    const Vec2& b = forward ? p[i] : p[p.size() - 1 - i];
    walked += (b - a).norm();
    target = b;
    if (walked >= reach) break;
  }
  const Vec2 d = target - origin;
  return d.norm() > 0 ? Vec2(d.normalized()) : Vec2(1, 0);
}

// Rebuilds the graph without removed edges, joining degree-2 nodes.
void Compact(const std::vector<bool>& removed, TopoGraph* g) {
  std::vector<TopoGraph::Edge> edges;
  for (size_t e = 0; e < g->edges.size(); ++e) {
    if (!removed[e]) edges.push_back(std::move(g->edges[e]));
  }
  std::vector<int> degree(g->nodes.size(), 0);
  for (const auto& e : edges) {
    ++degree[e.from];
    ++degree[e.to];
  }
  // Join the two edges at each node of degree 2 (not a loop's own node).
  bool joined = true;
  while (joined) {
    joined = false;
    for (int v = 0; v < static_cast<int>(g->nodes.size()) && !joined; ++v) {
      if (degree[v] != 2) continue;
      int a = -1, b = -1;
      for (int e = 0; e < static_cast<int>(edges.size()); ++e) {
        if (edges[e].from != v && edges[e].to != v) continue;
        if (edges[e].from == v && edges[e].to == v) {
          a = b = -2;  // a loop through v: leave it
          break;
        }
        (a == -1 ? a : b) = e;
      }
      if (a < 0 || b < 0) continue;
      TopoGraph::Edge ea = edges[a], eb = edges[b];
      if (ea.from == v) {  // make ea end at v
        std::reverse(ea.pixels.points.begin(), ea.pixels.points.end());
        std::reverse(ea.pixels.thickness.begin(), ea.pixels.thickness.end());
        std::swap(ea.from, ea.to);
      }
      if (eb.to == v) {  // make eb start at v
        std::reverse(eb.pixels.points.begin(), eb.pixels.points.end());
        std::reverse(eb.pixels.thickness.begin(), eb.pixels.thickness.end());
        std::swap(eb.from, eb.to);
      }
      ea.pixels.points.insert(ea.pixels.points.end(), eb.pixels.points.begin() + 1,
                              eb.pixels.points.end());
      ea.pixels.thickness.insert(ea.pixels.thickness.end(), eb.pixels.thickness.begin() + 1,
                                 eb.pixels.thickness.end());
      ea.to = eb.to;
      edges[std::min(a, b)] = std::move(ea);
      edges.erase(edges.begin() + std::max(a, b));
      degree[v] = 0;
      joined = true;
    }
  }
  // Renumber the nodes still in use, in their old order.
  std::vector<int> map(g->nodes.size(), -1);
  std::vector<TopoGraph::Node> nodes;
  for (auto& e : edges) {
    for (int* v : {&e.from, &e.to}) {
      if (map[*v] < 0) {
        map[*v] = -2;  // mark used
      }
    }
  }
  for (size_t v = 0; v < g->nodes.size(); ++v) {
    if (map[v] == -2) {
      map[v] = static_cast<int>(nodes.size());
      nodes.push_back(g->nodes[v]);
      nodes.back().degree = 0;
    }
  }
  for (auto& e : edges) {
    e.from = map[e.from];
    e.to = map[e.to];
    ++nodes[e.from].degree;
    ++nodes[e.to].degree;
  }
  g->nodes = std::move(nodes);
  g->edges = std::move(edges);
}

}  // namespace

Status PruneOptions::Check() const {
  std::ostringstream err;
  if (!(max_length_px >= 0)) {
    err << "PruneOptions.max_length_px = " << max_length_px << " must be >= 0";
  } else if (!(max_stub_px >= 0)) {
    err << "PruneOptions.max_stub_px = " << max_stub_px << " must be >= 0";
  } else if (!(max_angle_deg >= 0 && max_angle_deg <= 90)) {
    err << "PruneOptions.max_angle_deg = " << max_angle_deg << " must be in [0, 90]";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

int PruneSpurs(const PruneOptions& options, TopoGraph* g) {
  if (options.max_length_px <= 0) return 0;
  const double cos_limit = std::cos(options.max_angle_deg * M_PI / 180);
  int total = 0;
  for (int round = 0; round < 8; ++round) {
    std::vector<int> degree(g->nodes.size(), 0);
    std::vector<std::vector<int>> at(g->nodes.size());
    for (int e = 0; e < static_cast<int>(g->edges.size()); ++e) {
      ++degree[g->edges[e].from];
      ++degree[g->edges[e].to];
      at[g->edges[e].from].push_back(e);
      if (g->edges[e].to != g->edges[e].from) at[g->edges[e].to].push_back(e);
    }
    std::vector<bool> removed(g->edges.size(), false);
    int count = 0;
    for (int v = 0; v < static_cast<int>(g->nodes.size()); ++v) {
      if (degree[v] < 3) continue;
      // Shortest spurs first, so that of two fanned strokes the longer stays.
      std::vector<std::pair<double, int>> spurs;
      for (int e : at[v]) {
        const auto& edge = g->edges[e];
        const int other = edge.from == v ? edge.to : edge.from;
        if (other == v || degree[other] != 1) continue;
        const double len = Length(edge.pixels);
        if (len <= options.max_length_px) spurs.push_back({len, e});
      }
      std::sort(spurs.begin(), spurs.end());
      int left = degree[v];
      for (const auto& [len, e] : spurs) {
        if (left < 3) break;  // a junction of two is a line, not a fork
        const auto& edge = g->edges[e];
        // The chain's median thickness: at the junction itself the estimate
        // is inflated by the other branches.
        std::vector<double> th = edge.pixels.thickness;
        std::nth_element(th.begin(), th.begin() + th.size() / 2, th.end());
        const double line_thickness = th[th.size() / 2];
        if (options.max_stub_px > 0 &&
            len < std::max(options.max_stub_px, 2 * line_thickness)) {
          removed[e] = true;
          --left;
          ++count;
          continue;
        }
        const Vec2 d = DirectionFrom(g->edges[e], v);
        bool parallel = false;
        for (int f : at[v]) {
          if (f == e || removed[f]) continue;
          // Fans end together: the other branch is a dead end too. (A short
          // tail past a shallow crossing is a real curve end.)
          const auto& fe = g->edges[f];
          const int f_other = fe.from == v ? fe.to : fe.from;
          if (f_other == v || degree[f_other] != 1) continue;
          const double flen = Length(fe.pixels);
          if (flen < len) continue;
          parallel = parallel || d.dot(DirectionFrom(g->edges[f], v)) >= cos_limit;
        }
        if (parallel) {
          removed[e] = true;
          --left;
          ++count;
        }
      }
    }
    if (count == 0) break;
    total += count;
    Compact(removed, g);
  }
  return total;
}

void RefineChainsToInk(const cv::Mat& gray, TopoGraph* g) {
  CHECK_EQ(gray.type(), CV_8UC1);
  for (auto& e : g->edges) {
    auto& pts = e.pixels.points;
    const int n = static_cast<int>(pts.size());
    if (n < 5) continue;
    std::vector<Vec2> out = pts;
    const double end_keep[2] = {g->nodes[e.from].degree >= 3 ? 1.0 : 0.0,
                                g->nodes[e.to].degree >= 3 ? 1.0 : 0.0};
    for (int i = 1; i + 1 < n; ++i) {
      const double r = std::max(1.5, 0.5 * e.pixels.thickness[i] + 1.0);
      // Near a junction the disc would see the other branches.
      if ((end_keep[0] > 0 && (pts[i] - pts.front()).norm() < 2 * r + 1) ||
          (end_keep[1] > 0 && (pts[i] - pts.back()).norm() < 2 * r + 1)) {
        continue;
      }
      const Vec2 tangent = pts[std::min(n - 1, i + 2)] - pts[std::max(0, i - 2)];
      if (tangent.norm() == 0) continue;
      const Vec2 normal = Vec2(-tangent.y(), tangent.x()).normalized();
      // Pixel (x, y) has its centre at (x + 0.5, y + 0.5).
      const int x0 = std::max(0, static_cast<int>(std::floor(pts[i].x() - r)));
      const int x1 = std::min(gray.cols - 1, static_cast<int>(std::floor(pts[i].x() + r)));
      const int y0 = std::max(0, static_cast<int>(std::floor(pts[i].y() - r)));
      const int y1 = std::min(gray.rows - 1, static_cast<int>(std::floor(pts[i].y() + r)));
      double sw = 0, sd = 0;
      for (int y = y0; y <= y1; ++y) {
        const uint8_t* row = gray.ptr<uint8_t>(y);
        for (int x = x0; x <= x1; ++x) {
          const Vec2 d = Vec2(x + 0.5, y + 0.5) - pts[i];
          if (d.squaredNorm() > r * r) continue;
          const double w = 255 - row[x];
          sw += w;
          sd += w * d.dot(normal);
        }
      }
      if (sw <= 0) continue;
      const double shift = std::clamp(sd / sw, -1.0, 1.0);
      out[i] = pts[i] + shift * normal;
    }
    pts = std::move(out);
  }
}

}  // namespace parsimony::models::sketch
