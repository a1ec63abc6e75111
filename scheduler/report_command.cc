// `parsimony report DIR`: the batch's journals and reports read back and laid
// out as one HTML page (see report_command.h).
#include "scheduler/report_command.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/dpp_format.h"
#include "io/file_util.h"
#include "io/image.h"
#include "io/json_report.h"
#include "models/dpp/compression.h"
#include "scheduler/batch.h"
#include "scheduler/cli.h"
#include "scheduler/dpp_command.h"
#include "scheduler/dpp_sizing.h"
#include "scheduler/flags.h"

namespace parsimony::scheduler {

Status BatchReportOptions::Check() const {
  if (batch_dir.empty()) {
    return InvalidArgument(
        "BatchReportOptions.batch_dir is empty; give the -o directory of a 'parsimony batch' run");
  }
  if (max_image_px < 16 || max_image_px > 4096) {
    return InvalidArgument("BatchReportOptions.max_image_px = " + std::to_string(max_image_px) +
                           " must be in [16, 4096]");
  }
  if (max_embedded_svg_bytes < 0) {
    return InvalidArgument("BatchReportOptions.max_embedded_svg_bytes = " +
                           std::to_string(max_embedded_svg_bytes) + " must be >= 0");
  }
  return Status::Ok();
}

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Text.

// Text from a file (a path, an error message) as HTML text or attribute
// value. File names need not be UTF-8 and the page is, so a byte that is not
// part of well-formed UTF-8 becomes U+FFFD, as do control characters HTML
// forbids.
std::string Html(const std::string& s) {
  static const std::string kReplacement = "\xEF\xBF\xBD";
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const size_t n = io::Utf8SequenceLength(s, i);
    if (n == 0) {
      out += kReplacement;
      ++i;
      continue;
    }
    if (n > 1) {
      out.append(s, i, n);
    } else if (c == '&') {
      out += "&amp;";
    } else if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '"') {
      out += "&quot;";
    } else if (c == '\'') {
      out += "&#39;";
    } else if ((c < 0x20 && c != '\t' && c != '\n') || c == 0x7F) {
      out += kReplacement;
    } else {
      out += static_cast<char>(c);
    }
    i += n;
  }
  return out;
}

std::string Base64(const std::string& bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(bytes[i]) << 16) |
                       (static_cast<uint8_t>(bytes[i + 1]) << 8) |
                       static_cast<uint8_t>(bytes[i + 2]);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// A relative path as a URL path: everything but unreserved characters and
// '/' percent-encoded, so that '#', '?', '%' and blanks in file names work.
std::string UrlPath(const std::string& path) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::string Printf(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

// A report's number as a reader wants it: integers whole, others to four
// significant digits.
std::string Number(const nlohmann::json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number()) return Printf("%.4g", v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_string()) return Html(v.get<std::string>());
  return Html(v.dump());
}

// Axis labels: 3 significant digits, thousands as k and millions as M.
std::string AxisNumber(double v) {
  const double a = std::fabs(v);
  if (a >= 1e9) return Printf("%.3g", v);
  if (a >= 1e6) return Printf("%.3gM", v / 1e6);
  if (a >= 1e4) return Printf("%.3gk", v / 1e3);
  return Printf("%.4g", v);
}

std::string Seconds(double s) { return s < 10 ? Printf("%.2f s", s) : Printf("%.1f s", s); }

// ---------------------------------------------------------------------------
// Pictures, as data URIs.

struct Picture {
  std::string src;      // for <img src>; empty: none (then `problem` says why)
  std::string caption;  // HTML
  std::string problem;  // HTML
};

// `image` (8-bit, 1 or 3 channels) scaled to fit max_px and encoded; PNG
// keeps line drawings small and exact, JPEG is taken where it is smaller
// for a large picture (a photograph).
StatusOr<std::string> ThumbnailUri(const cv::Mat& image, int max_px) {
  try {
    cv::Mat small = image;
    const int longest = std::max(image.cols, image.rows);
    if (longest > max_px) {
      const double f = static_cast<double>(max_px) / longest;
      cv::resize(image, small,
                 cv::Size(std::max(1, static_cast<int>(std::lround(image.cols * f))),
                          std::max(1, static_cast<int>(std::lround(image.rows * f)))),
                 0, 0, cv::INTER_AREA);
    }
    std::vector<uchar> png, jpeg;
    cv::imencode(".png", small, png, {cv::IMWRITE_PNG_COMPRESSION, 6});
    if (png.size() > 64 * 1024) {
      cv::imencode(".jpg", small, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85});
      if (jpeg.size() < png.size()) {
        return "data:image/jpeg;base64," + Base64(std::string(jpeg.begin(), jpeg.end()));
      }
    }
    return "data:image/png;base64," + Base64(std::string(png.begin(), png.end()));
  } catch (const cv::Exception& e) {
    return Internal(std::string("cannot encode a preview: ") + e.what());
  }
}

std::string SizeText(int w, int h) { return std::to_string(w) + "&times;" + std::to_string(h); }

