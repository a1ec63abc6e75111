// Stage 2 of the sketch model: the topological graph of the skeleton (thesis
// 4.1.1, "Initializing the curve network", after Noris et al. 2013): nodes at
// junctions and endpoints, edges along the pixel chains between them.
//
// Pixels are classified by their number of 8-neighbours: 1 an endpoint,
// 2 a chain pixel, 3 or more a junction pixel. Chains are walked from each
// node in a fixed order; whatever is left afterwards is made of closed loops,
// each given a node at its first pixel in raster order.
#include "models/sketch/graph.h"

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include <glog/logging.h>

namespace parsimony::models::sketch {
namespace {

// E, NE, N, NW, W, SW, S, SE.
constexpr int kRingDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kRingDy[8] = {0, -1, -1, -1, 0, 1, 1, 1};

// The skeleton with a one-pixel empty border, as flat arrays indexed by
// y * stride + x in padded coordinates, so neighbours need no bound checks.
class PixelGraphBuilder {
 public:
  PixelGraphBuilder(const cv::Mat& skeleton, const cv::Mat& thickness)
      : stride_(skeleton.cols + 2),
        size_(static_cast<size_t>(skeleton.rows + 2) * stride_),
        on_(size_, 0),
        count_(size_, 0),
        node_of_(size_, -1),
        visited_(size_, 0),
        thickness_(size_, 0.0f) {
    for (int k = 0; k < 8; ++k) ring_[k] = kRingDy[k] * stride_ + kRingDx[k];
    for (int y = 0; y < skeleton.rows; ++y) {
      const uint8_t* s = skeleton.ptr<uint8_t>(y);
      const float* t = thickness.ptr<float>(y);
      for (int x = 0; x < skeleton.cols; ++x) {
        if (!s[x]) continue;
        const int p = Index(x, y);
        on_[p] = 1;
        thickness_[p] = t[x];
        pixels_.push_back(p);  // raster order
      }
    }
    for (int p : pixels_) {
      int c = 0;
      for (int k = 0; k < 8; ++k) c += on_[p + ring_[k]];
      count_[p] = static_cast<uint8_t>(c);
    }
  }

  TopoGraph Build() {
    MakeNodes();
    const int num_ordinary_nodes = static_cast<int>(graph_.nodes.size());
    for (int n = 0; n < num_ordinary_nodes; ++n) TraceFromNode(n);
    // Left: chain pixels not reachable from any node, i.e. closed loops.
    for (int p : pixels_) {
      if (count_[p] != 2 || visited_[p] || node_of_[p] >= 0) continue;
      const int node = AddNode({p});
      for (int k = 0; k < 8; ++k) {
        const int q = p + ring_[k];
        if (on_[q]) {
          Trace(node, p, q);
          break;
        }
      }
    }
    return std::move(graph_);
  }

 private:
  int Index(int x, int y) const { return (y + 1) * stride_ + (x + 1); }
  Vec2 Centre(int p) const {
    return Vec2(p % stride_ - 1 + 0.5, p / stride_ - 1 + 0.5);
  }

  int AddNode(const std::vector<int>& pixels) {
    TopoGraph::Node node;
    node.position = Vec2::Zero();
    double thickness = 0;
    for (int p : pixels) {
      node.position += Centre(p);
      thickness += thickness_[p];
      node_of_[p] = static_cast<int>(graph_.nodes.size());
    }
    node.position /= static_cast<double>(pixels.size());
    node.num_pixels = static_cast<int>(pixels.size());
    graph_.nodes.push_back(node);
    node_thickness_.push_back(thickness / pixels.size());
    node_pixels_.push_back(pixels);
    return static_cast<int>(graph_.nodes.size()) - 1;
  }

  // Nodes in raster order of their first pixel: endpoints, and junction
  // clusters (8-connected pixels with 3+ neighbours) flood-filled in order.
  void MakeNodes() {
    std::vector<int> cluster, stack;
    for (int p : pixels_) {
      if (node_of_[p] >= 0) continue;
      if (count_[p] == 1) {
        AddNode({p});
      } else if (count_[p] >= 3) {
        cluster.clear();
        stack.assign(1, p);
        node_of_[p] = 0;  // provisional mark, set for good by AddNode
        while (!stack.empty()) {
          const int q = stack.back();
          stack.pop_back();
          cluster.push_back(q);
          for (int k = 0; k < 8; ++k) {
            const int r = q + ring_[k];
            if (on_[r] && count_[r] >= 3 && node_of_[r] < 0) {
              node_of_[r] = 0;
              stack.push_back(r);
            }
          }
        }
        std::sort(cluster.begin(), cluster.end());
        AddNode(cluster);
      }
    }
  }

