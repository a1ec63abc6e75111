#include "scheduler/batch.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <mutex>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include "io/file_util.h"
#include "io/image.h"
#include "io/json_report.h"

namespace parsimony::scheduler {
namespace fs = std::filesystem;
namespace {

// The whole plan of a batch, beside its journals (WritePlan, ReadPlan).
constexpr char kPlanName[] = "batch-plan.json";

bool HasExtension(const fs::path& p, const std::vector<std::string>& extensions) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return std::find(extensions.begin(), extensions.end(), ext) != extensions.end();
}

}  // namespace

Status BatchOptions::Check() const {
  if (inputs.empty() && manifest.empty()) {
    return InvalidArgument(
        "BatchOptions.inputs is empty: give image files or directories, or --manifest FILE");
  }
  if (jobs < 1) return InvalidArgument("BatchOptions.jobs = " + std::to_string(jobs) + " must be >= 1");
  if (threads < 1) {
    return InvalidArgument("BatchOptions.threads = " + std::to_string(threads) + " must be >= 1");
  }
  if (output_dir.empty()) {
    return InvalidArgument("BatchOptions.output_dir is empty: give -o DIR");
  }
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) {
    return InvalidArgument("shard " + std::to_string(shard_index) + "/" +
                           std::to_string(shard_count) +
                           " is invalid: need 0 <= I < N in --shard I/N");
  }
  return Status::Ok();
}

std::string InputKey(const std::string& path) {
  std::error_code ec;
  fs::path absolute = fs::absolute(path, ec);
  if (ec) absolute = path;
  fs::path canonical = fs::weakly_canonical(absolute, ec);
  // File names need not be UTF-8; JSON strings must be.
  return io::EscapeInvalidUtf8((ec ? absolute.lexically_normal() : canonical).string());
}

std::string JournalName(int shard_index, int shard_count) {
  return shard_count == 1 ? "journal.jsonl"
                          : "journal.shard-" + std::to_string(shard_index) + "-of-" +
                                std::to_string(shard_count) + ".jsonl";
}

