// Image compression by a Delaunay point process (thesis 6.3.4): an image as
// colored points whose Delaunay triangulation, each triangle interpolating
// its vertices' colors linearly, reproduces it.
//
//   U = (1 - α) U_fidelity + α U_prior,
//   U_fidelity = (1/|S|) Σ_i ||I(i) - I_x(i)||²   (eq. 6.16, I in [0, 1])
//   U_prior    = |p| / λ                          (eq. 6.17)
//
// Kernels (6.2.3), each with probability 1/3: birth or death (births drawn
// from the image-gradient magnitude through an alias table, deaths uniform;
// Green ratio), relocation of a point within a disc, accepted only inside its
// safety domain (the same neighbours, PointSet::SafetyDomain: symmetric), and
// color refit: a vertex's color drawn around its closed-form optimum over its
// star (an independence proposal, exactly accounted). New points get their
// color the same way.
#ifndef PARSIMONY_MODELS_DPP_COMPRESSION_H_
#define PARSIMONY_MODELS_DPP_COMPRESSION_H_

#include <array>
#include <functional>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/chain.h"
#include "engine/rng.h"
#include "engine/status.h"
#include "engine/tempering.h"
#include "models/dpp/cgal_types.h"
#include "models/dpp/image_stats.h"
#include "models/dpp/point_set.h"

namespace parsimony::models::dpp {

struct CompressionOptions {
  // α of eq. 6.8, in (0, 1): higher gives fewer points.
  double alpha = 5e-3;
  // λ of eq. 6.17, the Poisson parameter: the prior costs |p| / λ; > 0.
  // The default makes α = 5e-3 spend about one point per 100 pixels of a
  // smooth image.
  double poisson = 1e5;
  // Radius (px) of the relocation proposal disc; > 0.
  double relocation_radius_px = 3;
  // Standard deviation of color proposals around the optimum, in [0, 1]
  // units; > 0.
  double color_sigma = 1.0 / 512;
  // At most this many points besides the four corners (births beyond are
  // refused: the chain lives on configurations of at most this size); -1:
  // no cap. With a small α this sizes a file for a byte budget.
  int max_points = -1;
  // The grid (px) results are snapped to before their colours are refit:
  // the .dpp format stores positions on a 1/4 px grid, and colours fit to
  // positions the decoder does not see can be far off (a least-squares fit
  // of nearly degenerate triangles balances extreme colours against each
  // other). 0: no snapping.
  double position_step_px = 0.25;
  // The pixels the fidelity term is averaged over; 0: the image's. A crop
  // refined on its own (RefineRegion) keeps the trade-off and the
  // temperatures of a smaller region by naming that region's pixels: the
  // mean over a larger crop would weigh each point's error less against α.
  double fidelity_pixels = 0;

  Status Check() const;
};

struct CompressedImage {
  int width = 0, height = 0;
  std::vector<std::array<double, 2>> points;  // corners included
  std::vector<std::array<double, 3>> colors;  // [0, 1]
};

// Data shared by every replica (read-only).
struct CompressionProblem {
  CompressionProblem(const cv::Mat& image, const CompressionOptions& options);
  CompressionOptions options;
  int width = 0, height = 0, channels = 0;
  cv::Mat unit;                // the image scaled to [0, 1], CV_32FC(channels)
  ImageStats stats;            // of `unit`
  AliasTable births;           // pixels, weighted by gradient magnitude
  std::vector<double> pixel_probability;
  // Points outside this rectangle (px, half-open) are fixed: no move
  // changes them, nor their colours, nor the corners' (RefineRegion, the
  // seams between tiles). By default the whole image, and only positions
  // are bounded (corners' colours move too).
  cv::Rect2d free_region;
  bool has_fixed = false;
  bool IsFree(double x, double y) const {
    return x >= free_region.x && y >= free_region.y && x < free_region.br().x &&
           y < free_region.br().y;
  }
};

class CompressionModel {
 public:
  // Snapshot: points (x, y) and colors, corners first.
  struct Snapshot {
    std::vector<std::array<double, 2>> points;
    std::vector<std::array<double, 3>> colors;
  };

  explicit CompressionModel(std::shared_ptr<const CompressionProblem> problem);
  CompressionModel(const CompressionModel& other);
  CompressionModel& operator=(const CompressionModel& other);

  // The chain contract of engine/chain.h.
  double Energy() const { return energy_; }
  Proposal Propose(Rng& rng);
  void Accept();
  void Reject();
  Snapshot Save() const;
  void Restore(const Snapshot& snapshot);

  int num_points() const { return set_.num_points(); }
  double RecomputeEnergy() const;
  // The points and colours as a result (Save, with the image's size).
  CompressedImage Result() const;

