// ---------------------------------------------------------------------------
// Object contouring by Delaunay point process (thesis 6.3.3, eq. 6.13-6.15).
// ---------------------------------------------------------------------------
#include "models/dpp/contour.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <flann/flann.hpp>
#include <glog/logging.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>

#include "models/dpp/lines.h"

namespace parsimony::models::dpp {

Status ScribbleOptions::Check() const {
  std::ostringstream err;
  if (tolerance < 0 || tolerance > 127) {
    err << "ScribbleOptions.tolerance = " << tolerance << " must be in [0, 127]";
  } else if (blur_px != -1 && (blur_px < 1 || blur_px % 2 == 0)) {
    err << "ScribbleOptions.blur_px = " << blur_px << " must be odd and >= 1, or -1";
  } else if (mixture_components < 1 || mixture_components > 16) {
    err << "ScribbleOptions.mixture_components = " << mixture_components
        << " must be in [1, 16]";
  } else if (!(unreached_factor >= 0 && unreached_factor <= 1)) {
    err << "ScribbleOptions.unreached_factor = " << unreached_factor << " must be in [0, 1]";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

ProcessOptions ContourOptions::DefaultProcess() {
  ProcessOptions p;
  p.face_marks = true;
  p.edge_marks = false;
  p.poisson = 300;
  return p;
}

Status ContourOptions::Check() const {
  std::ostringstream err;
  if (!(alpha > 0 && alpha < 1)) {
    err << "ContourOptions.alpha = " << alpha << " must be in (0, 1)";
  } else if (!(beta_variance >= 0)) {
    err << "ContourOptions.beta_variance = " << beta_variance << " must be >= 0";
  } else if (!(beta_boundary >= 0)) {
    err << "ContourOptions.beta_boundary = " << beta_boundary << " must be >= 0";
  } else if (!(length_a > 0)) {
    err << "ContourOptions.length_a = " << length_a << " must be > 0";
  } else if (!(length_b_fraction > 0 && length_b_fraction < 1)) {
    err << "ContourOptions.length_b_fraction = " << length_b_fraction << " must be in (0, 1)";
  } else {
    PARSIMONY_RETURN_IF_ERROR(scribbles.Check());
    PARSIMONY_RETURN_IF_ERROR(refine.Check());
    ProcessOptions p = process;
    p.face_marks = true;
    p.edge_marks = false;
    return p.Check();
  }
  return InvalidArgument(err.str());
}

AnnealOptions DefaultContourAnneal() {
  AnnealOptions a;
  // On the BSDS photos (481 x 321, scribbles from their human
  // segmentations) 80,000 gives mean IoU 0.752 in 7.6 s on one core, 200,000
  // gives 0.771 in 28 s: the last 2 % cost 3.7 times the time.
  a.proposals = 80000;
  // In pixel units (see ContourEnergy): hot enough at first to flip a
  // triangle of a hundred misclassified pixels, cold enough at the end that
  // a hundredth of a pixel, or a sliver's few pixels of outline at small α,
  // decide.
  a.initial_temperature = 100;
  a.final_temperature = 0.01;
  return a;
}

Status ContourRunOptions::Check() const {
  PARSIMONY_RETURN_IF_ERROR(model.Check());
  return anneal.Check();
}

// ---------------------------------------------------------------------------
// The probability map H (eq. 6.15, classes as the text means them).
// ---------------------------------------------------------------------------
namespace {

// Squared distance from every pixel's colour in `blurred` (CV_32FC<dim>,
// continuous) to the nearest of `colors` (dim values per colour).
//
// FLANN rather than a hand-written search: a k-d tree over the scribbled
// colours answers each of the |I| queries in logarithmic time, where the
// obvious loop over scribble pixels costs |I| × |S| (a long stroke on a
// megapixel image: 10^9 distance evaluations). The single k-d tree with
// unlimited checks and eps = 0 is an exact search, unlike FLANN's default
// randomized forest, so H, and with it the whole run, is reproducible.
std::vector<float> NearestSquaredDistance(const cv::Mat& blurred, std::vector<float> colors) {
  const int dim = blurred.channels();
  const size_t n = colors.size() / dim;
  // Strokes over flat regions repeat colours: one tree node each is enough.
  std::vector<std::vector<float>> rows(n);
  for (size_t i = 0; i < n; ++i) {
    rows[i].assign(colors.begin() + i * dim, colors.begin() + (i + 1) * dim);
  }
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  colors.clear();
  for (const auto& r : rows) colors.insert(colors.end(), r.begin(), r.end());

  flann::Matrix<float> data(colors.data(), rows.size(), dim);
  flann::Index<flann::L2<float>> index(data, flann::KDTreeSingleIndexParams(8));
  index.buildIndex();
  CHECK(blurred.isContinuous());
  const size_t pixels = blurred.total();
  // FLANN takes a non-const pointer but only reads the queries.
  flann::Matrix<float> queries(const_cast<float*>(blurred.ptr<float>()), pixels, dim);
  std::vector<int> nearest(pixels);
  std::vector<float> distance(pixels);
  flann::Matrix<int> indices(nearest.data(), pixels, 1);
  flann::Matrix<float> dists(distance.data(), pixels, 1);
  flann::SearchParams search(flann::FLANN_CHECKS_UNLIMITED, 0.0f);
  search.cores = 1;  // models own no threads
  index.knnSearch(queries, indices, dists, 1, search);
  return distance;  // L2<float> gives squared distances
}

}  // namespace

namespace {

// A scribble pixel (BGR) within `t` per channel of pure blue (the object)
// or pure red (the background).
bool IsObjectStroke(const cv::Vec3b& s, int t) { return s[0] >= 255 - t && s[1] <= t && s[2] <= t; }
bool IsBackgroundStroke(const cv::Vec3b& s, int t) {
  return s[2] >= 255 - t && s[1] <= t && s[0] <= t;
}

// 255 at the pixels of `scribbles` that `is_stroke` (one of the above)
// takes for a stroke, 0 elsewhere.
cv::Mat StrokeMask(const cv::Mat& scribbles, int t, bool (*is_stroke)(const cv::Vec3b&, int)) {
  cv::Mat mask(scribbles.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < scribbles.rows; ++y) {
    const cv::Vec3b* s = scribbles.ptr<cv::Vec3b>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < scribbles.cols; ++x) {
      if (is_stroke(s[x], t)) m[x] = 255;
    }
  }
  return mask;
}

// Per pixel of `samples` (one row per pixel, `dim` float columns), the log
// density of a Gaussian mixture fitted to `colors` (interleaved, `dim` per
// pixel). EM's k-means start draws from OpenCV's thread-local generator: it
// is seeded here so that a run depends on the inputs only.
std::vector<double> MixtureLogLikelihood(const std::vector<float>& colors, int dim,
                                         const cv::Mat& samples, const ScribbleOptions& options) {
  const int n = static_cast<int>(colors.size()) / dim;
  // Long strokes give tens of thousands of pixels; a few thousand, evenly
  // spread along them, fit as well.
  const int kMaxTraining = 4000;
  const int stride = std::max(1, n / kMaxTraining);
  cv::Mat train(0, dim, CV_64F);
  for (int i = 0; i < n; i += stride) {
    cv::Mat row(1, dim, CV_64F);
    for (int c = 0; c < dim; ++c) row.at<double>(0, c) = colors[static_cast<size_t>(i) * dim + c];
    train.push_back(row);
  }
  // A component needs more distinct samples than parameters.
  const int k = std::max(1, std::min(options.mixture_components, train.rows / (4 * dim + 4)));
  cv::Ptr<cv::ml::EM> em = cv::ml::EM::create();
  em->setClustersNumber(k);
  em->setCovarianceMatrixType(cv::ml::EM::COV_MAT_GENERIC);
  em->setTermCriteria(cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
  const uint64 saved = cv::theRNG().state;
  cv::theRNG().state = 0x5343524942ULL;  // "SCRIB"
  const bool trained = em->trainEM(train);
  cv::theRNG().state = saved;
  std::vector<double> out(static_cast<size_t>(samples.rows));
  // Colour differences below a grey level are noise: the covariances get
  // that much at least, so that a flat stroke does not make a spike.
  const double floor = 1e-4;
  std::vector<cv::Mat> covs;
  cv::Mat means, weights;
  if (trained) {
    em->getCovs(covs);
    means = em->getMeans();
    weights = em->getWeights();
  } else {
    cv::Mat mean, cov;
    cv::calcCovarMatrix(train, cov, mean, cv::COVAR_NORMAL | cv::COVAR_ROWS | cv::COVAR_SCALE,
                        CV_64F);
    covs = {cov};
    means = mean;
    weights = cv::Mat::ones(1, 1, CV_64F);
  }
  const int m = means.rows;
  std::vector<cv::Mat> inverse(m);
  std::vector<double> log_norm(m);
  for (int j = 0; j < m; ++j) {
    cv::Mat cov = covs[j] + cv::Mat::eye(dim, dim, CV_64F) * floor;
    inverse[j] = cov.inv(cv::DECOMP_CHOLESKY);
    log_norm[j] = std::log(std::max(1e-300, weights.at<double>(0, j))) -
                  0.5 * (dim * std::log(2 * M_PI) + std::log(cv::determinant(cov)));
  }
  std::vector<double> d(dim), terms(m);
  for (int i = 0; i < samples.rows; ++i) {
    const float* p = samples.ptr<float>(i);
    double best = -std::numeric_limits<double>::infinity();
    for (int j = 0; j < m; ++j) {
      const double* mu = means.ptr<double>(j);
      for (int c = 0; c < dim; ++c) d[c] = p[c] - mu[c];
      double q = 0;
      for (int a = 0; a < dim; ++a) {
        const double* row = inverse[j].ptr<double>(a);
        double s = 0;
        for (int b = 0; b < dim; ++b) s += row[b] * d[b];
        q += d[a] * s;
      }
      terms[j] = log_norm[j] - 0.5 * q;
      best = std::max(best, terms[j]);
    }
    double sum = 0;
    for (int j = 0; j < m; ++j) sum += std::exp(terms[j] - best);
    out[static_cast<size_t>(i)] = best + std::log(sum);
  }
  return out;
}

// What the user means by "this object": the object-coloured areas the
// blue strokes touch. Others keep a fraction of their H.
void KeepReachedFromObjectStrokes(const cv::Mat& scribbles, const ScribbleOptions& options,
                                  cv::Mat& h) {
  const cv::Mat object = h > 0.5f;
  const cv::Mat reached =
      PartsReached(object, StrokeMask(scribbles, options.tolerance, IsObjectStroke));
  for (int y = 0; y < h.rows; ++y) {
    const uint8_t* o = object.ptr<uint8_t>(y);
    const uint8_t* r = reached.ptr<uint8_t>(y);
    float* p = h.ptr<float>(y);
    for (int x = 0; x < h.cols; ++x) {
      if (o[x] && !r[x]) p[x] *= static_cast<float>(options.unreached_factor);
    }
  }
}

}  // namespace

StatusOr<cv::Mat> ForegroundProbability(const cv::Mat& image, const cv::Mat& scribbles,
                                        const ScribbleOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  CHECK(!image.empty() && image.depth() == CV_8U &&
        (image.channels() == 1 || image.channels() == 3));
  if (scribbles.size() != image.size()) {
    return InvalidArgument("scribbles are " + std::to_string(scribbles.cols) + "x" +
                           std::to_string(scribbles.rows) + " but the image is " +
                           std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                           ": draw them on a copy of the image");
  }
  CHECK_EQ(scribbles.type(), CV_8UC3);
  cv::Mat f, blurred;
  image.convertTo(f, CV_MAKETYPE(CV_32F, image.channels()), 1.0 / 255);
  const int blur_px = options.blur_px != -1 ? options.blur_px
                     : options.color_model == ScribbleOptions::ColorModel::kNearest ? 11
                                                                                     : 3;
  if (blur_px > 1) {
    cv::blur(f, blurred, cv::Size(blur_px, blur_px));
  } else {
    blurred = f.clone();
  }
  const int dim = blurred.channels();
  const int t = options.tolerance;
  std::vector<float> fg, bg;
  for (int y = 0; y < image.rows; ++y) {
    const cv::Vec3b* s = scribbles.ptr<cv::Vec3b>(y);
    const float* c = blurred.ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) {
      std::vector<float>* to = nullptr;
      if (IsObjectStroke(s[x], t)) to = &fg;
      if (IsBackgroundStroke(s[x], t)) to = &bg;
      if (to) to->insert(to->end(), c + x * dim, c + (x + 1) * dim);
    }
  }
  if (fg.empty() || bg.empty()) {
    return InvalidArgument(std::string("the scribbles have no ") +
                           (fg.empty() ? "blue (object)" : "red (background)") +
                           " pixel: draw at least one blue (object) and one red (background) "
                           "stroke, pure RGB 0,0,255 and 255,0,0");
  }
  cv::Mat h(image.size(), CV_32F);
  float* out = h.ptr<float>();
  if (options.color_model == ScribbleOptions::ColorModel::kNearest) {
    const std::vector<float> d_fg = NearestSquaredDistance(blurred, std::move(fg));
    const std::vector<float> d_bg = NearestSquaredDistance(blurred, std::move(bg));
    for (size_t i = 0; i < d_fg.size(); ++i) {
      const double sum = double(d_fg[i]) + d_bg[i];
      out[i] = sum > 0 ? static_cast<float>(d_bg[i] / sum) : 0.5f;
    }
  } else {
    const cv::Mat samples = blurred.reshape(1, static_cast<int>(blurred.total()));
    const std::vector<double> l_fg = MixtureLogLikelihood(fg, dim, samples, options);
    const std::vector<double> l_bg = MixtureLogLikelihood(bg, dim, samples, options);
    for (size_t i = 0; i < l_fg.size(); ++i) {
      // p_fg / (p_fg + p_bg), from log-likelihoods without overflow.
      out[i] = static_cast<float>(1 / (1 + std::exp(std::clamp(l_bg[i] - l_fg[i], -60.0, 60.0))));
    }
  }
  if (!options.anywhere) KeepReachedFromObjectStrokes(scribbles, options, h);
  return h;
}

// ---------------------------------------------------------------------------
// The local energy (eq. 6.13-6.14).
// ---------------------------------------------------------------------------
namespace {

cv::Mat UnitColor(const cv::Mat& image) {
  cv::Mat f;
  image.convertTo(f, CV_MAKETYPE(CV_32F, image.channels()), 1.0 / 255);
  return f;
}

}  // namespace

ContourEnergy::ContourEnergy(const cv::Mat& image, const cv::Mat& foreground,
                             const ContourOptions& options)
    : options_(options),
      pixels_(static_cast<double>(image.total())),
      length_b_px_(options.length_b_fraction * std::hypot(image.cols, image.rows)),
      color_(UnitColor(image)),
      foreground_(foreground) {
  CHECK(foreground.type() == CV_32FC1 && foreground.size() == image.size());
}

double ContourEnergy::ClassTerm(const FaceView& f) const {
  const PixelSums s = foreground_.Triangle(f.a, f.b, f.c);
  // Σ (1 − H(i|1)) for the object, Σ (1 − H(i|0)) = Σ H(i|1) for the rest.
  return f.mark ? s.count - s.sum[0] : s.sum[0];
}

double ContourEnergy::VarianceTerm(const FaceView& f) const {
  const PixelSums s = color_.Triangle(f.a, f.b, f.c);
  if (s.count < 1) return 0;
  // |I|f| σ²_f = 4/C Σ_c (Σ I² − (Σ I)² / n): the within-face sum of
  // squares, so splitting a face never raises it.
  double ss = 0;
  for (int c = 0; c < color_.channels(); ++c) {
    ss += std::max(0.0, s.sum_sq[c] - s.sum[c] * s.sum[c] / s.count);
  }
  return options_.beta_variance * 4 * ss / color_.channels();
}

double ContourEnergy::Face(const FaceView& f) const {
  return (1 - options_.alpha) * (ClassTerm(f) + VarianceTerm(f));
}

double ContourEnergy::Edge(const EdgeView& e) const {
  const double length = (e.b - e.a).norm();
  // |I| w_l + |I| β2 w_s, with |I| β2 = beta_boundary.
  double u = pixels_ * Sigmoid(length, options_.length_a, length_b_px_);
  // The border (a side of -1) is no boundary: objects may touch it.
  if (e.left_face_mark >= 0 && e.right_face_mark >= 0 && e.left_face_mark != e.right_face_mark) {
    u += options_.beta_boundary * length;
  }
  return options_.alpha * u;
}

double ContourEnergy::FaceMarkProbability(const FaceView& f) const {
  const PixelSums s = foreground_.Triangle(f.a, f.b, f.c);
  if (s.count < 1) return 0.5;
  return std::clamp(s.sum[0] / s.count, 0.05, 0.95);
}

// ---------------------------------------------------------------------------
// Reading the result out: rings and mask.
// ---------------------------------------------------------------------------
namespace {

Vec2 ToVec(const Point& p) { return Vec2(p.x(), p.y()); }

// Whether the edge of object face f opposite vertex i is on the outline.
bool OnOutline(const DelaunayProcess& process, FaceHandle f, int i) {
  const FaceHandle g = f->neighbor(i);
  return process.triangulation().is_infinite(g) || !process.FaceMark(g);
}

// Fills the pixels of triangle abc into `mask` by ImageStats::Triangle's
// rule (centre in the triangle; spans and rows half-open), so that the
// mask holds exactly the pixels the energy counted as object.
void FillTriangle(const Vec2& a, const Vec2& b, const Vec2& c, cv::Mat* mask) {
  const Vec2* v[3] = {&a, &b, &c};
  std::sort(v, v + 3, [](const Vec2* p, const Vec2* q) { return p->y() < q->y(); });
  const Vec2 &top = *v[0], &mid = *v[1], &bot = *v[2];
  if (bot.y() - top.y() <= 0) return;
  const int y0 = std::max(0, static_cast<int>(std::ceil(top.y() - 0.5)));
  const int y1 = std::min(mask->rows - 1, static_cast<int>(std::ceil(bot.y() - 0.5)) - 1);
  auto x_at = [](const Vec2& p, const Vec2& q, double y) {
    return p.x() + (q.x() - p.x()) * (y - p.y()) / (q.y() - p.y());
  };
  for (int y = y0; y <= y1; ++y) {
    const double yc = y + 0.5;
    const double xa = x_at(top, bot, yc);
    const double xb = yc < mid.y() ? x_at(top, mid, yc) : x_at(mid, bot, yc);
    const double xl = std::min(xa, xb), xr = std::max(xa, xb);
    const int x0 = std::max(0, static_cast<int>(std::ceil(xl - 0.5)));
    const int x1 = std::min(mask->cols, static_cast<int>(std::ceil(xr - 0.5)));
    uchar* row = mask->ptr<uchar>(y);
    for (int x = x0; x < x1; ++x) row[x] = 255;
  }
}

}  // namespace

std::vector<Polyline> ChainObjectBoundary(const DelaunayProcess& process) {
  const Delaunay& dt = process.triangulation();
  // Outline edges directed with their object face on the left (a face's
  // vertices are counter-clockwise, and the edge opposite vertex i runs
  // from ccw(i) to cw(i)), keyed by (from id, to id) for a deterministic
  // order whatever the memory layout of the triangulation.
  std::map<std::pair<uint32_t, uint32_t>, std::pair<FaceHandle, int>> outline;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    if (!process.FaceMark(f)) continue;
    for (int i = 0; i < 3; ++i) {
      if (!OnOutline(process, f, i)) continue;
      outline[{f->vertex(Delaunay::ccw(i))->info().id, f->vertex(Delaunay::cw(i))->info().id}] = {
          f, i};
    }
  }
  std::set<std::pair<uint32_t, uint32_t>> used;
  std::vector<Polyline> rings;
  for (const auto& [start_key, start] : outline) {
    if (used.count(start_key)) continue;
    Polyline ring;
    ring.closed = true;
    auto [f, i] = start;
    while (true) {
      const VertexHandle from = f->vertex(Delaunay::ccw(i)), to = f->vertex(Delaunay::cw(i));
      if (!used.insert({from->info().id, to->info().id}).second) break;
      ring.points.push_back(ToVec(from->point()));
      // The next outline edge leaves `to`: turn clockwise around it through
      // object faces, starting with f, until an edge leaving `to` has a
      // non-object face (or the outside) on its right. In face h, with `to`
      // at index j, the edge leaving it is the one opposite cw(j).
      FaceHandle h = f;
      int j = Delaunay::cw(i);
      while (!OnOutline(process, h, Delaunay::cw(j))) {
        h = h->neighbor(Delaunay::cw(j));
        j = h->index(to);
      }
      f = h;
      i = Delaunay::cw(j);
    }
    if (ring.points.size() >= 3) rings.push_back(std::move(ring));
  }
  return rings;
}

cv::Mat RasterizeObject(const DelaunayProcess& process, int width, int height) {
  cv::Mat mask(height, width, CV_8UC1, cv::Scalar(0));
  const Delaunay& dt = process.triangulation();
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    if (!process.FaceMark(f)) continue;
    FillTriangle(ToVec(f->vertex(0)->point()), ToVec(f->vertex(1)->point()),
                 ToVec(f->vertex(2)->point()), &mask);
  }
  return mask;
}