namespace {

struct Found {
  std::string input, relative;
  nlohmann::json options = nlohmann::json::object();
};

Status ReadManifest(const std::string& path, std::vector<Found>* found) {
  std::ifstream in(path);
  if (!in) {
    return NotFound("cannot read manifest \"" + path + "\": " + std::strerror(errno));
  }
  const fs::path base = fs::path(path).parent_path();
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) {
      line.pop_back();
    }
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    line = line.substr(first);
    Found f;
    if (line[0] == '{') {
      nlohmann::json entry = nlohmann::json::parse(line, nullptr, false);
      const std::string where = "manifest \"" + path + "\" line " + std::to_string(number);
      if (entry.is_discarded() || !entry.is_object()) {
        return InvalidArgument(where + " is not a JSON object: write a path, or "
                               "{\"input\": \"a.png\", \"lambda\": 0.8}");
      }
      if (!entry.contains("input") || !entry["input"].is_string() ||
          entry["input"].get<std::string>().empty()) {
        return InvalidArgument(where + " has no \"input\": name the image as "
                               "{\"input\": \"a.png\", ...}");
      }
      f.input = entry["input"].get<std::string>();
      entry.erase("input");
      for (const auto& [name, value] : entry.items()) {
        if (!value.is_primitive() || value.is_null()) {
          return InvalidArgument(where + ": option \"" + name +
                                 "\" must be a number, a string or true/false");
        }
      }
      f.options = std::move(entry);
    } else {
      f.input = line;
    }
    if (fs::path(f.input).is_relative()) f.input = (base / f.input).lexically_normal().string();
    std::error_code ec;
    if (!fs::is_regular_file(f.input, ec)) {
      return NotFound("manifest \"" + path + "\" line " + std::to_string(number) + ": \"" +
                      f.input + "\" is not a file (relative paths are read from the "
                      "manifest's directory)");
    }
    f.relative = fs::path(f.input).filename().string();
    found->push_back(std::move(f));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<std::vector<BatchItem>> PlanAllShards(const BatchOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  std::vector<Found> found;
  const fs::path output_dir = fs::weakly_canonical(options.output_dir);
  for (const std::string& in : options.inputs) {
    std::error_code ec;
    const fs::file_status st = fs::status(in, ec);
    if (ec && ec != std::errc::no_such_file_or_directory) {
      return FailedPrecondition("cannot read batch input \"" + in + "\": " + ec.message());
    }
    if (ec || !fs::exists(st)) {
      return NotFound("batch input \"" + in + "\" does not exist");
    }
    if (fs::is_directory(st)) {
      std::vector<Found> here;
      for (auto it = fs::recursive_directory_iterator(in, ec);
           !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
        // Never read the batch's own outputs back as inputs.
        if (it->is_directory() && fs::weakly_canonical(it->path()) == output_dir) {
          it.disable_recursion_pending();
          continue;
        }
        if (it->is_regular_file() && HasExtension(it->path(), options.input_extensions)) {
          here.push_back({it->path().string(), fs::relative(it->path(), in).string()});
        }
      }
      if (ec) {
        return FailedPrecondition("cannot list batch input directory \"" + in +
                                  "\": " + ec.message());
      }
      std::sort(here.begin(), here.end(),
                [](const Found& a, const Found& b) { return a.input < b.input; });
      found.insert(found.end(), here.begin(), here.end());
    } else {
      found.push_back({in, fs::path(in).filename().string()});
    }
  }
  if (!options.manifest.empty()) PARSIMONY_RETURN_IF_ERROR(ReadManifest(options.manifest, &found));
  // Output stems: the relative path without its extension, or with it when
  // two inputs differ only by extension (scan.png and scan.jpg give
  // scan.png.svg and scan.jpg.svg), so that every input has its own output.
  std::vector<std::pair<Found, std::string>> unique;  // with its key
  std::map<std::string, size_t> by_key;
  for (Found& f : found) {
    std::string key = InputKey(f.input);
    auto [it, inserted] = by_key.emplace(key, unique.size());
    if (inserted) {
      unique.emplace_back(std::move(f), std::move(key));
    } else if (unique[it->second].first.options != f.options) {
      return InvalidArgument("batch input \"" + f.input + "\" is listed twice with different "
                             "options: keep one line per image in the manifest");
    }
  }
  std::map<std::string, int> stem_count;
  auto stem_of = [&](const std::string& relative, bool keep_extension) {
    fs::path rel(relative);
    if (!keep_extension) rel.replace_extension();
    return (fs::path(options.output_dir) / rel).string();
  };
  for (const auto& entry : unique) ++stem_count[stem_of(entry.first.relative, false)];
  std::vector<BatchItem> items;
  std::map<std::string, std::string> by_stem;
  for (auto& [f, key] : unique) {
    const bool clash = stem_count[stem_of(f.relative, false)] > 1;
    const std::string stem = stem_of(f.relative, clash);
    auto [it, inserted] = by_stem.emplace(stem, f.input);
    if (!inserted) {
      return InvalidArgument("batch inputs \"" + it->second + "\" and \"" + f.input +
                             "\" would both write " + stem + options.output_extension +
                             ": rename one or run them in separate batches");
    }
    // An output that is an input would destroy it (`batch check dir -o dir`).
    for (const std::string& ext : {options.output_extension, std::string(".json")}) {
      if (by_key.count(InputKey(stem + ext))) {
        return InvalidArgument("batch output " + stem + ext + " would overwrite input \"" +
                               f.input +
                               "\": choose an output directory (-o) apart from the inputs");
      }
    }
    BatchItem item;
    item.input = f.input;
    item.key = key;
    item.output_stem = stem;
    item.options = f.options;
    item.index = static_cast<int>(items.size());
    item.shard = item.index % options.shard_count;
    items.push_back(std::move(item));
  }
  return items;
}

StatusOr<std::vector<BatchItem>> PlanBatch(const BatchOptions& options) {
  StatusOr<std::vector<BatchItem>> all = PlanAllShards(options);
  if (!all.ok()) return all.status();
  std::vector<BatchItem> shard;
  for (BatchItem& item : *all) {
    if (item.shard == options.shard_index) shard.push_back(std::move(item));
  }
  return shard;
}

Status ShardFromSlurm(int* index, int* count) {
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* n = std::getenv("SLURM_ARRAY_TASK_COUNT");
  const char* lo = std::getenv("SLURM_ARRAY_TASK_MIN");
  if (!id || !n) {
    return InvalidArgument(
        "--shard auto needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT: "
        "run it inside 'sbatch --array', or give --shard I/N");
  }
  *index = std::atoi(id) - (lo ? std::atoi(lo) : 0);
  *count = std::atoi(n);
  if (*count < 1 || *index < 0 || *index >= *count) {
    return InvalidArgument("SLURM array task " + std::string(id) + " of " + n +
                           " gives no valid shard: use a contiguous --array=0-(N-1)");
  }
  return Status::Ok();
}

Status ParseShard(const std::string& text, int* index, int* count) {
  if (text == "auto") return ShardFromSlurm(index, count);
  const size_t slash = text.find('/');
  char* end1 = nullptr;
  char* end2 = nullptr;
  if (slash != std::string::npos) {
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    const long i = std::strtol(a.c_str(), &end1, 10);
    const long n = std::strtol(b.c_str(), &end2, 10);
    if (!a.empty() && !b.empty() && *end1 == '\0' && *end2 == '\0' && n >= 1 &&
        i >= 0 && i < n) {
      *index = static_cast<int>(i);
      *count = static_cast<int>(n);
      return Status::Ok();
    }
  }
  return InvalidArgument("option --shard expects I/N with 0 <= I < N (e.g. 0/4) or 'auto', got '" +
                         text + "'");
}

namespace {

// The key an entry is stored under: its "key", or for entries from before
// keys existed, its input's.
std::string KeyOf(const nlohmann::json& entry) {
  return entry.contains("key") && entry["key"].is_string()
             ? entry["key"].get<std::string>()
             : InputKey(entry["input"].get<std::string>());
}

}  // namespace

bool EntryOk(const nlohmann::json& entry) {
  return entry.contains("status") && entry["status"].is_string() &&
         entry["status"].get<std::string>() == "ok";
}

StatusOr<Journal> Journal::Open(const std::string& path) {
  Journal journal;
  journal.path_ = path;
  StatusOr<std::string> text = io::ReadFile(path);
  if (!text.ok()) return journal;  // a new batch (Append says why if it cannot write)
  size_t begin = 0;
  while (begin < text->size()) {
    size_t end = text->find('\n', begin);
    const bool last = end == std::string::npos;
    if (last) end = text->size();
    const std::string line = text->substr(begin, end - begin);
    begin = end + 1;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json entry = nlohmann::json::parse(line, nullptr, false);
    if (entry.is_discarded() || !entry.is_object() || !entry.contains("input") ||
        !entry["input"].is_string() || !entry.contains("status") ||
        !entry["status"].is_string()) {
      // A torn last line is what a crash mid-append leaves, and its job
      // reruns; any other is damage worth counting.
      if (!last) ++journal.unreadable_lines_;
      continue;
    }
    // The key first: in `a[k] = std::move(e)` C++17 moves e before a[k].
    const std::string key = KeyOf(entry);
    journal.entries_[key] = std::move(entry);
  }
  return journal;
}

const nlohmann::json* Journal::Find(const std::string& key) const {
  auto it = entries_.find(key);
  return it == entries_.end() ? nullptr : &it->second;
}

Status Journal::Append(const nlohmann::json& entry) {
  const std::string line = io::JsonLine(entry) + "\n";
  const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  if (fd < 0) {
    return FailedPrecondition("cannot open batch journal \"" + path_ +
                              "\": " + std::strerror(errno));
  }
  // If an earlier run died mid-line, start on a fresh line so that this
  // entry stays readable.
  const off_t size = ::lseek(fd, 0, SEEK_END);
  std::string data = line;
  if (size > 0) {
    char last = '\n';
    if (::pread(fd, &last, 1, size - 1) == 1 && last != '\n') data = "\n" + line;
  }
  const char* p = data.data();
  size_t left = data.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string reason = std::strerror(errno);
      ::close(fd);
      return FailedPrecondition("cannot write batch journal \"" + path_ +
                                "\": " + reason);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  entries_[KeyOf(entry)] = entry;
  return Status::Ok();
}

namespace {

// Holds a shard's journal against a second batch for as long as it lives.
// flock, not a pid file: the kernel drops it when the holder dies, however
// it dies, so a SIGKILLed batch never blocks its own resume.
class JournalLock {
 public:
  ~JournalLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Acquire(const std::string& journal) {
    const std::string path = journal + ".lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd_ < 0) {
      return FailedPrecondition("cannot create lock file \"" + path + "\": " +
                                std::strerror(errno));
    }
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err != EWOULDBLOCK) {
        return FailedPrecondition("cannot lock \"" + path + "\": " + std::strerror(err));
      }
      char buf[32] = {0};
      const ssize_t n = ::pread(fd_, buf, sizeof(buf) - 1, 0);
      std::string pid = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      return FailedPrecondition(
          "another batch (pid " + (pid.empty() ? std::string("unknown") : pid) +
          ") is running on " + journal +
          ": wait for it to finish or stop it, or give another -o directory");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
      // The lock holds without the pid; only the message of a refused
      // second batch loses it.
    }
    return Status::Ok();
  }

 private:
  int fd_ = -1;
};