  // Every vertex colour (corners included) at the joint least-squares optimum
  // of the fidelity term for the current triangulation: the sparse normal
  // equations Σ_f Σ_k,l (Σ_pixels λ_k λ_l) c_l = Σ_f Σ_pixels λ_k I, built
  // from the per-triangle moments and solved by Eigen's sparse LDLT, then
  // clamped to [0, 1]. A vertex whose star covers no pixel centre keeps its
  // colour. The per-vertex colour moves only ever see one vertex at a time.
  void RefitColors();
  // Inserts up to `count` points at pixel centres where the squared error,
  // averaged over about `spacing_px`, is largest, at least `spacing_px`
  // apart (from each other and from the vertices), then refits every colour
  // (RefitColors). `tested`: each point is kept only if, at its optimal
  // colour, it lowers the error (a birth at zero temperature), which growing
  // an annealed configuration needs: a point placed across a sharp edge
  // raises the error there, its Delaunay flips undoing edges the chain had
  // aligned (measured on clipart: MSE 5e-5 -> 2e-4 untested). Untested, with
  // the pixel's colour: a start the chain then refines. Deterministic.
  // Respects max_points. Returns how many were inserted.
  int InsertAtLargestErrors(int count, double spacing_px, bool tested);
  // InsertAtLargestErrors in rounds of half the current count until
  // `target` points (or no round adds one).
  void GrowGreedily(int target, bool tested);
  // Removes `count` points, each time those whose removal raises the error
  // least (no two neighbours in one round), then refits. Deterministic.
  void RemoveCheapest(int count);
  // Every point moved to the nearest multiple of `step_px` (one of two
  // points that land on one position is dropped); colours are kept.
  void SnapToGrid(double step_px);
  // Mean squared error per pixel and channel, [0, 1] units.
  double Mse() const;

 private:
  enum Move { kBirth = 0, kDeath = 1, kRelocate = 2, kColor = 3 };
  struct Undo {
    Move move = kBirth;
    VertexHandle vertex;
    Point position;             // a relocation's start
    PointSet::Removed removed;  // a death's point
    std::array<double, 3> color{};
    double energy = 0;
    double fidelity = 0;
  };

  double FaceError(FaceHandle f) const;  // Σ over the face's pixels, not normalized
  // FaceError(f) from the face's cache when its signature says the cache is
  // of these three vertices as they are now, else computed and cached. A
  // move therefore evaluates only the faces it changed: the sums before and
  // after it run over every face around the affected vertices, but the
  // faces it did not touch cost a hash, not a scan of their pixels.
  double CachedError(FaceHandle f);
  uint64_t Signature(FaceHandle f) const;
  // After v's colour changed (Touch) or v was created or moved (Place):
  // the stamps the face caches check.
  void Touch(VertexHandle v) { v->info().stamp = ++next_stamp_; }
  void Place(VertexHandle v) { v->info().stamp = v->info().placed = ++next_stamp_; }
  // The face's moments from its record's cache when `GeometrySignature`
  // says they are of these vertices where they are now, else computed and
  // cached; the cache of FaceError's pixel scan.
  const FaceMoments& Moments(FaceHandle f) const;
  uint64_t GeometrySignature(FaceHandle f) const;
  double EnergyOf(double fidelity_sum, int points) const;
  // Σ CachedError over every face touching the patch's vertices.
  double PatchError(const std::vector<VertexHandle>& patch);
  // The vertices of the faces a point inserted at `at` would replace (the
  // conflict zone); false when a vertex is already there.
  bool ConflictPatch(const Point& at, std::vector<VertexHandle>* patch) const;
  std::vector<VertexHandle> Ring(VertexHandle v) const { return set_.Ring(v); }
  std::vector<VertexHandle> Star(VertexHandle v) const { return set_.Star(v); }
  const Delaunay& dt() const { return set_.triangulation(); }
  // Closed-form optimal color of v given its neighbours' colors.
  std::array<double, 3> OptimalColor(VertexHandle v) const;
  double ColorLogDensity(const std::array<double, 3>& c,
                         const std::array<double, 3>& mean) const;
  std::array<double, 3> DrawColor(const std::array<double, 3>& mean, Rng& rng) const;
  // PointSet's, with the colour and the face cache's stamp.
  VertexHandle Insert(const Point& p, const std::array<double, 3>& color);
  PointSet::Removed Remove(VertexHandle v) { return set_.Remove(v); }
  void Rebuild(const Snapshot& s);

  Proposal ProposeBirth(Rng& rng);
  Proposal ProposeDeath(Rng& rng);
  Proposal ProposeRelocation(Rng& rng);
  Proposal ProposeColor(Rng& rng);
  // Inserts a point at `at` at its optimal colour if that lowers the error.
  bool TryInsert(const Point& at);
  // Every finite vertex, corners first, in a fixed order.
  std::vector<VertexHandle> AllVertices() const { return set_.AllVertices(); }