// ---------------------------------------------------------------------------
// The pipeline: H, births, annealing, read-out.
// ---------------------------------------------------------------------------
namespace {

// The object is what the blue strokes mark: object triangles that no chain
// of object triangles (sharing edges) links to one under a blue pixel go
// back to background. H already keeps most such islands out; the
// annealing can still leave one where H is near 0.5.
void RemoveUnreachedObjectFaces(const cv::Mat& scribbles, const ScribbleOptions& options,
                                DelaunayProcess& process) {
  const Delaunay& dt = process.triangulation();
  std::set<FaceHandle> reached;
  std::vector<FaceHandle> queue;
  const int t = options.tolerance;
  FaceHandle hint;
  for (int y = 0; y < scribbles.rows; ++y) {
    const cv::Vec3b* s = scribbles.ptr<cv::Vec3b>(y);
    for (int x = 0; x < scribbles.cols; ++x) {
      if (!IsObjectStroke(s[x], t)) continue;
      hint = dt.locate(Point(x + 0.5, y + 0.5), hint);
      if (!dt.is_infinite(hint) && process.FaceMark(hint) && reached.insert(hint).second) {
        queue.push_back(hint);
      }
    }
  }
  while (!queue.empty()) {
    const FaceHandle f = queue.back();
    queue.pop_back();
    for (int i = 0; i < 3; ++i) {
      const FaceHandle g = f->neighbor(i);
      if (!dt.is_infinite(g) && process.FaceMark(g) && reached.insert(g).second) {
        queue.push_back(g);
      }
    }
  }
  std::vector<FaceHandle> unreached;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    if (process.FaceMark(f) && !reached.count(f)) unreached.push_back(f);
  }
  for (FaceHandle f : unreached) process.SetFaceMark(f, 0);
}