Picture RasterPicture(const fs::path& path, int max_px) {
  Picture p;
  StatusOr<io::LoadedImage> image = io::LoadImage(path.string());
  if (!image.ok()) {
    p.problem = Html(image.status().message());
    return p;
  }
  StatusOr<std::string> uri = ThumbnailUri(image->pixels, max_px);
  if (!uri.ok()) {
    p.problem = Html(uri.status().message());
    return p;
  }
  p.src = *uri;
  p.caption = SizeText(image->width, image->height);
  return p;
}

// A .dpp file rendered as `dpp decompress --scale` renders it (colours
// converted the same way: gray when every point is), at the scale that
// fits max_px.
Picture DppPicture(const fs::path& path, int max_px) {
  Picture p;
  StatusOr<io::PointImage> in = io::ReadPointImage(path.string());
  if (!in.ok()) {
    p.problem = Html(in.status().message());
    return p;
  }
  const double scale = std::min(1.0, static_cast<double>(max_px) / std::max(in->width, in->height));
  // A residual layer decodes at the stored size whatever the scale.
  if (!in->residual.empty() &&
      double(in->width) * in->height > double(io::ImageLoadOptions().max_pixels)) {
    p.problem = Html(path.string() + ": too large to render with its residual layer");
    return p;
  }
  cv::Mat image;
  try {
    image = RenderFile(*in, scale);
  } catch (const std::exception& e) {
    p.problem = Html(path.string() + ": cannot render: " + e.what());
    return p;
  }
  StatusOr<std::string> uri = ThumbnailUri(image, max_px);
  if (!uri.ok()) {
    p.problem = Html(uri.status().message());
    return p;
  }
  p.src = *uri;
  p.caption = "decoded, " + SizeText(in->width, in->height) + " from " +
              std::to_string(in->points.size()) + " points";
  return p;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// ---------------------------------------------------------------------------
// The batch as its files record it.

struct Entry {
  std::string key;    // the journal's key (Journal: "key", else the input's)
  std::string input;  // as given to the batch
  bool ok = false;
  std::string message;  // why it failed
  std::string cut;      // why it stopped early (--time-limit); empty: it did not
  double seconds = 0;
  std::string output_as_given, report_as_given;  // from the journal's "outputs"
  std::optional<fs::path> report_path;
  nlohmann::json report;  // null when none was found or it does not parse
  std::string report_problem;
};

// Where the files a journal or report names are now. Paths were written as
// the batch was given them, relative to the directory it ran in, and the
// batch directory may have been moved or copied since; so a file the batch
// wrote is looked for inside DIR first (the longest tail of its path that
// names a file there), and an input where the batch ran.
class Locator {
 public:
  explicit Locator(fs::path dir) : dir_(std::move(dir)) {}

  // A relative -o of the batch (the report's options.output) says where the
  // batch ran: DIR with that tail removed.
  void LearnBatchDirectory(const nlohmann::json& report) {
    if (batch_cwd_ || !report.is_object() || !report.contains("options")) return;
    const nlohmann::json& options = report["options"];
    if (!options.is_object() || !options.contains("output") || !options["output"].is_string()) {
      return;
    }
    const fs::path given = fs::path(options["output"].get<std::string>()).lexically_normal();
    if (given.is_absolute()) return;
    std::vector<fs::path> tail;
    for (const fs::path& part : given) {
      if (part == "..") return;  // the batch's directory is not recoverable
      if (!part.empty() && part != ".") tail.push_back(part);
    }
    std::error_code ec;
    for (const fs::path& dir : {dir_, fs::weakly_canonical(dir_, ec)}) {
      std::vector<fs::path> parts(dir.begin(), dir.end());
      while (!parts.empty() && parts.back().empty()) parts.pop_back();
      if (parts.size() < tail.size() ||
          !std::equal(tail.begin(), tail.end(), parts.end() - tail.size())) {
        continue;
      }
      fs::path cwd;
      for (size_t i = 0; i + tail.size() < parts.size(); ++i) cwd /= parts[i];
      batch_cwd_ = cwd;
      return;
    }
  }

  std::optional<fs::path> Written(const std::string& as_given) const {
    if (as_given.empty()) return std::nullopt;
    const fs::path p = fs::path(as_given).lexically_normal();
    std::vector<fs::path> parts;
    for (const fs::path& part : p.relative_path()) parts.push_back(part);
    for (size_t k = 0; k < parts.size(); ++k) {
      fs::path candidate = dir_;
      for (size_t i = k; i < parts.size(); ++i) candidate /= parts[i];
      if (IsFile(candidate)) return candidate;
    }
    return Given(as_given);
  }

  std::optional<fs::path> Input(const std::string& key, const std::string& as_given) const {
    if (!key.empty() && fs::path(key).is_absolute() && IsFile(key)) return fs::path(key);
    return Given(as_given);
  }

 private:
  static bool IsFile(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
  }
  std::optional<fs::path> Given(const std::string& as_given) const {
    if (as_given.empty()) return std::nullopt;
    const fs::path p(as_given);
    if (p.is_absolute()) return IsFile(p) ? std::optional<fs::path>(p) : std::nullopt;
    if (batch_cwd_ && IsFile(*batch_cwd_ / p)) return *batch_cwd_ / p;
    if (IsFile(p)) return fs::absolute(p);
    return std::nullopt;
  }

  fs::path dir_;
  std::optional<fs::path> batch_cwd_;
};

struct Batch {
  std::vector<fs::path> journals;
  std::vector<Entry> entries;  // one per key, by input
  int unreadable_lines = 0;    // journal lines that did not parse
  // Inputs batch-plan.json lists that no journal records yet (a batch still
  // running, interrupted, or a shard not run).
  std::vector<std::string> not_run;
};

// The plan a batch writes when it (or any shard) starts: every input, so
// that the page can say which have not run. Optional: older batches have
// none, and a damaged one only loses that list.
std::vector<BatchItem> PlannedInputs(const fs::path& dir) {
  StatusOr<BatchPlan> plan = ReadPlan(dir.string());
  return plan.ok() ? plan->items : std::vector<BatchItem>{};
}

// journal.jsonl, journal.shard-I-of-N.jsonl: journal*.jsonl.
bool IsJournalName(const std::string& name) {
  return name.size() >= 13 && name.compare(0, 7, "journal") == 0 &&
         name.compare(name.size() - 6, 6, ".jsonl") == 0;
}

StatusOr<Batch> ReadBatch(const fs::path& dir) {
  Batch batch;
  std::error_code ec;
  std::vector<std::pair<fs::file_time_type, fs::path>> journals;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec) || !IsJournalName(it->path().filename().string())) continue;
    journals.emplace_back(fs::last_write_time(it->path(), ec), it->path());
  }
  if (ec) {
    return FailedPrecondition("cannot list " + io::internal::QuotePath(dir.string()) + ": " +
                              ec.message());
  }
  const std::vector<BatchItem> plan = PlannedInputs(dir);
  if (journals.empty() && plan.empty()) {
    return InvalidArgument(io::internal::QuotePath(dir.string()) +
                           " holds no journal.jsonl: it is not the output directory of a "
                           "'parsimony batch' run; give the directory that batch's -o named");
  }
  // Later lines supersede earlier ones; across journals (a batch rerun with
  // other shards), the file written last wins.
  std::sort(journals.begin(), journals.end());
  std::map<std::string, Entry> by_key;
  for (const auto& [time, path] : journals) {
    batch.journals.push_back(path);
    StatusOr<Journal> journal = Journal::Open(path.string());
    if (!journal.ok()) return journal.status();
    batch.unreadable_lines += journal->unreadable_lines();
    for (const auto& [key, j] : journal->entries()) {
      Entry e;
      e.input = j["input"].get<std::string>();
      e.key = key;
      e.ok = EntryOk(j);
      if (j.contains("message") && j["message"].is_string())
        e.message = j["message"].get<std::string>();
      if (j.contains("seconds") && j["seconds"].is_number()) e.seconds = j["seconds"].get<double>();
      if (j.contains("cut") && j["cut"].is_string()) e.cut = j["cut"].get<std::string>();
      if (j.contains("outputs") && j["outputs"].is_array()) {
        const nlohmann::json& o = j["outputs"];
        if (o.size() > 0 && o[0].is_string()) e.output_as_given = o[0].get<std::string>();
        if (o.size() > 1 && o[1].is_string()) e.report_as_given = o[1].get<std::string>();
      }
      by_key[key] = std::move(e);
    }
  }
  for (const BatchItem& item : plan) {
    if (!by_key.count(item.key)) batch.not_run.push_back(item.input);
  }
  for (auto& [key, e] : by_key) batch.entries.push_back(std::move(e));
  std::stable_sort(batch.entries.begin(), batch.entries.end(),
                   [](const Entry& a, const Entry& b) { return a.input < b.input; });
  return batch;
}

