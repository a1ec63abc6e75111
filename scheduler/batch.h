// Batches: many inputs, one command, a journal that makes them resumable,
// and shards that split them over a cluster's array job.
//
// Crash safety: every output is written atomically, and a job's journal line
// is appended (and fsync'ed) only after its outputs are in place. A batch
// killed at any instant therefore loses nothing that its journal records,
// and a rerun with the same arguments skips every recorded input, redoes
// at most the ones that were running and removes the temporaries they left.
// A lock file beside the journal (flock, so a dead holder keeps nothing)
// keeps a second batch off the same journal.
#ifndef PARSIMONY_SCHEDULER_BATCH_H_
#define PARSIMONY_SCHEDULER_BATCH_H_

#include <cstdint>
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
  // A file listing inputs instead of (or besides) `inputs`: one path per
  // line, or JSON lines {"input": "a.png", "lambda": 0.8} whose other keys
  // are that image's options (BatchItem::options). Relative paths are taken
  // from the manifest's directory, so a manifest travels with its images.
  std::string manifest;
  // Images run at once (>= 1) and threads shared among them (>= 1).
  int jobs = 1;
  int threads = 1;
  // The command's name, for the plan file merge reads.
  std::string command;
  // What the batch's options were (a hash of them): a journal entry made
  // with other options is not "done" for this batch; its input runs again.
  std::string options_fingerprint;

  Status Check() const;
};

// One input and where its outputs go.
struct BatchItem {
  std::string input;  // as the user gave it
  // The journal's key: the absolute path with ".", ".." and links resolved,
  // so that in/a.png, ./in/a.png and /abs/in/a.png are one input.
  std::string key;
  // Output path without extension: output_dir / relative name.
  std::string output_stem;
  // Per-image options from a manifest (an object; empty for others).
  nlohmann::json options = nlohmann::json::object();
  // Index among all inputs, in sorted order, and the shard that runs it.
  int index = 0;
  int shard = 0;
};

// Expands directories, sorts, removes duplicates and maps each input to its
// output stem: a file given by name keeps its base name; a file found in a
// directory keeps its path relative to that directory; inputs that differ
// only by extension keep it (a.png -> a.png.svg, a.jpg -> a.jpg.svg). Two
// inputs that would still write the same output (same name in two
// directories given by file name) are an error that names both.
StatusOr<std::vector<BatchItem>> PlanBatch(const BatchOptions& options);
// Every input of every shard (BatchItem::shard says whose).
StatusOr<std::vector<BatchItem>> PlanAllShards(const BatchOptions& options);

// The name of a shard's journal in the output directory:
// journal.jsonl, or journal.shard-I-of-N.jsonl.
std::string JournalName(int shard_index, int shard_count);
// The canonical key of an input path (BatchItem::key).
std::string InputKey(const std::string& path);

// Reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT
// (for `--shard auto`). Error when they are not set.
Status ShardFromSlurm(int* index, int* count);
// Parses "I/N" (0-based I) or "auto".
Status ParseShard(const std::string& text, int* index, int* count);

// Whether a journal entry records a job that succeeded ("status": "ok").
bool EntryOk(const nlohmann::json& entry);

// An append-only JSON-lines file: one object per finished job, with at least
// "input" and "status" ("ok" or "failed"). A torn last line (a crash in the
// middle of a write) is ignored on reading; other lines that do not parse
// are skipped and counted (unreadable_lines).
class Journal {
 public:
  static StatusOr<Journal> Open(const std::string& path);
  // Latest entry for the input with this key (InputKey), or nullptr.
  // Entries written before keys existed are found by their input's key.
  const nlohmann::json* Find(const std::string& key) const;
  const std::map<std::string, nlohmann::json>& entries() const { return entries_; }
  // Appends and fsyncs one entry.
  Status Append(const nlohmann::json& entry);
  const std::string& path() const { return path_; }
  size_t size() const { return entries_.size(); }
  int unreadable_lines() const { return unreadable_lines_; }

 private:
  std::string path_;
  std::map<std::string, nlohmann::json> entries_;
  int unreadable_lines_ = 0;
};

struct BatchSummary {
  int planned = 0;         // inputs in this shard
  int total_inputs = 0;    // inputs over all shards
  int skipped = 0;         // already in the journal (ok or failed)
  int failed_earlier = 0;  // of those, recorded as failed and not retried
  int changed = 0;         // journaled with other options, so run again
  int succeeded = 0;       // run now, OK
  int failed = 0;          // run now, failed (recorded, the batch went on)
  int stale_temporaries = 0;  // left by a killed run, removed
  std::string journal_path;
};

// What RunBatch tells its caller as jobs start and end (from the job's
// thread, one event at a time).
struct BatchEvent {
  enum class Kind { kStart, kJobStart, kJobDone };
  Kind kind = Kind::kStart;
  const BatchItem* item = nullptr;        // kJobStart, kJobDone
  const nlohmann::json* entry = nullptr;  // kJobDone: the journal entry
  int to_run = 0;    // jobs this run starts in all
  int done = 0;      // of those, finished (ok or failed)
  int failed = 0;    // of those, failed
  double seconds = 0;  // since the batch started
};

// Runs `job(item, threads, &entry)` for every item of this shard not yet
// journaled (with these options), up to options.jobs at once, the largest
// images (by pixel count from the file header) first so that the tail is
// short; `threads` is the job's share of options.threads. `job` returns the
// job's Status and may add fields to `entry` (outputs, timings); RunBatch
// adds "input", "key", "status", "message", "options". Errors only for the
// batch itself (bad options, an unwritable output directory or journal, a
// journal another live batch holds); a failing job is recorded and the
// batch goes on.
using BatchJob = std::function<Status(const BatchItem&, int threads, nlohmann::json*)>;
StatusOr<BatchSummary> RunBatch(const BatchOptions& options, const BatchJob& job,
                                const std::function<void(const BatchEvent&)>& on_event = {});
// The same on the plan PlanAllShards(options) gave, for callers that looked
// at it first (a directory walk of an archive is not free).
StatusOr<BatchSummary> RunBatch(const BatchOptions& options,
                                const std::vector<BatchItem>& all_shards, const BatchJob& job,
                                const std::function<void(const BatchEvent&)>& on_event = {});

// The plan every shard writes when it starts (DIR/batch-plan.json): all
// inputs of all shards, for telling missing inputs from done ones.
struct BatchPlan {
  std::string command;
  int shard_count = 1;
  std::vector<BatchItem> items;  // input, key and shard set
};
// Errors: kNotFound (no directory, or no plan in it; the message says what
// to give), kDataLoss (a damaged plan).
StatusOr<BatchPlan> ReadPlan(const std::string& dir);

// What `parsimony merge DIR` finds: the shards' journals joined against the
// plan the batch wrote (batch-plan.json).
struct MergeSummary {
  std::string command;
  int shard_count = 1;
  int planned = 0;
  int done = 0;        // an "ok" entry in some journal
  int failed = 0;      // entries, none "ok"
  int duplicated = 0;  // done in more than one shard's journal
  std::vector<BatchItem> items;                 // the plan
  std::vector<std::string> missing;             // inputs no journal has
  std::vector<std::pair<std::string, std::string>> failures;  // input, message
  std::vector<int> absent_journals;             // shards that never wrote one
  std::string merged_journal;                   // where the union went
};

// Joins every shard journal in `dir` into dir/journal.jsonl (the latest
// entry per input; an unsharded batch on the same inputs then resumes from
// it) and counts against the plan. Errors when `dir` holds no plan.
StatusOr<MergeSummary> MergeShards(const std::string& dir);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_BATCH_H_
