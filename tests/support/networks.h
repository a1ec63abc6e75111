// Generated test images with exact ground truth for the line-network and
// object-contouring models (vessel trees, tiled floors, a shape with
// scribbles), and the scores that judge results against that truth.
//
// Everything is a pure function of the options: the same seed gives the same
// bytes on every run and platform (randomness from engine/rng.h, never from
// <random> or cv::RNG). Coordinates follow engine/README.md: x right, y down,
// the centre of pixel (x, y) at (x + 0.5, y + 0.5).
#ifndef PARSIMONY_TESTS_SUPPORT_NETWORKS_H_
#define PARSIMONY_TESTS_SUPPORT_NETWORKS_H_

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/geometry.h"

namespace parsimony::testing {

// A raster of a line network and its true centerlines.
struct LineNetwork {
  cv::Mat image;                      // CV_8UC3 (BGR)
  std::vector<Polyline> centerlines;  // pixel coordinates, open polylines
};

struct VesselTreeOptions {
  int width = 565, height = 584;  // image size, px (the DRIVE retina size)
  int depth = 5;                  // levels of bifurcation below the root, >= 0
  double root_width_px = 5;       // vessel width at the root; x0.75 per level
  double min_width_px = 1.5;      // never thinner than this, px
  double length_decay = 0.75;     // branch length x this per level (the root's: 22 % of the short side)
  double noise_sigma = 6;         // gaussian pixel noise per channel, 0..255 units
  uint64_t seed = 1;
};

// Dark reddish vessels on a bright orange, vignetted background. The root
// starts near the image's centre-left heading right and bifurcates `depth`
// times; each branch is a smooth, gently curving path sampled every ~2 px as
// its centerline. Children start at their parent's end, 25-50 degrees to
// either side. Every centerline point stays 10 px inside the image, and a
// branch keeps ~8 px from all other branches except where it leaves its
// junction; a branch that cannot be placed in a few tries is dropped with its
// subtree. Centerlines are listed parents before children. Vessel vs
// background contrast is >= ~90 grey levels before noise.
LineNetwork GenerateVesselTree(const VesselTreeOptions& options);

struct TileGridOptions {
  int width = 512, height = 512;  // image size, px
  double tile_px = 96;            // tile pitch, px, > grout_width_px
  double grout_width_px = 3;      // width of the dark lines between tiles, px
  double angle_deg = 7;           // rotation of the grid
  double noise_sigma = 6;         // gaussian pixel noise per channel, 0..255 units
  uint64_t seed = 1;
};

// Light tiles with slight per-tile brightness variation separated by dark
// grout lines of a rotated square grid (random phase from the seed). The
// centerlines are the grid lines clipped to the image rectangle
// [0, width] x [0, height], one 2-point polyline per line.
LineNetwork GenerateTileGrid(const TileGridOptions& options);

struct LineScore {
  double precision = 0;  // fraction of result length within tolerance of the truth
  double recall = 0;     // fraction of truth length within tolerance of the result
  double f_measure = 0;  // harmonic mean (0 when both are 0)
};

// Length-weighted precision and recall of `result` against `truth`: both are
// cut into pieces of at most 0.5 px, and a piece counts when the exact
// point-to-segment distance from its midpoint to the other network is at most
// `tolerance_px`. Only the parts inside the frame [0, width] x [0, height]
// count, on both sides. An empty side scores 0 on the ratio it is the
// denominator of and makes the other ratio 0 as well.
LineScore ScoreLines(const std::vector<Polyline>& truth, const std::vector<Polyline>& result,
                     double tolerance_px, int width, int height);

// Object contouring scene: a shape on a textured background, with one
// scribble of each kind.
struct ContourScene {
  cv::Mat image;      // CV_8UC3
  cv::Mat mask;       // CV_8UC1, 255 where the pixel centre is inside the object, else 0
  cv::Mat scribbles;  // CV_8UC3, same size: white except one foreground scribble in pure
                      // blue (BGR 255,0,0) inside the object and one background scribble
                      // in pure red (BGR 0,0,255) outside it; 5 px thick, 60-150 px long,
                      // every scribble pixel >= 8 px (pixel-centre distance) from any
                      // pixel on the other side of the mask
};

struct ContourSceneOptions {
  int width = 320, height = 240;  // image size, px; min side >= 64
  int vertices = 7;               // the object is a random star-shaped polygon, >= 3 vertices
  double noise_sigma = 8;         // gaussian pixel noise per channel, 0..255 units
  uint64_t seed = 1;
};

// Object: a filled star-shaped polygon (vertex radii 0.25-0.4 x the image's
// min side around a centre near the middle), antialiased, in one colour with
// mild linear shading; the background is another colour (RGB distance > 100)
// with mild shading and a smooth blotchy texture. Gaussian noise on top.
ContourScene GenerateContourScene(const ContourSceneOptions& options);

// Intersection over union of two CV_8UC1 masks of equal size (nonzero =
// inside); 1 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_NETWORKS_H_