// Every report (.json with "command" and "input") under `dir`, by input;
// only for entries whose journal line names no report (failed jobs).
std::map<std::string, fs::path> IndexReports(const fs::path& dir) {
  std::map<std::string, fs::path> index;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec) || Lower(it->path().extension().string()) != ".json") continue;
    if (it->file_size(ec) > (16 << 20)) continue;
    StatusOr<nlohmann::json> j = io::ReadJson(it->path().string());
    if (!j.ok() || !j->is_object() || !j->contains("input") || !(*j)["input"].is_string() ||
        !j->contains("command")) {
      continue;
    }
    index.emplace((*j)["input"].get<std::string>(), it->path());
  }
  return index;
}

void AttachReports(const fs::path& dir, Locator& locator, Batch& batch) {
  std::optional<std::map<std::string, fs::path>> index;
  for (Entry& e : batch.entries) {
    e.report_path = locator.Written(e.report_as_given);
    if (!e.report_path) {
      if (!index) index = IndexReports(dir);
      auto it = index->find(e.input);
      if (it != index->end()) e.report_path = it->second;
    }
    if (!e.report_path) {
      e.report_problem = e.report_as_given.empty() ? "no report found"
                                                   : "report " + e.report_as_given + " not found";
      continue;
    }
    StatusOr<nlohmann::json> report = io::ReadJson(e.report_path->string());
    if (!report.ok() || !report->is_object()) {
      e.report_problem =
          report.ok() ? e.report_path->string() + " is not a report" : report.status().message();
      continue;
    }
    e.report = std::move(*report);
    if (e.cut.empty() && e.report.contains("cut") && e.report["cut"].is_string()) {
      e.cut = e.report["cut"].get<std::string>();
    }
    locator.LearnBatchDirectory(e.report);
  }
}