  void TraceFromNode(int node) {
    // Copy: Trace may add nodes, which reallocates node_pixels_.
    const std::vector<int> pixels = node_pixels_[node];
    for (int p : pixels) {
      for (int k = 0; k < 8; ++k) {
        const int q = p + ring_[k];
        if (!on_[q]) continue;
        const int other = node_of_[q];
        if (other >= 0) {
          // Two nodes side by side: only an endpoint can touch another node
          // (junction pixels touching are one cluster). The edge is made
          // once, from the endpoint, or from the first of two endpoints.
          if (other == node) continue;
          const bool p_is_end = count_[p] == 1;
          const bool q_is_end = count_[q] == 1;
          if (p_is_end && (!q_is_end || node < other)) AddEdge(node, other, {});
          continue;
        }
        if (!visited_[q]) Trace(node, p, q);
      }
    }
  }

  // Walks from pixel `start` of `node` through chain pixel `first` to the
  // next node and adds the edge.
  void Trace(int node, int start, int first) {
    std::vector<int> interior;
    int prev = start, cur = first;
    int end_node = -1;
    while (true) {
      visited_[cur] = 1;
      interior.push_back(cur);
      int next = -1;
      for (int k = 0; k < 8; ++k) {
        const int q = cur + ring_[k];
        if (on_[q] && q != prev) {
          next = q;
          break;
        }
      }
      if (next < 0) {
        // Cannot happen for a pixel with two neighbours; kept safe anyway.
        LOG(DFATAL) << "chain pixel without a way on";
        interior.pop_back();
        visited_[cur] = 0;
        end_node = AddNode({cur});
        break;
      }
      if (node_of_[next] >= 0) {
        end_node = node_of_[next];
        break;
      }
      if (visited_[next]) {
        // Likewise impossible (a visited pixel's chain holds its neighbours);
        // end the chain on a node of its own rather than loop forever.
        LOG(DFATAL) << "chain runs into a traced chain";
        interior.pop_back();
        visited_[cur] = 0;
        end_node = AddNode({cur});
        break;
      }
      prev = cur;
      cur = next;
    }
    if (end_node == node && interior.size() < 2) {
      // A loop of one pixel around a junction blob: part of the node.
      graph_.nodes[node].num_pixels += static_cast<int>(interior.size());
      return;
    }
    AddEdge(node, end_node, interior);
  }

  void AddEdge(int from, int to, const std::vector<int>& interior) {
    TopoGraph::Edge edge;
    edge.from = from;
    edge.to = to;
    PixelChain& chain = edge.pixels;
    chain.points.reserve(interior.size() + 2);
    chain.thickness.reserve(interior.size() + 2);
    chain.points.push_back(graph_.nodes[from].position);
    chain.thickness.push_back(node_thickness_[from]);
    for (int p : interior) {
      chain.points.push_back(Centre(p));
      chain.thickness.push_back(thickness_[p]);
    }
    chain.points.push_back(graph_.nodes[to].position);
    chain.thickness.push_back(node_thickness_[to]);
    graph_.nodes[from].degree += 1;
    graph_.nodes[to].degree += 1;
    graph_.edges.push_back(std::move(edge));
  }

  const int stride_;
  const size_t size_;
  int ring_[8];
  std::vector<uint8_t> on_;
  std::vector<uint8_t> count_;   // 8-neighbours on the skeleton
  std::vector<int> node_of_;     // node index of node pixels, -1 elsewhere
  std::vector<uint8_t> visited_; // chain pixels already in an edge
  std::vector<float> thickness_;
  std::vector<int> pixels_;      // skeleton pixels, raster order
  std::vector<double> node_thickness_;
  std::vector<std::vector<int>> node_pixels_;
  TopoGraph graph_;
};

}  // namespace

TopoGraph BuildGraph(const cv::Mat& skeleton, const cv::Mat& thickness) {
  CHECK_EQ(skeleton.type(), CV_8UC1) << "BuildGraph: skeleton must be CV_8UC1";
  CHECK_EQ(thickness.type(), CV_32FC1) << "BuildGraph: thickness must be CV_32FC1";
  CHECK(skeleton.size() == thickness.size()) << "BuildGraph: sizes differ";
  if (skeleton.empty()) return TopoGraph();
  return PixelGraphBuilder(skeleton, thickness).Build();
}

}  // namespace parsimony::models::sketch
