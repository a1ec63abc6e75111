// Stage 2 of the sketch model (thesis 4.1.1, "Initializing the curve
// network"): the topological graph of a skeleton. Nodes are junctions
// (three or more branches) and endpoints; edges are the pixel chains between
// them, each pixel with its line thickness.
#ifndef PARSIMONY_MODELS_SKETCH_GRAPH_H_
#define PARSIMONY_MODELS_SKETCH_GRAPH_H_

#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::models::sketch {

struct PixelChain {
  // Pixel centres (x + 0.5, y + 0.5), in order along the chain; the first
  // and last are the positions of the edge's end nodes.
  std::vector<Vec2> points;
  // Line thickness in pixels at each point (same size as points).
  std::vector<double> thickness;
};

struct TopoGraph {
  struct Node {
    Vec2 position;       // pixel centre (a junction cluster's centroid)
    int degree = 0;      // number of edge ends here (a self-loop counts 2)
  };
  struct Edge {
    int from = -1;       // node index at points.front()
    int to = -1;         // node index at points.back(); == from for a loop
    PixelChain pixels;   // at least 2 points
  };
  std::vector<Node> nodes;
  std::vector<Edge> edges;
};

// Builds the graph of `skeleton` (CV_8UC1, 255 on one-pixel-wide lines) with
// thickness from `thickness` (CV_32FC1, same size). Adjacent junction pixels
// form one node. A closed curve without junctions or ends gets one node, at
// an arbitrary but deterministic pixel, and one loop edge. Isolated pixels
// and chains shorter than 2 pixels are dropped.
TopoGraph BuildGraph(const cv::Mat& skeleton, const cv::Mat& thickness);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_GRAPH_H_