// ---------------------------------------------------------------------------
// The page.

const nlohmann::json* Field(const nlohmann::json& j, const char* key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() || it->is_null() ? nullptr : &*it;
}

std::string CommandOf(const Entry& e) {
  const nlohmann::json* c = Field(e.report, "command");
  return c && c->is_string() ? c->get<std::string>() : "(no report)";
}

// The best energy against proposals (or nodes), as a small SVG: log x when
// the run spans two decades or more (annealing improves most early on), each
// axis labelled at its ends.
std::string TracePlot(const nlohmann::json* trace) {
  if (!trace || !trace->is_object()) {
    return "<p class=\"no-trace\">no energy trace recorded</p>";
  }
  std::string x_name = "proposals";
  if (const nlohmann::json* x = Field(*trace, "x"); x && x->is_string())
    x_name = x->get<std::string>();
  std::vector<std::pair<double, double>> points;
  if (const nlohmann::json* p = Field(*trace, "points"); p && p->is_array()) {
    for (const nlohmann::json& q : *p) {
      if (!q.is_array() || q.size() < 2 || !q[0].is_number() || !q[1].is_number()) continue;
      const double x = q[0].get<double>(), y = q[1].get<double>();
      if (std::isfinite(x) && std::isfinite(y)) points.emplace_back(x, y);
    }
  }
  if (points.size() < 2) {
    return "<p class=\"no-trace\">energy trace too short to plot (" +
           std::to_string(points.size()) + " point" + (points.size() == 1 ? "" : "s") + ")</p>";
  }
  constexpr double kWidth = 340, kHeight = 190, kLeft = 64, kRight = 14, kTop = 10, kBottom = 40;
  constexpr double kPlotW = kWidth - kLeft - kRight, kPlotH = kHeight - kTop - kBottom;
  double x0 = points[0].first, x1 = x0, y0 = points[0].second, y1 = y0;
  for (const auto& [x, y] : points) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  const bool log_x = x0 > 0 && x1 / x0 >= 100;
  auto tx = [&](double x) { return log_x ? std::log10(x) : x; };
  double t0 = tx(x0), t1 = tx(x1);
  if (t1 == t0) {
    t0 -= 0.5;
    t1 += 0.5;
  }
  if (y1 == y0) {
    const double pad = y0 != 0 ? std::fabs(y0) * 0.05 : 1;
    y0 -= pad;
    y1 += pad;
  }
  auto px = [&](double x) { return kLeft + (tx(x) - t0) / (t1 - t0) * kPlotW; };
  auto py = [&](double y) { return kTop + (1 - (y - y0) / (y1 - y0)) * kPlotH; };

  std::string svg = "<svg class=\"trace\" width=\"" + Printf("%.0f", kWidth) + "\" height=\"" +
                    Printf("%.0f", kHeight) + "\" viewBox=\"0 0 " + Printf("%.0f", kWidth) + " " +
                    Printf("%.0f", kHeight) + "\" role=\"img\"><title>best energy against " +
                    Html(x_name) + "</title>";
  // Axes.
  svg += "<path class=\"axis\" d=\"M" + Printf("%.1f", kLeft) + "," + Printf("%.1f", kTop) + "V" +
         Printf("%.1f", kTop + kPlotH) + "H" + Printf("%.1f", kLeft + kPlotW) + "\"/>";
  // x ticks: decades on a log axis, else both ends and the middle.
  std::vector<double> x_ticks;
  if (log_x) {
    for (double e = std::ceil(std::log10(x0)); e <= std::floor(std::log10(x1)) + 1e-9; ++e) {
      x_ticks.push_back(std::pow(10.0, e));
    }
  }
  if (x_ticks.size() < 2) x_ticks = {x0, log_x ? std::sqrt(x0 * x1) : (x0 + x1) / 2, x1};
  for (double x : x_ticks) {
    const double p = px(x);
    svg += "<path class=\"tick\" d=\"M" + Printf("%.1f", p) + "," + Printf("%.1f", kTop + kPlotH) +
           "v4\"/><text class=\"tick-label\" x=\"" + Printf("%.1f", p) + "\" y=\"" +
           Printf("%.1f", kTop + kPlotH + 15) + "\" text-anchor=\"middle\">" + AxisNumber(x) +
           "</text>";
  }
  for (double y : {y0, (y0 + y1) / 2, y1}) {
    const double p = py(y);
    svg += "<path class=\"tick\" d=\"M" + Printf("%.1f", kLeft - 4) + "," + Printf("%.1f", p) +
           "h4\"/><text class=\"tick-label\" x=\"" + Printf("%.1f", kLeft - 6) + "\" y=\"" +
           Printf("%.1f", p + 3.5) + "\" text-anchor=\"end\">" + AxisNumber(y) + "</text>";
  }
  svg += "<text class=\"axis-label\" x=\"" + Printf("%.1f", kLeft + kPlotW / 2) + "\" y=\"" +
         Printf("%.1f", kHeight - 6) + "\" text-anchor=\"middle\">" + Html(x_name) +
         (log_x ? " (log scale)" : "") + "</text>";
  svg += "<text class=\"axis-label\" transform=\"translate(12," +
         Printf("%.1f", kTop + kPlotH / 2) +
         ") rotate(-90)\" text-anchor=\"middle\">best energy</text>";
  svg += "<polyline class=\"energy\" points=\"";
  for (size_t i = 0; i < points.size(); ++i) {
    if (i > 0) svg += ' ';
    svg += Printf("%.1f", px(points[i].first)) + "," + Printf("%.1f", py(points[i].second));
  }
  svg += "\"/></svg>";
  return svg;
}

