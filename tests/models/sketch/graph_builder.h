// Topological graphs built by hand from exact curves, for testing the
// fitting and exploration stages without the skeleton.
#ifndef PARSIMONY_TESTS_MODELS_SKETCH_GRAPH_BUILDER_H_
#define PARSIMONY_TESTS_MODELS_SKETCH_GRAPH_BUILDER_H_

#include <cmath>
#include <vector>

#include "engine/geometry.h"
#include "models/sketch/graph.h"

namespace parsimony::models::sketch::testing {

// Pixel-like samples of `curve`, about one per pixel of arc length.
inline PixelChain ChainOf(const Bezier& curve, double thickness = 1.0) {
  PixelChain chain;
  const int n = std::max(2, static_cast<int>(std::ceil(curve.Length())));
  for (const Vec2& p : curve.Sample(n)) {
    chain.points.push_back(p);
    chain.thickness.push_back(thickness);
  }
  return chain;
}

class GraphBuilder {
 public:
  int Node(const Vec2& p) {
    graph_.nodes.push_back({p, 0});
    return static_cast<int>(graph_.nodes.size()) - 1;
  }
  // An edge along `curve`, whose ends must be the two nodes' positions.
  int Edge(int from, int to, const Bezier& curve) {
    TopoGraph::Edge e;
    e.from = from;
    e.to = to;
    e.pixels = ChainOf(curve);
    graph_.edges.push_back(e);
    ++graph_.nodes[from].degree;
    ++graph_.nodes[to].degree;
    return static_cast<int>(graph_.edges.size()) - 1;
  }
  int Line(int from, int to) {
    return Edge(from, to, Bezier({graph_.nodes[from].position, graph_.nodes[to].position}));
  }
  TopoGraph& graph() { return graph_; }

 private:
  TopoGraph graph_;
};

}  // namespace parsimony::models::sketch::testing

#endif  // PARSIMONY_TESTS_MODELS_SKETCH_GRAPH_BUILDER_H_