// Removes the temporaries in `dir` of the files named in `bases` for which
// `stale` holds.
int RemoveTemporariesOf(const fs::path& dir, const std::set<std::string>& bases,
                        const std::function<bool(const fs::path&)>& stale) {
  int removed = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir.empty() ? fs::path(".") : dir, ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t tmp = name.rfind(".tmp.");
    if (tmp == std::string::npos) continue;
    const std::string base = name.substr(0, tmp);
    if (bases.count(base) && io::IsTemporaryOf(name, base) && stale(it->path())) {
      std::error_code rm;
      if (fs::remove(it->path(), rm)) ++removed;
    }
  }
  return removed;
}

// Removes the temporaries a killed run of this shard left beside its
// outputs. Only this shard's own outputs: other shards of an array job may
// be writing theirs into the same directory right now. The plan, which
// every shard writes, is another matter: its temporaries are known stale
// when this run is the directory's only batch (one shard, holding the
// lock), else only once older than any write of the plan takes.
int RemoveStaleTemporaries(const std::vector<BatchItem>& items, const BatchOptions& options) {
  std::map<fs::path, std::set<std::string>> bases;
  for (const BatchItem& item : items) {
    const fs::path stem(item.output_stem);
    bases[stem.parent_path()].insert(stem.filename().string() + options.output_extension);
    bases[stem.parent_path()].insert(stem.filename().string() + ".json");
  }
  const auto always = [](const fs::path&) { return true; };
  int removed = 0;
  for (const auto& [dir, names] : bases) removed += RemoveTemporariesOf(dir, names, always);
  const bool sole_writer = options.shard_count == 1;
  removed += RemoveTemporariesOf(
      options.output_dir, {kPlanName}, [&](const fs::path& p) {
        if (sole_writer) return true;
        std::error_code ec;
        const auto written = fs::last_write_time(p, ec);
        return !ec && fs::file_time_type::clock::now() - written > std::chrono::minutes(1);
      });
  return removed;
}

