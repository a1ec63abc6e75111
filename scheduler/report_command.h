// `parsimony report DIR`: one HTML page showing a whole batch's results, for
// a person to look over (and for a headless browser to check).
//
// The page is self-contained: every picture is embedded as a data URI (the
// inputs usually lie outside DIR, and a page that can be mailed or archived
// alone is the point), except SVG outputs larger than
// BatchReportOptions::max_embedded_svg_bytes, which are linked by a path
// relative to the page. It shows a summary (inputs done, failed, cut short by
// --time-limit, planned but not run yet; seconds; by command), the failed
// inputs first with their messages, then one card per input: the input
// beside its output rendered (.dpp files decoded as `dpp decompress` does),
// the figures of its report and a plot of the best energy against proposals
// (or search nodes) when the report holds a "trace".
// Once loaded, the page sets data-images-loaded and data-images-total on
// <body> (the <img> that decoded, and all of them).
#ifndef PARSIMONY_SCHEDULER_REPORT_COMMAND_H_
#define PARSIMONY_SCHEDULER_REPORT_COMMAND_H_

#include <cstdint>
#include <string>
#include <vector>

#include "engine/status.h"

namespace parsimony::scheduler {

struct BatchReportOptions {
  // The -o directory of a `parsimony batch` run: it holds journal.jsonl or
  // journal.shard-I-of-N.jsonl files (all are read) and a report (.json)
  // per input.
  std::string batch_dir;
  // Where the page is written (atomically); empty: batch_dir/index.html.
  // "-" writes it to standard output (relative links are then relative to
  // batch_dir).
  std::string output;
  // Longest side, in pixels, of the pictures embedded for inputs and raster
  // outputs; larger ones are scaled down. Range: [16, 4096].
  int max_image_px = 512;
  // SVG outputs up to this many bytes are embedded, larger ones linked.
  // Range: >= 0 (0: link every SVG).
  int64_t max_embedded_svg_bytes = 1 << 20;

  Status Check() const;
};

struct BatchReportSummary {
  int inputs = 0;      // distinct inputs the journals record
  int succeeded = 0;   // of them, last recorded as "ok"
  int failed = 0;      // last recorded as "failed"
  int cut = 0;         // of the succeeded, stopped early by --time-limit
  int not_run = 0;     // in batch-plan.json, in no journal yet
  double seconds = 0;  // the jobs' seconds, summed
  int journals = 0;    // journal files read
  std::string output;  // the page written
};

// Reads the batch in options.batch_dir and writes the page.
// Errors, each one line saying what to do:
//   kNotFound         batch_dir does not exist;
//   kInvalidArgument  invalid options; batch_dir is not a directory or holds
//                     neither a journal nor a batch-plan.json; the output
//                     cannot be written (CheckOutputPath's reasons, its
//                     directory missing included) or does not end in .html;
//   otherwise         a journal that cannot be read, WriteFileAtomically's.
// A report, input or output that cannot be read does not fail the page: its
// card says what is missing.
StatusOr<BatchReportSummary> WriteBatchReport(const BatchReportOptions& options);

// `parsimony report DIR [-o FILE.html] [--image-px N] [--quiet]`, `args`
// without "report". Exit codes as in scheduler/cli.h: 0 written, 1 DIR missing or the page
// could not be written, 2 a usage error (no DIR, a bad option, DIR not a
// batch directory).
int RunReportCommand(const std::vector<std::string>& args);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_REPORT_COMMAND_H_