// The figures of a report worth a glance, in this order where present.
std::string FiguresTable(const Entry& e) {
  static const std::vector<std::pair<const char*, const char*>> kFigures = {
      {"curves", "curves"},
      {"control_points", "control points"},
      {"num_layers", "layers"},
      {"semi_transparent_layers", "semi-transparent layers"},
      {"gradients", "gradients"},
      {"polylines", "polylines"},
      {"polygons", "polygons"},
      {"vertices", "vertices"},
      {"points", "points"},
      {"triangles", "triangles"},
      {"bytes", "bytes"},
      {"budget_bytes", "byte budget"},
      {"bits_per_pixel", "bits per pixel"},
      {"ssim", "SSIM"},
      {"psnr_db", "PSNR (dB)"},
      {"tiles", "tiles"},
      {"length_px", "length (px)"},
      {"format", "format"},
  };
  std::string rows;
  auto row = [&](const std::string& label, const std::string& value) {
    rows += "<tr><th>" + label + "</th><td>" + value + "</td></tr>";
  };
  const nlohmann::json* result = Field(e.report, "result");
  if (result && result->is_object()) {
    for (const auto& [key, label] : kFigures) {
      const nlohmann::json* v = Field(*result, key);
      if (!v || v->is_object() || v->is_array()) continue;
      row(label, std::string(key) == "ssim" && v->is_number() ? Printf("%.4f", v->get<double>())
                                                              : Number(*v));
    }
    const nlohmann::json* w = Field(*result, "width");
    const nlohmann::json* h = Field(*result, "height");
    if (w && h && w->is_number_integer() && h->is_number_integer()) {
      row("size", SizeText(w->get<int>(), h->get<int>()));
    }
    const nlohmann::json* energy = Field(*result, "energy");
    if (energy && energy->is_object()) energy = Field(*energy, "total");
    if (energy && energy->is_number()) row("energy", Number(*energy));
    if (const nlohmann::json* run = Field(*result, "run"); run && run->is_object()) {
      const nlohmann::json* initial = Field(*run, "initial_energy");
      const nlohmann::json* best = Field(*run, "best_energy");
      if (initial && best && initial->is_number() && best->is_number()) {
        row("best energy", Number(*initial) + " &rarr; " + Number(*best));
      }
      if (const nlohmann::json* p = Field(*run, "proposals"); p && p->is_number()) {
        row("proposals", Number(*p));
      }
      if (const nlohmann::json* t = Field(*run, "termination"); t && t->is_string()) {
        row("termination", Html(t->get<std::string>()));
      }
    }
  }
  row("seconds", Seconds(e.seconds));
  return "<table class=\"figures\">" + rows + "</table>";
}

std::string Figure(const Picture& p, const std::string& what) {
  if (p.src.empty()) {
    return "<figure class=\"missing\"><div class=\"placeholder\">" + p.problem +
           "</div><figcaption>" + what + "</figcaption></figure>";
  }
  return "<figure><img src=\"" + p.src + "\" alt=\"" + what + "\"><figcaption>" + what +
         (p.caption.empty() ? "" : ", " + p.caption) + "</figcaption></figure>";
}

class PageBuilder {
 public:
  PageBuilder(const BatchReportOptions& options, const fs::path& page_dir, Locator& locator)
      : options_(options), page_dir_(page_dir), locator_(locator) {}