// Pixels of an image from its header (0 when unknown), for longest-first.
int64_t PixelCount(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> head(1 << 16);
  in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  const io::internal::ImageHeader h =
      io::internal::ReadImageHeader(head.data(), static_cast<size_t>(in.gcount()));
  return h.width && h.height ? *h.width * *h.height : 0;
}

// The whole plan, for `parsimony merge` to tell missing inputs from done
// ones. Every shard writes the same file (same inputs, same order).
Status WritePlan(const BatchOptions& options, const std::vector<BatchItem>& all) {
  nlohmann::json inputs = nlohmann::json::array();
  for (const BatchItem& item : all) {
    inputs.push_back({{"input", item.input},
                      {"key", item.key},
                      {"output", item.output_stem + options.output_extension},
                      {"shard", item.shard}});
  }
  const nlohmann::json plan = {{"command", options.command},
                               {"shard_count", options.shard_count},
                               {"options", options.options_fingerprint},
                               {"inputs", inputs}};
  return io::WriteFileAtomically((fs::path(options.output_dir) / kPlanName).string(),
                                 io::JsonLine(plan) + "\n");
}

std::string ItemFingerprint(const BatchOptions& options, const BatchItem& item) {
  return item.options.empty() ? options.options_fingerprint
                              : options.options_fingerprint + "+" + io::JsonLine(item.options);
}

}  // namespace