  std::shared_ptr<const CompressionProblem> problem_;
  PointSet set_;
  double fidelity_sum_ = 0;           // Σ_f FaceError(f)
  uint64_t next_stamp_ = 0;
  double energy_ = 0;
  Undo undo_;
  std::vector<FaceHandle> patch_faces_;  // PatchError's scratch
};


struct CompressRunOptions {
  CompressionOptions model;
  // With a point cap (model.max_points >= 0), the chain starts from that many
  // points placed greedily where the error is largest (InsertAtLargestErrors
  // in rounds) instead of the four corners: the annealing then refines a
  // configuration of the right size instead of spending its proposals on
  // births, which stop paying at low temperature.
  bool greedy_start = true;
  // Proposals of the annealing (total over replicas); >= 1000.
  int64_t proposals = 200000;
  // Temperatures of the geometric annealing; 0 < final < initial.
  double initial_temperature = 1e-5;
  double final_temperature = 1e-8;
  // The initial temperature from a greedy start (then the smaller of the
  // two); in (final_temperature, initial_temperature].
  double refine_initial_temperature = 1e-6;
  int num_chains = 1;
  uint64_t seed = 1;
  uint64_t image_id = 0;

  Status Check() const;
};

// OK if `points` can be a compression of `image` (its size, the corners,
// a colour per point), else kInvalidArgument starting with `caller`.
Status CheckCompressionOf(const cv::Mat& image, const CompressedImage& points,
                          const char* caller);

// Compresses `image` (CV_8UC1 or CV_8UC3) to colored points.
StatusOr<CompressedImage> CompressImage(const cv::Mat& image, const CompressRunOptions& options,
                                        ParallelExecutor& executor,
                                        const TemperingCallback& callback = {},
                                        RunSummary* summary = nullptr);

// The start CompressImage anneals from: `points` points (besides the
// corners) placed greedily where the error is largest, colours refit. For
// sizing a run by its file: its bytes per point are close to the annealed
// result's. Deterministic.
StatusOr<CompressedImage> GreedyPoints(const cv::Mat& image, int points,
                                       const CompressionOptions& options);

// CompressImage from `start` (a compression of `image`, e.g. GreedyPoints)
// grown or shrunk greedily to options.model.max_points when that is set,
// annealed from the refinement temperature.
StatusOr<CompressedImage> CompressImageFrom(const cv::Mat& image, const CompressedImage& start,
                                            const CompressRunOptions& options,
                                            ParallelExecutor& executor,
                                            const TemperingCallback& callback = {},
                                            RunSummary* summary = nullptr);

// `points` (a result of CompressImage for `image`) grown or shrunk to
// `target` points besides the corners, by InsertAtLargestErrors or
// RemoveCheapest, colours refit. For rate control: the file size grows with
// the point count. Deterministic.
StatusOr<CompressedImage> ResizePointSet(const cv::Mat& image, const CompressedImage& points,
                                         int target, const CompressionOptions& options);

// ResizePointSet to each of `targets` (ascending or descending) in turn,
// each grown (or shrunk) from the one before in one model, so that trying
// several sizes costs little more than going to the farthest; `visit` gets
// each result and returns false to stop there. Deterministic.
Status ResizePointSets(const cv::Mat& image, const CompressedImage& points,
                       const std::vector<int>& targets, const CompressionOptions& options,
                       const std::function<bool(CompressedImage)>& visit);

// The squared error (Σ over pixels and channels, [0, 1] units) left after
// `points` points placed greedily (no annealing): how much an image, or a
// tile of one, needs points. Deterministic.
double ResidualError(const cv::Mat& image, int points);

// Re-anneals the points of `points` (a compression of `image`, corners
// first) that lie in `free_region`, every other point and every corner held
// fixed, births only inside it, the point count at most what it is; then
// snaps and refits the free points' colours. For the seams of tiled runs.
// Deterministic for a seed.
StatusOr<CompressedImage> RefineRegion(const cv::Mat& image, const CompressedImage& points,
                                       const cv::Rect2d& free_region,
                                       const CompressRunOptions& options,
                                       ParallelExecutor& executor);

// Renders colored points (re-triangulated) at `scale` × the image size,
// as CV_8UC1 or CV_8UC3 (channels of the colors: 1 or 3).
cv::Mat RenderPoints(const CompressedImage& image, int channels, double scale);

// The finite faces of the Delaunay triangulation of `image.points`, each as
// three indices into image.points in CGAL's counter-clockwise order (x right,
// y up; clockwise on screen). RenderPoints(image, channels, s) fills exactly
// the triangles this gives for the points multiplied by s; for s not a power
// of two the unscaled points may split a cocircular quadruple (common on the
// 1/4 px grid of .dpp files) by the other diagonal. A position given more
// than once is one vertex, indexed by its last occurrence, whose colour
// RenderPoints uses. Empty when there are fewer than three points or all are
// collinear. Thread-safe.
std::vector<std::array<int, 3>> TriangulatePoints(const CompressedImage& image);

}  // namespace parsimony::models::dpp

#endif  // PARSIMONY_MODELS_DPP_COMPRESSION_H_
