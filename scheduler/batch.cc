#include "scheduler/batch.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <unistd.h>

namespace parsimony::scheduler {
namespace fs = std::filesystem;
namespace {

bool HasExtension(const fs::path& p, const std::vector<std::string>& extensions) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return std::find(extensions.begin(), extensions.end(), ext) != extensions.end();
}

}  // namespace

Status BatchOptions::Check() const {
  if (inputs.empty()) {
    return InvalidArgument("BatchOptions.inputs is empty: give image files or directories");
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

StatusOr<std::vector<BatchItem>> PlanBatch(const BatchOptions& options) {
  PARSIMONY_RETURN_IF_ERROR(options.Check());
  std::vector<std::pair<std::string, std::string>> found;  // input, relative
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
      std::vector<std::pair<std::string, std::string>> here;
      for (auto it = fs::recursive_directory_iterator(in, ec);
           !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
        // Never read the batch's own outputs back as inputs.
        if (it->is_directory() && fs::weakly_canonical(it->path()) == output_dir) {
          it.disable_recursion_pending();
          continue;
        }
        if (it->is_regular_file() && HasExtension(it->path(), options.input_extensions)) {
          here.emplace_back(it->path().string(),
                            fs::relative(it->path(), in).string());
        }
      }
      if (ec) {
        return FailedPrecondition("cannot list batch input directory \"" + in +
                                  "\": " + ec.message());
      }
      std::sort(here.begin(), here.end());
      found.insert(found.end(), here.begin(), here.end());
    } else {
      found.emplace_back(in, fs::path(in).filename().string());
    }
  }
  // Output stems: the relative path without its extension, or with it when
  // two inputs differ only by extension (scan.png and scan.jpg give
  // scan.png.svg and scan.jpg.svg), so that every input has its own output.
  std::vector<std::pair<std::string, std::string>> unique;  // input, relative
  std::set<std::string> seen;
  for (const auto& [input, relative] : found) {
    const std::string canonical = fs::weakly_canonical(input).string();
    if (seen.insert(canonical).second) unique.emplace_back(input, relative);
  }
  std::map<std::string, int> stem_count;
  auto stem_of = [&](const std::string& relative, bool keep_extension) {
    fs::path rel(relative);
    if (!keep_extension) rel.replace_extension();
    return (fs::path(options.output_dir) / rel).string();
  };
  for (const auto& entry : unique) ++stem_count[stem_of(entry.second, false)];
  std::vector<BatchItem> items;
  std::map<std::string, std::string> by_stem;
  for (const auto& [input, relative] : unique) {
    const bool clash = stem_count[stem_of(relative, false)] > 1;
    const std::string stem = stem_of(relative, clash);
    auto [it, inserted] = by_stem.emplace(stem, input);
    if (!inserted) {
      return InvalidArgument("batch inputs \"" + it->second + "\" and \"" + input +
                             "\" would both write " + stem + options.output_extension +
                             ": rename one or run them in separate batches");
    }
    // An output that is an input would destroy it (`batch check dir -o dir`).
    for (const std::string& ext : {options.output_extension, std::string(".json")}) {
      if (seen.count(fs::weakly_canonical(stem + ext).string())) {
        return InvalidArgument("batch output " + stem + ext + " would overwrite input \"" + input +
                               "\": choose an output directory (-o) apart from the inputs");
      }
    }
    items.push_back({input, stem});
  }
  std::vector<BatchItem> shard;
  for (size_t i = 0; i < items.size(); ++i) {
    if (static_cast<int>(i % options.shard_count) == options.shard_index) {
      shard.push_back(items[i]);
    }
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

StatusOr<Journal> Journal::Open(const std::string& path) {
  Journal journal;
  journal.path_ = path;
  std::ifstream in(path);
  if (!in) return journal;  // a new batch
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    // A line cut short by a crash does not parse; its job reruns.
    nlohmann::json entry = nlohmann::json::parse(line, nullptr, false);
    if (entry.is_discarded() || !entry.is_object() || !entry.contains("input") ||
        !entry["input"].is_string()) {
      continue;
    }
    // The key first: in `a[k] = std::move(e)` C++17 moves e before a[k].
    const std::string key = entry["input"].get<std::string>();
    journal.entries_[key] = std::move(entry);
  }
  return journal;
}

const nlohmann::json* Journal::Find(const std::string& input) const {
  auto it = entries_.find(input);
  return it == entries_.end() ? nullptr : &it->second;
}

Status Journal::Append(const nlohmann::json& entry) {
  const std::string line = entry.dump() + "\n";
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
  entries_[entry["input"].get<std::string>()] = entry;
  return Status::Ok();
}

StatusOr<BatchSummary> RunBatch(
    const BatchOptions& options,
    const std::function<Status(const BatchItem&, nlohmann::json*)>& job,
    const std::function<void(int, int, const BatchItem&)>& on_item) {
  StatusOr<std::vector<BatchItem>> plan = PlanBatch(options);
  if (!plan.ok()) return plan.status();
  std::error_code ec;
  fs::create_directories(options.output_dir, ec);
  if (ec) {
    return FailedPrecondition("cannot create output directory \"" +
                              options.output_dir + "\": " + ec.message());
  }
  const std::string journal_name =
      options.shard_count == 1
          ? "journal.jsonl"
          : "journal.shard-" + std::to_string(options.shard_index) + "-of-" +
                std::to_string(options.shard_count) + ".jsonl";
  StatusOr<Journal> journal =
      Journal::Open((fs::path(options.output_dir) / journal_name).string());
  if (!journal.ok()) return journal.status();

  BatchSummary summary;
  summary.planned = static_cast<int>(plan->size());
  summary.journal_path = journal->path();
  for (size_t i = 0; i < plan->size(); ++i) {
    const BatchItem& item = (*plan)[i];
    if (const nlohmann::json* done = journal->Find(item.input)) {
      const bool failed =
          !(done->contains("status") && (*done)["status"].is_string() &&
            (*done)["status"].get<std::string>() == "ok");
      if (!failed || !options.retry_failed) {
        ++summary.skipped;
        continue;
      }
    }
    if (on_item) on_item(static_cast<int>(i), summary.planned, item);
    fs::create_directories(fs::path(item.output_stem).parent_path(), ec);
    nlohmann::json entry = nlohmann::json::object();
    Status status;
    if (ec) {
      status = FailedPrecondition("cannot create \"" +
                                  fs::path(item.output_stem).parent_path().string() +
                                  "\": " + ec.message());
    } else {
      status = job(item, &entry);
    }
    entry["input"] = item.input;
    entry["status"] = status.ok() ? "ok" : "failed";
    if (!status.ok()) entry["message"] = status.message();
    PARSIMONY_RETURN_IF_ERROR(journal->Append(entry));
    status.ok() ? ++summary.succeeded : ++summary.failed;
  }
  return summary;
}

}  // namespace parsimony::scheduler