  Picture InputPicture(const Entry& e) const {
    const std::optional<fs::path> path = locator_.Input(e.key, e.input);
    if (!path) {
      Picture p;
      p.problem = "input " + Html(e.input) + " not found";
      return p;
    }
    return PictureOf(*path);
  }

  Picture OutputPicture(const Entry& e) const {
    std::string as_given = e.output_as_given;
    if (as_given.empty()) {
      if (const nlohmann::json* o = Field(e.report, "output"); o && o->is_string())
        as_given = o->get<std::string>();
    }
    const std::optional<fs::path> path = locator_.Written(as_given);
    if (!path) {
      Picture p;
      p.problem =
          as_given.empty() ? "no output recorded" : "output " + Html(as_given) + " not found";
      return p;
    }
    return PictureOf(*path);
  }

  // By extension, for outputs and inputs alike (`dpp decompress` reads .dpp
  // files); anything else is tried as an image.
  Picture PictureOf(const fs::path& path) const {
    const std::string ext = Lower(path.extension().string());
    if (ext == ".dpp") return DppPicture(path, options_.max_image_px);
    if (ext == ".svg") return SvgPicture(path);
    return RasterPicture(path, options_.max_image_px);
  }

  // A browser draws SVG itself: small ones go in the page, large ones are
  // linked so that the page stays quick to open.
  Picture SvgPicture(const fs::path& path) const {
    Picture p;
    std::error_code ec;
    const uintmax_t size = fs::file_size(path, ec);
    if (!ec && size <= static_cast<uintmax_t>(options_.max_embedded_svg_bytes)) {
      StatusOr<std::string> text = io::ReadFile(path.string());
      if (!text.ok()) {
        p.problem = Html(text.status().message());
        return p;
      }
      p.src = "data:image/svg+xml;base64," + Base64(*text);
    } else {
      const fs::path relative = fs::relative(path, page_dir_, ec);
      p.src = UrlPath((ec || relative.empty() ? fs::absolute(path) : relative).generic_string());
      if (fs::path(p.src).is_absolute()) p.src = "file://" + p.src;
    }
    p.caption = Html(path.filename().string());
    return p;
  }

  std::string FailureCard(const Entry& e) const {
    std::string card = "<section class=\"card failed\"><h3>" + Html(e.input) +
                       "</h3><p class=\"message\">" +
                       Html(e.message.empty() ? "(no message)" : e.message) + "</p>";
    // The input is shown when it decodes: the job failed later than that.
    const Picture in = InputPicture(e);
    if (!in.src.empty()) card += "<div class=\"pictures\">" + Figure(in, "input") + "</div>";
    card += "<p class=\"meta\">" + Html(CommandOf(e)) + ", " + Seconds(e.seconds) + "</p>";
    return card + "</section>\n";
  }

  std::string Card(const Entry& e) const {
    std::string card = "<section class=\"card ok\"><h3>" + Html(e.input) + "</h3>";
    card += "<div class=\"pictures\">" + Figure(InputPicture(e), "input") +
            Figure(OutputPicture(e), "output") + "</div>";
    card += "<div class=\"details\">";
    if (!e.report_problem.empty()) {
      card += "<p class=\"problem\">" + Html(e.report_problem) + "</p>";
    }
    if (!e.cut.empty()) card += "<p class=\"problem cut\">" + Html(e.cut) + "</p>";
    card += "<div>" + FiguresTable(e);
    const nlohmann::json* result = Field(e.report, "result");
    if (const nlohmann::json* run = result ? Field(*result, "run") : nullptr) {
      if (const nlohmann::json* brief = Field(*run, "brief"); brief && brief->is_string()) {
        card += "<p class=\"brief\">" + Html(brief->get<std::string>()) + "</p>";
      }
    }
    if (const nlohmann::json* warnings = result ? Field(*result, "warnings") : nullptr;
        warnings && warnings->is_array()) {
      for (const nlohmann::json& w : *warnings) {
        if (w.is_string()) card += "<p class=\"warning\">" + Html(w.get<std::string>()) + "</p>";
      }
    }
    card += "</div>" + TracePlot(Field(e.report, "trace")) + "</div>";
    return card + "</section>\n";
  }

 private:
  const BatchReportOptions& options_;
  fs::path page_dir_;
  Locator& locator_;
};

