// Batches: many inputs, one command, a journal that makes them resumable,
// and shards that split them over a cluster's array job.
//
// Crash safety: every output is written atomically, and a job's journal line
// is appended (and fsync'ed) only after its outputs are in place. A batch
// killed at any instant therefore loses nothing that its journal records,
// and a rerun with the same arguments skips every recorded input and redoes
// at most the one that was running.
#ifndef PARSIMONY_SCHEDULER_BATCH_H_
#define PARSIMONY_SCHEDULER_BATCH_H_

#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/status.h"

namespace parsimony::scheduler {

// The image files a directory contributes by default.
inline std::vector<std::string> ImageExtensions() {
  return {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pbm",
          ".pgm", ".ppm", ".pnm", ".pam", ".jp2", ".ras", ".hdr", ".pfm"};
}

struct BatchOptions {
  // Image files and directories; a directory contributes its image files
  // (by extension, recursively, in sorted order).
  std::vector<std::string> inputs;
  // Where outputs, reports and the journal go; created if missing.
  std::string output_dir;
  // Extension of the main output of the command, with the dot.
  std::string output_extension;
  // Files a directory contributes, by lower-case extension with the dot.
  std::vector<std::string> input_extensions = ImageExtensions();
  // This process handles the inputs whose index i (in sorted order) has
  // i % shard_count == shard_index. 0 <= shard_index < shard_count.
  int shard_index = 0;
  int shard_count = 1;
  // Rerun inputs the journal records as failed (they are skipped otherwise).
  bool retry_failed = false;

  Status Check() const;
};

// One input and where its outputs go.
struct BatchItem {
  std::string input;
  // Output path without extension: output_dir / relative name.
  std::string output_stem;
};

// Expands directories, sorts, removes duplicates and maps each input to its
// output stem: a file given by name keeps its base name; a file found in a
// directory keeps its path relative to that directory; inputs that differ
// only by extension keep it (a.png -> a.png.svg, a.jpg -> a.jpg.svg). Two
// inputs that would still write the same output (same name in two
// directories given by file name) are an error that names both.
StatusOr<std::vector<BatchItem>> PlanBatch(const BatchOptions& options);

// Reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT
// (for `--shard auto`). Error when they are not set.
Status ShardFromSlurm(int* index, int* count);
// Parses "I/N" (0-based I) or "auto".
Status ParseShard(const std::string& text, int* index, int* count);

// An append-only JSON-lines file: one object per finished job, with at least
// "input" and "status" ("ok" or "failed"). A torn last line (a crash in the
// middle of a write) is ignored on reading.
class Journal {
 public:
  static StatusOr<Journal> Open(const std::string& path);
  // Latest entry for `input`, or nullptr.
  const nlohmann::json* Find(const std::string& input) const;
  // Appends and fsyncs one entry.
  Status Append(const nlohmann::json& entry);
  const std::string& path() const { return path_; }
  size_t size() const { return entries_.size(); }

 private:
  std::string path_;
  std::map<std::string, nlohmann::json> entries_;
};

struct BatchSummary {
  int planned = 0;     // inputs in this shard
  int skipped = 0;     // already in the journal
  int succeeded = 0;   // run now, OK
  int failed = 0;      // run now, failed (recorded, the batch went on)
  std::string journal_path;
};

// Runs `job(item, &entry)` for every item of this shard not yet journaled.
// `job` returns the job's Status and may add fields to `entry` (outputs,
// timings); RunBatch adds "input", "status", "message". `on_item(i, n, item)`
// is called before each job (progress). Errors only for the batch itself
// (bad options, an unwritable output directory or journal); a failing job is
// recorded and the batch goes on.
StatusOr<BatchSummary> RunBatch(
    const BatchOptions& options,
    const std::function<Status(const BatchItem&, nlohmann::json*)>& job,
    const std::function<void(int, int, const BatchItem&)>& on_item = {});

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_BATCH_H_