StatusOr<BatchSummary> RunBatch(const BatchOptions& options, const BatchJob& job,
                                const std::function<void(const BatchEvent&)>& on_event) {
  StatusOr<std::vector<BatchItem>> all = PlanAllShards(options);
  if (!all.ok()) return all.status();
  return RunBatch(options, *all, job, on_event);
}

StatusOr<BatchSummary> RunBatch(const BatchOptions& options,
                                const std::vector<BatchItem>& all_shards, const BatchJob& job,
                                const std::function<void(const BatchEvent&)>& on_event) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  std::vector<BatchItem> plan;
  for (const BatchItem& item : all_shards) {
    if (item.shard == options.shard_index) plan.push_back(item);
  }
  std::error_code ec;
  fs::create_directories(options.output_dir, ec);
  if (ec) {
    return FailedPrecondition("cannot create output directory \"" +
                              options.output_dir + "\": " + ec.message());
  }
  const std::string journal_path =
      (fs::path(options.output_dir) / JournalName(options.shard_index, options.shard_count))
          .string();
  JournalLock lock;
  PARSIMONY_RETURN_IF_ERROR(lock.Acquire(journal_path));
  StatusOr<Journal> journal = Journal::Open(journal_path);
  if (!journal.ok()) return journal.status();
  PARSIMONY_RETURN_IF_ERROR(WritePlan(options, all_shards));

  BatchSummary summary;
  summary.planned = static_cast<int>(plan.size());
  summary.total_inputs = static_cast<int>(all_shards.size());
  summary.journal_path = journal->path();
  summary.stale_temporaries = RemoveStaleTemporaries(plan, options);
  std::vector<const BatchItem*> todo;
  for (const BatchItem& item : plan) {
    if (const nlohmann::json* done = journal->Find(item.key)) {
      const bool ok = EntryOk(*done);
      // Entries from before fingerprints existed count as made with these
      // options: there is no telling, and redoing a finished archive would
      // be the worse surprise.
      const bool same_options = !done->contains("options") ||
                                (*done)["options"] == ItemFingerprint(options, item);
      if (!same_options) {
        ++summary.changed;
      } else if (ok || !options.retry_failed) {
        ++summary.skipped;
        if (!ok) ++summary.failed_earlier;
        continue;
      }
    }
    todo.push_back(&item);
  }
  std::vector<std::pair<int64_t, int64_t>> size(plan.size());  // pixels, bytes
  for (const BatchItem* item : todo) {
    std::error_code size_ec;
    const auto bytes = fs::file_size(item->input, size_ec);
    size[static_cast<size_t>(item - plan.data())] = {
        PixelCount(item->input), size_ec ? 0 : static_cast<int64_t>(bytes)};
  }
  std::stable_sort(todo.begin(), todo.end(), [&](const BatchItem* a, const BatchItem* b) {
    return size[static_cast<size_t>(a - plan.data())] > size[static_cast<size_t>(b - plan.data())];
  });

  const auto t0 = std::chrono::steady_clock::now();
  std::mutex mutex;
  size_t next = 0;
  int running = 0;
  Status fatal;
  BatchEvent progress;
  progress.to_run = static_cast<int>(todo.size());
  auto emit = [&](BatchEvent::Kind kind, const BatchItem* item, const nlohmann::json* entry) {
    if (!on_event) return;
    BatchEvent e = progress;
    e.kind = kind;
    e.item = item;
    e.entry = entry;
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    on_event(e);
  };
  emit(BatchEvent::Kind::kStart, nullptr, nullptr);
  auto worker = [&]() {
    for (;;) {
      const BatchItem* item = nullptr;
      int threads = 1;
      {
        std::lock_guard<std::mutex> hold(mutex);
        if (!fatal.ok() || next >= todo.size()) return;
        item = todo[next++];
        ++running;
        // Threads go to whatever runs: one per image while many wait, all
        // of them to the last images (their replicas or tiles).
        const int sharing = std::min<int>(
            options.jobs, running + static_cast<int>(todo.size() - next));
        threads = std::max(1, options.threads / std::max(1, sharing));
        emit(BatchEvent::Kind::kJobStart, item, nullptr);
      }
      nlohmann::json entry = nlohmann::json::object();
      Status status;
      std::error_code dir_ec;
      fs::create_directories(fs::path(item->output_stem).parent_path(), dir_ec);
      if (dir_ec) {
        status = FailedPrecondition("cannot create \"" +
                                    fs::path(item->output_stem).parent_path().string() +
                                    "\": " + dir_ec.message());
      } else {
        status = job(*item, threads, &entry);
      }
      entry["input"] = item->input;
      entry["key"] = item->key;
      entry["status"] = status.ok() ? "ok" : "failed";
      entry["options"] = ItemFingerprint(options, *item);
      if (!status.ok()) entry["message"] = status.message();
      std::lock_guard<std::mutex> hold(mutex);
      --running;
      const Status appended = journal->Append(entry);
      if (!appended.ok()) {
        if (fatal.ok()) fatal = appended;
        return;
      }
      status.ok() ? ++summary.succeeded : ++summary.failed;
      ++progress.done;
      if (!status.ok()) ++progress.failed;
      emit(BatchEvent::Kind::kJobDone, item, &entry);
    }
  };
  const int workers = std::min<int>(options.jobs, static_cast<int>(todo.size()));
  if (workers <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(worker);
    for (std::thread& t : pool) t.join();
  }
  PARSIMONY_RETURN_IF_ERROR(fatal);
  return summary;
}