const char kStyle[] = R"(
body { font: 14px/1.4 system-ui, sans-serif; margin: 24px; color: #222; background: #f4f4f2; }
h1 { margin: 0 0 4px; font-size: 22px; }
h2 { font-size: 18px; margin: 24px 0 8px; }
h3 { font-size: 14px; margin: 0 0 8px; word-break: break-all; }
.dir { color: #666; margin: 0 0 12px; word-break: break-all; }
table { border-collapse: collapse; }
th, td { text-align: left; padding: 2px 10px 2px 0; vertical-align: top; }
th { font-weight: 600; color: #555; }
.summary-tables { display: flex; gap: 40px; flex-wrap: wrap; align-items: flex-start; }
.by-command th, .by-command td { border-bottom: 1px solid #ddd; padding-right: 16px; }
.card { background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: 12px;
        margin: 0 0 14px; }
.card.failed { border-color: #d33; background: #fff5f5; }
.message { color: #a00; white-space: pre-wrap; word-break: break-word; margin: 0 0 8px; }
.pictures { display: flex; gap: 12px; flex-wrap: wrap; }
figure { margin: 0; }
figure img, .placeholder { display: block; max-width: 300px; max-height: 300px;
        border: 1px solid #ccc; background: #fff; }
.placeholder { width: 240px; height: 120px; padding: 8px; box-sizing: border-box; color: #a00;
        font-size: 12px; overflow: auto; word-break: break-word; }
figcaption { font-size: 12px; color: #666; margin-top: 2px; max-width: 300px; word-break: break-all; }
.details { display: flex; gap: 24px; flex-wrap: wrap; margin-top: 10px; align-items: flex-start; }
.figures th, .figures td { font-size: 13px; padding: 1px 10px 1px 0; }
.brief, .meta { font-size: 12px; color: #666; margin: 6px 0 0; max-width: 420px; }
.warning, .problem { font-size: 12px; color: #a60; margin: 4px 0 0; }
.no-trace { color: #888; font-style: italic; }
details.not-run { margin-top: 10px; font-size: 13px; }
svg.trace { background: #fafafa; border: 1px solid #e4e4e4; }
svg.trace .axis, svg.trace .tick { stroke: #555; fill: none; stroke-width: 1; }
svg.trace .energy { stroke: #1f6fd1; fill: none; stroke-width: 1.6; }
svg.trace text { font-size: 10px; fill: #444; }
svg.trace .axis-label { font-size: 11px; fill: #222; }
)";

// Counts the pictures that decoded, for a headless browser's --dump-dom.
const char kScript[] = R"(<script>
window.addEventListener('load', function () {
  var images = document.images, loaded = 0;
  for (var i = 0; i < images.length; ++i) {
    if (images[i].complete && images[i].naturalWidth > 0) ++loaded;
  }
  document.body.dataset.imagesLoaded = loaded;
  document.body.dataset.imagesTotal = images.length;
});
</script>)";

std::string Page(const BatchReportOptions& options, const Batch& batch, const PageBuilder& builder,
                 BatchReportSummary* summary) {
  struct Tally {
    int done = 0, failed = 0;
    double seconds = 0;
  };
  std::map<std::string, Tally> by_command;
  for (const Entry& e : batch.entries) {
    Tally& t = by_command[CommandOf(e)];
    (e.ok ? t.done : t.failed) += 1;
    t.seconds += e.seconds;
    (e.ok ? summary->succeeded : summary->failed) += 1;
    summary->seconds += e.seconds;
    summary->cut += !e.cut.empty();
  }
  summary->not_run = static_cast<int>(batch.not_run.size());
  summary->inputs = static_cast<int>(batch.entries.size());
  summary->journals = static_cast<int>(batch.journals.size());

  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
      "<title>Parsimony batch report: " +
      Html(options.batch_dir) + "</title><style>" + kStyle + "</style>" + kScript +
      "</head>\n<body>\n<header><h1>Batch report</h1><p class=\"dir\">" + Html(options.batch_dir) +
      "</p><div class=\"summary-tables\"><table class=\"summary\">";
  html += "<tr><th>inputs</th><td>" + std::to_string(summary->inputs) + "</td></tr>";
  html += "<tr><th>done</th><td id=\"done\">" + std::to_string(summary->succeeded) + "</td></tr>";
  html += "<tr><th>failed</th><td id=\"failed\">" + std::to_string(summary->failed) + "</td></tr>";
  if (summary->cut > 0) {
    html += "<tr><th>cut by the time limit</th><td id=\"cut\">" + std::to_string(summary->cut) +
            "</td></tr>";
  }
  if (summary->not_run > 0) {
    html += "<tr><th>not run yet</th><td id=\"not-run\">" + std::to_string(summary->not_run) +
            "</td></tr>";
  }
  html += "<tr><th>total seconds</th><td>" + Seconds(summary->seconds) + "</td></tr>";
  html += "<tr><th>journals</th><td>" + std::to_string(summary->journals) + "</td></tr>";
  html +=
      "</table><table class=\"by-command\"><tr><th>command</th><th>done</th><th>failed</th>"
      "<th>seconds</th></tr>";
  for (const auto& [command, t] : by_command) {
    html += "<tr><td>" + Html(command) + "</td><td>" + std::to_string(t.done) + "</td><td>" +
            std::to_string(t.failed) + "</td><td>" + Seconds(t.seconds) + "</td></tr>";
  }
  html += "</table></div>";
  if (batch.unreadable_lines > 0) {
    html += "<p class=\"problem\">" + std::to_string(batch.unreadable_lines) +
            " journal line(s) could not be read and were left out</p>";
  }
  if (!batch.not_run.empty()) {
    html += "<details class=\"not-run\"><summary>" + std::to_string(batch.not_run.size()) +
            " planned input(s) no journal records yet</summary><ul>";
    for (const std::string& input : batch.not_run) html += "<li>" + Html(input) + "</li>";
    html += "</ul></details>";
  }
  html += "</header>\n";
  if (summary->failed > 0) {
    html += "<h2 id=\"failures\">Failed (" + std::to_string(summary->failed) + ")</h2>\n";
    for (const Entry& e : batch.entries) {
      if (!e.ok) html += builder.FailureCard(e);
    }
  }
  html += "<h2 id=\"results\">Results (" + std::to_string(summary->succeeded) + ")</h2>\n";
  for (const Entry& e : batch.entries) {
    if (e.ok) html += builder.Card(e);
  }
  if (summary->succeeded == 0) html += "<p class=\"empty\">No input has succeeded yet.</p>\n";
  return html + "</body></html>\n";
}

// One line whatever the message holds.
void PrintError(const std::string& message) {
  std::string line = message;
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  std::fprintf(stderr, "parsimony: error: %s\n", line.c_str());
}

}  // namespace

StatusOr<BatchReportSummary> WriteBatchReport(const BatchReportOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  const std::string quoted = io::internal::QuotePath(options.batch_dir);
  std::error_code ec;
  const fs::file_status st = fs::status(options.batch_dir, ec);
  if (!fs::exists(st)) {
    return NotFound("batch directory " + quoted +
                    " does not exist; give the -o directory of a 'parsimony batch' run");
  }
  if (!fs::is_directory(st)) {
    return InvalidArgument(quoted +
                           " is not a directory; give the -o directory of a 'parsimony batch' "
                           "run");
  }
  const fs::path dir = fs::absolute(options.batch_dir).lexically_normal();
  const std::string output = options.output.empty()
                                 ? (fs::path(options.batch_dir) / "index.html").string()
                                 : options.output;
  // An unusable -o is the user's to fix, as for every command's outputs.
  StatusOr<io::OutputTarget> target = io::CheckOutputPath(output);
  if (!target.ok()) {
    return InvalidArgument((options.output.empty() ? "" : "-o: ") + target.status().message());
  }
  if (target->kind == io::OutputTarget::Kind::kFile) {
    const std::string ext = Lower(fs::path(output).extension().string());
    if (ext != ".html" && ext != ".htm") {
      return InvalidArgument("-o " + io::internal::QuotePath(output) +
                             ": 'report' writes HTML; name it " +
                             fs::path(output).replace_extension(".html").string());
    }
  }

  StatusOr<Batch> batch = ReadBatch(dir);
  if (!batch.ok()) return batch.status();
  Locator locator(dir);
  AttachReports(dir, locator, *batch);
  // Links are relative to where the page lies.
  const fs::path page_dir =
      target->kind == io::OutputTarget::Kind::kFile ? fs::absolute(output).parent_path() : dir;
  PageBuilder builder(options, page_dir, locator);
  BatchReportSummary summary;
  const std::string html = Page(options, *batch, builder, &summary);
  PARSIMONY_RETURN_IF_ERROR(io::WriteFileAtomically(output, html));
  summary.output = output;
  return summary;
}

int RunReportCommand(const std::vector<std::string>& args) {
  BatchReportOptions options;
  FlagParser flags("report", "parsimony report DIR [-o FILE.html] [options]");
  flags.AddString("output", &options.output, "write the page here (default: DIR/index.html)", 'o');
  flags.AddInt("image-px", &options.max_image_px,
               "embed pictures scaled down to this longest side, in pixels",
               Bounds::Closed(16, 4096), "BatchReportOptions.max_image_px");
  bool quiet = false;
  flags.AddBool("quiet", &quiet, "no summary line on standard output");
  std::vector<std::string> dirs;
  flags.SetPositionals("DIR", &dirs, 1, 1,
                       "a batch output directory (the -o DIR of 'parsimony batch')");
  Status status = flags.Parse(args);
  if (status.ok() && flags.help_requested()) {
    std::cout << "write DIR/index.html: one page with a batch's inputs, outputs, figures and "
                 "energy traces\n\n"
              << flags.Help();
    return kExitOk;
  }
  if (status.ok()) {
    options.batch_dir = dirs[0];
    status = options.Check();
  }
  if (!status.ok()) {
    PrintError(flags.UserTerms(status.message()));
    return kExitUsage;
  }
  StatusOr<BatchReportSummary> summary = WriteBatchReport(options);
  if (!summary.ok()) {
    PrintError(flags.UserTerms(summary.status().message()));
    return summary.status().code() == StatusCode::kInvalidArgument ? kExitUsage : kExitJobFailed;
  }
  if (!quiet && summary->output != "-" && summary->output != "/dev/stdout") {
    std::printf("report: %d input(s), %d done, %d failed; wrote %s\n", summary->inputs,
                summary->succeeded, summary->failed, summary->output.c_str());
  }
  return kExitOk;
}

}  // namespace parsimony::scheduler
