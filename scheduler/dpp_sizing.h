// Sizing `dpp compress` files: the storage steps of the .dpp format
// (io/dpp_format.h), the point count a byte budget affords, the colour step
// chosen by trying each, and the final fit into the budget's window. Used by
// scheduler/dpp_command.cc for whole images and tiles alike.
#ifndef PARSIMONY_SCHEDULER_DPP_SIZING_H_
#define PARSIMONY_SCHEDULER_DPP_SIZING_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/executor.h"
#include "engine/status.h"
#include "io/dpp_format.h"
#include "models/dpp/compression.h"
#include "scheduler/tiles.h"

namespace parsimony::scheduler {

// How finely a .dpp file stores colours and positions (io/dpp_format.h).
struct DppSteps {
  int colour = 1;
  int positions_per_px = 4;
};

// The model's points as the .dpp format's (8-bit RGB; the model's channels
// are OpenCV's B, G, R, or one gray), colours as the decoder will see them,
// so that what is measured of it is what the file holds.
io::PointImage ToPointImage(const models::dpp::CompressedImage& points, bool gray,
                            const DppSteps& steps);

// `image` as 8 bits a channel, what decoded files are compared with.
cv::Mat EightBit(const cv::Mat& image);

// What `dpp decompress` renders of `points` stored with `steps`.
cv::Mat DecodedAs(const models::dpp::CompressedImage& points, bool gray, const DppSteps& steps,
                  int channels);

// A sized file (--bytes, --points) stores positions on a 1/2 px grid where
// points lie 6 px apart or more: two bits a point saved, which buy more
// points than the 1/8 px they move costs (emoji at 2 and 4 KB: SSIM
// +0.003 and +0.002; a 1 px grid gained at 1 KB and lost at 2 KB; Kodak 01
// at 8 KB: 0.4325 at 1/2 px, 0.4363 at 1 px).
double AutoPositionStep(const cv::Mat& image, int max_points);

// The storage steps of a result: `colour_step` when > 0, or for a sized
// file the coarsest colour step (a power of two up to 16) whose rounding
// error is small beside the error the points leave, s^2 <= 1.2 MSE (8-bit
// units; rounding adds s^2 / 12 to a vertex, less inside its triangles, so
// at most a tenth of the error). Colours are most of a small file: the 14
// emoji at 2 KB went from SSIM 0.940 at step 1 to 0.948 at 8 or 16; at
// 8 KB, 16 lost to 8. Unsized runs keep colours exact. `error_scale`
// multiplies the error measured.
DppSteps StepsFor(const cv::Mat& image, const models::dpp::CompressedImage& points,
                  const models::dpp::CompressionOptions& model, bool sized, int colour_step,
                  double error_scale = 1);

// The colour step of a sized file, by trying each: a coarser step codes
// a point's colour in fewer bits, which buys more points in the same
// bytes. For each candidate from `least` (StepsFor's, whose rounding is
// small beside the points' error) up, the point count its bytes a point
// afford, grown greedily from `points` (models::dpp::ResizePointSets) and
// scored by the SSIM of the decoded file, the measure users judge a codec
// by: the squared error picks steps that lose it (one run, the 9 emoji AVIF
// fits at 1 KB: SSIM 0.9486 chosen by squared error, 0.9503 by SSIM;
// fixed steps 16 0.9481, 24 0.9501, 32 0.9468). The step that won 1 KB
// emoji was 12-40, at 8 KB mostly 4-8: no rule of budget or error got it
// (docs/BENCHMARKS.md). `fixed`: the bytes of the header and corners.
struct ColourStepChoice {
  DppSteps steps;
  models::dpp::CompressedImage points;  // grown or shrunk for the step's bytes
};
StatusOr<ColourStepChoice> ChooseColourStep(const cv::Mat& image, bool gray, int64_t budget,
                                            int64_t fixed,
                                            const models::dpp::CompressionOptions& model,
                                            const models::dpp::CompressedImage& points,
                                            const DppSteps& least);

// ChooseColourStep for tiles: each candidate's count shared by the tiles
// and scored by the tiles' SSIM (ScoreResizedTiles), the whole image
// never in memory at once. Returns the steps and the count to rerun with.
StatusOr<std::pair<DppSteps, int>> ChooseColourStepTiled(
    const cv::Mat& image, bool gray, int64_t budget, int64_t fixed,
    const models::dpp::CompressionOptions& model, const models::dpp::CompressedImage& points,
    const DppSteps& least, const TileOptions& tiles, ParallelExecutor& executor);

// Grows or shrinks the point set (models::dpp::ResizePointSet) until the
// file lands in [0.97 budget, budget], or else in [0.9 budget, budget], the
// window promised: bytes left unused are quality given away. The size is
// close to linear in the point count, so each step aims at 0.985 budget
// with the bytes per point just measured. Below the window with every
// pixel used is fine; above the budget the set shrinks until it fits.
// `fixed`: the bytes of the header and corners.
Status FitToBudget(const cv::Mat& image, bool gray, int64_t budget, int64_t fixed,
                   const models::dpp::CompressionOptions& model, const DppSteps& steps,
                   models::dpp::CompressedImage* points, io::PointImage* out, std::string* bytes,
                   int* resizes);

// The second run starts colder than the first (10⁻⁶): it refines a set
// already annealed. The 14 emoji, mean SSIM from 10⁻⁶ / 3·10⁻⁷ / 10⁻⁷:
// 1 KB 0.9432 / 0.9420 / 0.9407, 4 KB 0.9798 / 0.9811 / 0.9803; generated
// cliparts at 4-6 KB gained up to 0.005 from 10⁻⁶.
constexpr double kSecondRunTemperature = 3e-7;

// An annealed set of the greedy start's size leaves about this much of the
// greedy one's error.
constexpr double kAnnealedErrorPerGreedy = 0.4;
// Annealed points cost more bytes than greedy ones: they crowd the edges,
// where colours change (emoji at 2 and 8 KB: 1.04-1.35 times).
constexpr double kAnnealedBytesPerGreedy = 1.2;
// A start for the point count of a byte budget in tiles, corrected by
// reruns from the sizes measured (version 2 files of 512 x 512 emoji and
// Kodak photos take 1.9-2.8 bytes a point).
constexpr double kStartBytesPerPoint = 2.6;
// The count a whole image's greedy start is measured at (the constants
// above were tuned at it).
constexpr double kGreedyBytesPerPoint = 3.5;

// 60 a point: at 4 KB on 512 x 512, SSIM within 0.001 of 100 a point in
// 60 % of the time (clipart 0.9939 / 0.9948, Kodak 0.345 / 0.353). At
// least 90,000: small files are far from converged at 60 a point (the 14
// emoji at 1 and 2 KB: SSIM 0.920 / 0.950 at 30,000, 0.926 / 0.954 at
// 60,000, 0.928 / 0.959 at 90,000), and each proposal costs more where
// the triangles are large, about 5 s an image at 90,000 on one core.
int64_t DefaultProposals(int points);

// The points besides the corners that `bytes` afford at `per_point` bytes
// each after `fixed` bytes; at least 0.
int PointsFor(double bytes, int64_t fixed, double per_point);

// The four corners of `image`, the smallest .dpp file of it.
io::PointImage CornersOnly(const cv::Mat& image);

// What `dpp decompress` renders of `file` at `scale`: the points'
// triangulation, then the residual layer if the file has one.
cv::Mat RenderFile(const io::PointImage& file, double scale);

// RenderFile at scale 1 with `channels` channels: gray points of a colour
// image come back as three equal channels.
cv::Mat RenderFileAs(const io::PointImage& file, int channels);

// The chroma planes' step code over luma's (io::ResidualStep): twice the
// step. Chroma then costs about a third of the layer; 1.5 or 3 times the
// step scored within 0.001 SSIM of it on three Kodak images (a Python
// model of the layer with ideal entropy coding).
constexpr int kChromaCodeOffset = 32;

// The finest residual layer (io/dpp_residual.h) that takes `base` (the
// points as decoded) toward `image` in at most `room` bytes of the file
// (its length field included); empty when even the coarsest takes more.
// Both 8-bit, the same size and channels.
io::ResidualLayer FitResidual(const cv::Mat& image, const cv::Mat& base, int64_t room);

// How much better (SSIM) a set with a residual layer must score than the set
// alone for ChoosePointShare to take it. At 0 the layer was taken where it
// then lost by up to 0.008 (an emoji at 8 KB, Kodak 09 at 2 KB, each about
// 0.0075 ahead when judged); at 0.01, over 42 runs (6 emoji at 1-8 KB,
// 6 Kodak images at 1-16 KB), every emoji kept points only and the worst
// wrong choice cost 0.0004.
constexpr double kResidualMargin = 0.01;

// The shares of the budget ChoosePointShare tries for the points, besides 1;
// largest first, since shrinking a set is what ResizePointSets does fast
// (growing back up from the smallest took five times longer on an emoji).
// Kodak's best shares at 2-16 KB were 10-25 %, emoji's (when the layer
// still lost) 40 %.
constexpr double kPointShares[] = {0.35, 0.2, 0.1};

// The share of `budget` that points should take, the rest going to a
// residual layer, judged on `annealed` (the points annealed at the whole
// budget, stored with `steps`): the set shrunk to each share, with the
// finest residual that fills the rest, against `annealed` alone, by the
// SSIM of what would be decoded. 1 (points only) unless a share beats it by
// kResidualMargin; `start` is then that share's set, to anneal further.
// `fixed`: the bytes of a file of the corners only. About 0.5 s on an emoji
// at 4 KB, 0.7 s on a Kodak image at 16 KB (one core).
struct PointShareChoice {
  double share = 1;
  models::dpp::CompressedImage start;
  // What the choice saw: `annealed` alone, and the best share with a layer.
  double points_ssim = 0;
  double layer_ssim = 0;
  double layer_share = 1;
};
StatusOr<PointShareChoice> ChoosePointShare(const cv::Mat& image, bool gray, int64_t budget,
                                            int64_t fixed,
                                            const models::dpp::CompressionOptions& model,
                                            const models::dpp::CompressedImage& annealed,
                                            const DppSteps& steps);

// ChoosePointShare for tiles, the whole image never in memory at once:
// each tile's crop of `annealed` is shrunk to its part of each share
// (EvaluateResizedTiles) and scored by the tile's SSIM under layers at a
// ladder of steps; the file's one layer has one step for the whole image,
// so for each share the step is the finest whose bytes, summed over the
// tiles' cores, fit what the points leave (interpolated toward the next),
// and its score the tiles' SSIMs averaged by core area. `start` is left
// empty (the tiles rerun from `annealed` at the share's count).
StatusOr<PointShareChoice> ChoosePointShareTiled(const cv::Mat& image, bool gray,
                                                 int64_t budget, int64_t fixed,
                                                 const models::dpp::CompressionOptions& model,
                                                 const models::dpp::CompressedImage& annealed,
                                                 const DppSteps& steps, const TileOptions& tiles,
                                                 ParallelExecutor& executor);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_SIZING_H_
