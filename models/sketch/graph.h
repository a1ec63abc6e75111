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
    // Skeleton pixels the node stands for: 1 for an endpoint or a loop's
    // node, the cluster size for a junction. Together with the chains'
    // interior points they account for every skeleton pixel kept.
    int num_pixels = 1;
    // Made where a line turns sharply (SplitAtCorners).
    bool corner = false;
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
// an arbitrary but deterministic pixel (its first in raster order), and one
// loop edge. Isolated pixels and chains shorter than 2 pixels are dropped.
//
// Guarantees: a pixel with one 8-neighbour is an endpoint node, a pixel with
// three or more belongs to a junction node (8-connected such pixels are one
// node, at their centroid); every other kept pixel is an interior point of
// exactly one edge, so sum(points.size() - 2) + sum(num_pixels) equals the
// number of non-isolated skeleton pixels. Interior points are 8-connected
// in order; the step from an end node's position to the first interior
// point is at most the node cluster's radius + 1.5 px. A self-loop with
// fewer than 2 interior pixels is not an edge: its pixels count in the
// node's num_pixels. A blob that thinning left in the middle of a line (2x2
// block, staircase corner) makes a junction node of degree 2, a blob with no
// branch one of degree 0: ExtractSkeleton's output has neither. Nodes are in
// raster order of their first pixel (loop nodes last); edges by start node,
// then by the raster order of the start pixel and its neighbours (E, NE, N,
// NW, W, SW, S, SE): the result depends on the pixels only.
//
// Wrong types or sizes are programmer errors (CHECK). Linear in the number
// of skeleton pixels (1-3 ms for a 1024 x 1024 drawing); thread-safe.
TopoGraph BuildGraph(const cv::Mat& skeleton, const cv::Mat& thickness);

}  // namespace parsimony::models::sketch

#endif  // PARSIMONY_MODELS_SKETCH_GRAPH_H_