StatusOr<BatchPlan> ReadPlan(const std::string& dir) {
  const std::string path = (fs::path(dir) / kPlanName).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    if (!fs::is_directory(dir, ec)) return NotFound("\"" + dir + "\" is not a directory");
    return NotFound("\"" + dir + "\" has no batch-plan.json: give the -o directory of a "
                    "batch (the plan is written when a batch or shard starts)");
  }
  StatusOr<nlohmann::json> file = io::ReadJson(path);
  if (!file.ok() || !file->is_object() || !file->contains("inputs") ||
      !(*file)["inputs"].is_array()) {
    return DataLoss(path + " is damaged: rerun one shard of the batch to rewrite it");
  }
  BatchPlan plan;
  plan.command = file->value("command", "");
  plan.shard_count = file->value("shard_count", 1);
  for (const nlohmann::json& p : (*file)["inputs"]) {
    if (!p.is_object()) continue;
    BatchItem item;
    item.input = p.value("input", "");
    item.key = p.value("key", "");
    item.shard = p.value("shard", 0);
    plan.items.push_back(item);
  }
  return plan;
}

StatusOr<MergeSummary> MergeShards(const std::string& dir) {
  StatusOr<BatchPlan> plan = ReadPlan(dir);
  if (!plan.ok()) return plan.status();
  MergeSummary summary;
  summary.command = plan->command;
  summary.shard_count = plan->shard_count;
  summary.items = std::move(plan->items);
  summary.planned = static_cast<int>(summary.items.size());

  // Latest entry per key in each shard's journal.
  std::vector<Journal> journals;
  for (int shard = 0; shard < summary.shard_count; ++shard) {
    const std::string path = (fs::path(dir) / JournalName(shard, summary.shard_count)).string();
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      summary.absent_journals.push_back(shard);
      continue;
    }
    StatusOr<Journal> journal = Journal::Open(path);
    if (!journal.ok()) return journal.status();
    journals.push_back(std::move(*journal));
  }
  const std::string merged_path = (fs::path(dir) / "journal.jsonl").string();
  std::string merged;
  for (const BatchItem& item : summary.items) {
    int ok = 0;
    const nlohmann::json* latest = nullptr;
    for (const Journal& journal : journals) {
      const nlohmann::json* e = journal.Find(item.key);
      if (!e) continue;
      const bool is_ok = EntryOk(*e);
      ok += is_ok;
      if (!latest || is_ok) latest = e;
    }
    if (!latest) {
      summary.missing.push_back(item.input);
      continue;
    }
    merged += io::JsonLine(*latest) + "\n";
    if (ok > 0) {
      ++summary.done;
      if (ok > 1) ++summary.duplicated;
    } else {
      ++summary.failed;
      summary.failures.emplace_back(item.input, latest->value("message", ""));
    }
  }
  // One unsharded journal is its own union.
  if (summary.shard_count > 1) {
    PARSIMONY_RETURN_IF_ERROR(io::WriteFileAtomically(merged_path, merged));
    summary.merged_journal = merged_path;
  }
  return summary;
}

}  // namespace parsimony::scheduler