// |∇m| / its 99th percentile (CV_32F); zero where `m` is flat.
cv::Mat NormalizedGradient(const cv::Mat& m) {
  cv::Mat gx, gy, magnitude;
  cv::Sobel(m, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(m, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::magnitude(gx, gy, magnitude);
  std::vector<float> values(magnitude.begin<float>(), magnitude.end<float>());
  const size_t k = std::min(values.size() - 1, values.size() * 99 / 100);
  std::nth_element(values.begin(), values.begin() + k, values.end());
  if (values[k] > 1e-6) magnitude /= values[k];
  return magnitude;
}

// Births where the object's outline can be: along the gradient of H (a
// band of about the mean filter's width around the boundary the scribbles
// imply) and along the image's own edges, which place the points
// precisely.
std::vector<double> ContourBirthWeights(const cv::Mat& image, const cv::Mat& foreground) {
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  cv::Mat g;
  gray.convertTo(g, CV_32F, 1.0 / 255);
  cv::GaussianBlur(g, g, cv::Size(), 1.0);
  cv::Mat density = NormalizedGradient(foreground) + NormalizedGradient(g);
  return BirthWeights(density);
}

}  // namespace

StatusOr<ContourResult> ExtractContour(const cv::Mat& image, const cv::Mat& scribbles,
                                       const ContourRunOptions& options, ParallelExecutor& executor,
                                       const TemperingCallback& callback, RunSummary* summary) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  PARSIMONY_RETURN_IF_ERROR(CheckModelImage(image, "dpp contour", 8));
  if (scribbles.type() != CV_8UC3) {
    return InvalidArgument("dpp contour needs the scribbles as an 8-bit color image");
  }
  StatusOr<cv::Mat> foreground = ForegroundProbability(image, scribbles, options.model.scribbles);
  if (!foreground.ok()) return foreground.status();
  auto energy = std::make_shared<ContourEnergy>(image, *foreground, options.model);
  ProcessOptions po = options.model.process;
  po.face_marks = true;
  po.edge_marks = false;
  auto problem = std::make_shared<ProcessProblem>(
      image.cols, image.rows, ContourBirthWeights(image, *foreground), energy, po);
  const DelaunayProcess::Snapshot best =
      Anneal(problem, options.anneal, executor, callback, summary);
  DelaunayProcess process(problem);
  process.Restore(best);
  if (!options.model.scribbles.anywhere) {
    RemoveUnreachedObjectFaces(scribbles, options.model.scribbles, process);
  }

  ContourResult out;
  out.rings = ChainObjectBoundary(process);
  out.mask = RasterizeObject(process, image.cols, image.rows);
  if (options.model.refine.band_px > 0) {
    const int t = options.model.scribbles.tolerance;
    out.mask = RefineObjectMask(image, out.mask, StrokeMask(scribbles, t, IsObjectStroke),
                                StrokeMask(scribbles, t, IsBackgroundStroke),
                                options.model.scribbles.anywhere, options.model.refine);
    // α trades fidelity for simplicity in the traced polygon too: the
    // tolerance grows as √(α / 0.05), 1 px at the default α.
    out.rings = RingsOfMask(out.mask, options.model.refine.tolerance_px *
                                          std::sqrt(options.model.alpha / 0.05));
  }
  std::set<std::pair<double, double>> vertices;
  for (const Polyline& r : out.rings) {
    for (const Vec2& p : r.points) vertices.insert({p.x(), p.y()});
  }
  out.num_vertices = static_cast<int>(vertices.size());
  out.num_points = process.num_points();
  for (auto f = process.triangulation().finite_faces_begin();
       f != process.triangulation().finite_faces_end(); ++f) {
    out.num_object_faces += process.FaceMark(f);
  }
  out.energy = process.Energy();
  return out;
}

}  // namespace parsimony::models::dpp
