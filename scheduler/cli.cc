#include "scheduler/cli.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>

#include "engine/rng.h"
#include "io/file_util.h"
#include "io/json_report.h"
#include "scheduler/batch.h"
#include "scheduler/command.h"
#include "scheduler/flags.h"
#include "scheduler/parallel.h"
#include "scheduler/progress.h"
#include "scheduler/report_command.h"

#ifndef PARSIMONY_VERSION
#define PARSIMONY_VERSION "unknown"
#endif

namespace parsimony::scheduler {
namespace {

namespace fs = std::filesystem;

// Options every job command shares, single or in a batch.
struct CommonOptions {
  std::string output;
  std::string report;
  bool quiet = false;
  int threads = -1;
  int64_t seed = 1;
  int64_t max_pixels = io::ImageLoadOptions().max_pixels;
  bool accept_damaged = false;
  double time_limit = -1;

  void Register(FlagParser& flags, bool batch) {
    if (batch) {
      flags.AddString("output", &output, "output directory (created if missing)", 'o');
    } else {
      flags.AddString("output", &output, "output file; - for standard output", 'o');
      flags.AddString("report", &report,
                      "write a JSON report (result, options used, timings) here");
    }
    flags.AddBool("quiet", &quiet, "no progress line on stderr");
    flags.AddInt("threads", &threads, "threads to use",
                 Bounds::Closed(1, 1024).Or(-1, "all cores"));
    flags.AddInt("seed", &seed, "random seed; the same seed gives the same result",
                 Bounds::Closed(0, 9007199254740992.0));
    flags.AddInt("max-pixels", &max_pixels, "refuse images with more pixels than this",
                 Bounds::Closed(1, 1073741824), "ImageLoadOptions.max_pixels");
    flags.AddBool("accept-damaged", &accept_damaged,
                  "use what decodes of a truncated or corrupt JPEG (with a warning) instead of "
                  "refusing it");
    flags.MapField("ImageLoadOptions.accept_damaged", "accept-damaged");
    flags.AddDouble("time-limit", &time_limit,
                    "seconds an image may take: its run stops there and the best result so far "
                    "is written (the report says \"cut\")",
                    Bounds::Open(0, 1e9).Or(-1, "none"));
  }
};

// A well-mixed 64-bit hash of `text` (FNV-1a, then SplitMix64).
uint64_t HashOf(const std::string& text) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) h = (h ^ c) * 0x100000001b3ULL;
  return SplitMix64(h);
}

uint64_t ImageIdOf(const std::string& name) { return HashOf(name); }

// One line whatever the message holds.
void PrintError(const std::string& message) {
  std::string line = message;
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  std::fprintf(stderr, "parsimony: error: %s\n", line.c_str());
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string FormatName(const std::string& extension) {
  if (extension == ".svg") return "SVG";
  if (extension == ".png") return "PNG";
  if (extension == ".json") return "JSON";
  if (extension == ".dpp") return "a .dpp point file";
  return extension;
}

// Whether `path` is where standard output goes (then the brief result line,
// which goes to stdout, would corrupt the output).
bool IsStandardOutput(const std::string& path) {
  if (path == "-" || path == "/dev/stdout") return true;
  struct stat a, b;
  return ::stat(path.c_str(), &a) == 0 && ::fstat(STDOUT_FILENO, &b) == 0 &&
         a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

// Every path of a single run checked before any work, outputs in the order
// given (so -o's problem is the one shown when both -o and --report have
// one): each output writable, with the extension of what it will hold,
// never an input and never another output. A character device (/dev/null)
// may take several outputs; a file may not.
Status CheckPaths(const CommandInfo& info, const Command& command, const std::string& input,
                  const CommonOptions& common) {
  std::vector<NamedPath> inputs = {{"INPUT", input, ""}};
  for (const NamedPath& p : command.ExtraInputs()) {
    if (!p.path.empty()) inputs.push_back(p);
  }
  std::vector<NamedPath> outputs;
  if (!common.output.empty()) outputs.push_back({"-o", common.output, info.output_extension});
  if (!common.report.empty()) outputs.push_back({"--report", common.report, ".json"});
  for (const NamedPath& p : command.ExtraOutputs()) {
    if (!p.path.empty()) outputs.push_back(p);
  }
  std::vector<io::OutputTarget> targets;
  // Only a character device other than standard output (/dev/null) may take
  // several outputs: on a file, a FIFO or stdout they would run together.
  auto shareable = [](const std::string& path) {
    struct stat st;
    return path != "-" && path != "/dev/stdout" && ::stat(path.c_str(), &st) == 0 &&
           S_ISCHR(st.st_mode);
  };
  for (const NamedPath& out : outputs) {
    StatusOr<io::OutputTarget> target = io::CheckOutputPath(out.path);
    if (!target.ok()) return Status(target.status().code(), out.flag + ": " + target.status().message());
    const bool device = shareable(out.path);
    for (const NamedPath& in : inputs) {
      if (!device && io::SameFile(out.path, in.path)) {
        return InvalidArgument(out.flag + " " + out.path + " is the " +
                               (in.flag == "INPUT" ? "input" : in.flag + " input") + " " +
                               in.path + "; writing it would destroy it: choose another name");
      }
    }
    for (size_t i = 0; i < targets.size(); ++i) {
      if (!(device && shareable(targets[i].path)) && io::SameFile(out.path, targets[i].path)) {
        return InvalidArgument(out.flag + " " + out.path + " is also " + outputs[i].flag + " " +
                               targets[i].path + "; give each output a file of its own");
      }
    }
    if (!out.extension.empty() && target->kind == io::OutputTarget::Kind::kFile) {
      const std::string ext = Lower(fs::path(out.path).extension().string());
      if (ext.empty()) {
        std::fprintf(stderr, "parsimony: warning: %s %s has no extension; it will hold %s\n",
                     out.flag.c_str(), out.path.c_str(), FormatName(out.extension).c_str());
      } else if (ext != out.extension) {
        std::string suggestion = fs::path(out.path).replace_extension(out.extension).string();
        return InvalidArgument(out.flag + " " + out.path + ": '" + info.name + "' writes " +
                               FormatName(out.extension) + " there, not " +
                               FormatName(ext) + "; name it " + suggestion);
      }
    }
    targets.push_back(*target);
  }
  return Status::Ok();
}

std::string TopHelp() {
  std::string out =
      "parsimony " PARSIMONY_VERSION
      " - compact vector graphics from raster images by Monte Carlo optimization\n\n"
      "usage: parsimony COMMAND [options]      (parsimony COMMAND --help for its options)\n"
      "       parsimony batch COMMAND INPUT... -o DIR [--shard I/N|auto] [options]\n\n"
      "commands:\n";
  for (const CommandInfo& c : JobCommands()) {
    char line[256];
    std::snprintf(line, sizeof(line), "  %-15s %s\n", c.name.c_str(), c.summary.c_str());
    out += line;
  }
  out +=
      "  batch           run a command on many images, resumable, shardable over a Slurm array\n"
      "  merge           join a sharded batch's journals; say what is missing or failed\n"
      "  report          write DIR/index.html: a batch's inputs beside their outputs\n\n"
      "exit codes: 0 success, 1 a job failed, 2 usage error\n";
  return out;
}

std::string CutMessage(const JobMonitor& monitor);

nlohmann::json ReportOf(const std::string& command, const JobContext& ctx,
                        const nlohmann::json& options, const Status& status,
                        const nlohmann::json& result, double seconds,
                        const JobMonitor& monitor) {
  nlohmann::json report = {{"parsimony_version", PARSIMONY_VERSION},
                           {"command", command},
                           {"input", ctx.input},
                           {"output", ctx.output},
                           {"status", status.ok() ? "ok" : "failed"},
                           {"options", options},
                           {"seconds", seconds}};
  if (!status.ok()) report["message"] = status.message();
  if (status.ok()) report["result"] = result;
  if (monitor.cut()) report["cut"] = CutMessage(monitor);
  const nlohmann::json trace = monitor.Trace();
  if (!trace.is_null()) report["trace"] = trace;
  return report;
}

std::string CutMessage(const JobMonitor& monitor) {
  return "stopped at --time-limit " + FormatNumber(monitor.time_limit_seconds()) +
         " s; the best result so far was written";
}

// A job's exception becomes its one-line error: one bad image fails its
// job, never the process or the batch.
StatusOr<nlohmann::json> RunGuarded(Command& command, const JobContext& ctx) {
  try {
    return command.Run(ctx);
  } catch (const std::exception& e) {
    return Internal(std::string("unexpected error: ") + e.what());
  }
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

JobContext ContextFrom(const CommonOptions& common, ProgressLine* progress) {
  JobContext ctx;
  ctx.num_threads = ResolveNumThreads(common.threads);
  ctx.load.max_pixels = common.max_pixels;
  ctx.load.accept_damaged = common.accept_damaged;
  ctx.seed = static_cast<uint64_t>(common.seed);
  ctx.progress = progress;
  return ctx;
}

int RunSingle(const CommandInfo& info, const std::vector<std::string>& args) {
  std::unique_ptr<Command> command = info.make();
  FlagParser flags(info.name, "parsimony " + info.name + " INPUT [-o OUTPUT" +
                                  info.output_extension + "] [options]");
  CommonOptions common;
  common.Register(flags, /*batch=*/false);
  command->RegisterFlags(flags);
  std::vector<std::string> inputs;
  flags.SetPositionals("INPUT", &inputs, 1, 1, "the input image");
  Status status = flags.Parse(args);
  if (status.ok() && flags.help_requested()) {
    std::cout << info.summary << "\n\n" << flags.Help();
    return kExitOk;
  }
  if (status.ok()) status = command->CheckOptions();
  if (status.ok()) status = CheckPaths(info, *command, inputs[0], common);
  if (!status.ok()) {
    PrintError(flags.UserTerms(status.message()));
    return kExitUsage;
  }

  ProgressLine progress(common.quiet);
  JobMonitor monitor(&progress, common.time_limit);
  JobContext ctx = ContextFrom(common, &progress);
  ctx.monitor = &monitor;
  ctx.input = inputs[0];
  ctx.output = common.output;
  ctx.image_id = ImageIdOf(fs::path(ctx.input).filename().string());
  const auto t0 = std::chrono::steady_clock::now();
  StatusOr<nlohmann::json> result = RunGuarded(*command, ctx);
  progress.Finish();
  const double seconds = SecondsSince(t0);
  const nlohmann::json empty = nlohmann::json::object();
  if (!common.report.empty()) {
    const Status written =
        io::WriteJson(common.report, ReportOf(info.name, ctx, flags.Values(),
                                              result.status(),
                                              result.ok() ? *result : empty, seconds, monitor));
    if (!written.ok()) {
      PrintError(flags.UserTerms(written.message()));
      return kExitJobFailed;
    }
  }
  if (!result.ok()) {
    PrintError(flags.UserTerms(result.status().message()));
    return kExitJobFailed;
  }
  bool stdout_taken = IsStandardOutput(common.output) || IsStandardOutput(common.report);
  for (const NamedPath& p : command->ExtraOutputs()) {
    stdout_taken = stdout_taken || (!p.path.empty() && IsStandardOutput(p.path));
  }
  if (!common.quiet && !stdout_taken && result->contains("brief")) {
    std::cout << (*result)["brief"].get<std::string>() << "\n";
  }
  return kExitOk;
}

// Everything one parse of a batch's arguments gives. Parsed again for each
// job, with that image's manifest options appended, so that every job has a
// Command of its own (jobs run concurrently) with its own options.
struct BatchSetup {
  explicit BatchSetup(const CommandInfo& info)
      : command(info.make()),
        flags("batch " + info.name, "parsimony batch " + info.name + " INPUT... -o DIR [options]") {}
  std::unique_ptr<Command> command;
  FlagParser flags;
  CommonOptions common;
  std::string shard = "0/1";
  bool retry_failed = false;
  int jobs = -1;
  std::string manifest;
  std::string progress = "auto";
  std::vector<std::string> inputs;
};

// Options that say how a batch runs, not what it computes: they neither
// change an output nor may differ per image.
const std::set<std::string>& RunOnlyOptions() {
  static const std::set<std::string> kNames = {
      "output", "quiet", "threads", "jobs", "progress", "shard", "retry-failed",
      "manifest", "INPUT...", "time-limit"};
  return kNames;
}

StatusOr<std::unique_ptr<BatchSetup>> ParseBatch(const CommandInfo& info,
                                                 const std::vector<std::string>& args) {
  auto setup = std::make_unique<BatchSetup>(info);
  FlagParser& flags = setup->flags;
  setup->common.Register(flags, /*batch=*/true);
  flags.AddString("shard", &setup->shard,
                  "handle share I of N (0-based) of the inputs, or 'auto' from a Slurm array");
  flags.AddBool("retry-failed", &setup->retry_failed,
                "rerun inputs that the journal records as failed");
  flags.AddInt("jobs", &setup->jobs,
               "images processed at once; --threads are shared among them (-j)",
               Bounds::Closed(1, 1024).Or(-1, "all cores"));
  flags.SetShortName("jobs", 'j');
  flags.AddString("manifest", &setup->manifest,
                  "a file of inputs: a path per line, or JSON lines {\"input\": \"a.png\", "
                  "\"lambda\": 0.8} with per-image options (paths relative to the manifest)");
  flags.AddString("progress", &setup->progress,
                  "auto (a line on a terminal), json (one JSON line per event on stderr, for "
                  "logs) or none");
  setup->command->RegisterFlags(flags);
  flags.SetPositionals("INPUT...", &setup->inputs, 0, -1,
                       "image files and directories of images");
  Status status = flags.Parse(args);
  if (!status.ok()) return Status(status.code(), flags.UserTerms(status.message()));
  if (flags.help_requested()) return setup;
  if (setup->inputs.empty() && setup->manifest.empty()) {
    status = InvalidArgument("batch needs inputs: image files, directories, or --manifest FILE");
  } else if (setup->common.output.empty()) {
    status = InvalidArgument("batch needs an output directory: -o DIR");
  } else if (setup->progress != "auto" && setup->progress != "json" &&
             setup->progress != "none") {
    status = InvalidArgument("option --progress expects auto, json or none, got '" +
                             setup->progress + "'");
  }
  if (status.ok()) status = setup->command->CheckOptions();
  if (!status.ok()) return Status(status.code(), flags.UserTerms(status.message()));
  return setup;
}

// The arguments that set an image's manifest options.
StatusOr<std::vector<std::string>> ItemArgs(const nlohmann::json& options) {
  std::vector<std::string> args;
  for (const auto& [name, value] : options.items()) {
    if (RunOnlyOptions().count(name)) {
      return InvalidArgument("manifest option \"" + name +
                             "\" cannot differ per image: give it on the command line");
    }
    std::string text;
    if (value.is_boolean()) {
      text = value.get<bool>() ? "true" : "false";
    } else if (value.is_string()) {
      text = value.get<std::string>();
    } else {
      text = value.dump();
    }
    args.push_back("--" + name + "=" + text);
  }
  return args;
}

// A hash of what the options make (not how the batch runs): journal entries
// with another fingerprint are not this batch's results.
std::string Fingerprint(const std::string& command, const nlohmann::json& values) {
  nlohmann::json kept = nlohmann::json::object();
  for (const auto& [name, value] : values.items()) {
    if (!RunOnlyOptions().count(name)) kept[name] = value;
  }
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx",
                static_cast<unsigned long long>(HashOf(command + " " + io::JsonLine(kept))));
  return buf;
}

std::string FormatDuration(double seconds) {
  char buf[32];
  if (seconds < 90) {
    std::snprintf(buf, sizeof(buf), "%.0f s", seconds);
  } else if (seconds < 5400) {
    std::snprintf(buf, sizeof(buf), "%.0f min", seconds / 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%.1f h", seconds / 3600);
  }
  return buf;
}

void PrintJsonLine(const nlohmann::json& event) {
  const std::string line = io::JsonLine(event) + "\n";
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
}

int RunBatchCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs("usage: parsimony batch COMMAND INPUT... -o DIR [options]\n\n"
               "Runs COMMAND on every image file given or found (recursively) in the\n"
               "directories given, several images at once (-j). Each output goes to DIR\n"
               "with its report (.json); DIR/journal.jsonl records every finished job, so\n"
               "rerunning the same command resumes where it stopped. A job that fails is\n"
               "recorded and the batch goes on. 'parsimony batch COMMAND --help' lists\n"
               "options; 'parsimony report DIR' shows the results in a browser.\n",
               args.empty() ? stderr : stdout);
    return args.empty() ? kExitUsage : kExitOk;
  }
  const CommandInfo* info = FindJobCommand(args[0]);
  if (!info) {
    PrintError("unknown command '" + args[0] + "' for batch (see 'parsimony --help')");
    return kExitUsage;
  }
  const std::vector<std::string> base_args(args.begin() + 1, args.end());
  StatusOr<std::unique_ptr<BatchSetup>> parsed = ParseBatch(*info, base_args);
  if (parsed.ok() && (*parsed)->flags.help_requested()) {
    std::cout << info->summary << "\n\n" << (*parsed)->flags.Help();
    return kExitOk;
  }
  if (!parsed.ok()) {
    PrintError(parsed.status().message());
    return kExitUsage;
  }
  const BatchSetup& setup = **parsed;
  const CommonOptions& common = setup.common;
  BatchOptions batch;
  Status status = ParseShard(setup.shard, &batch.shard_index, &batch.shard_count);
  if (!status.ok()) {
    PrintError(status.message());
    return kExitUsage;
  }
  batch.inputs = setup.inputs;
  batch.manifest = setup.manifest;
  batch.output_dir = common.output;
  batch.output_extension = info->output_extension;
  if (!info->input_extensions.empty()) batch.input_extensions = info->input_extensions;
  batch.retry_failed = setup.retry_failed;
  batch.threads = ResolveNumThreads(common.threads);
  batch.jobs = setup.jobs == -1 ? batch.threads : setup.jobs;
  batch.command = info->name;
  batch.options_fingerprint = Fingerprint(info->name, setup.flags.Values());

  // The whole plan first: an empty one, a bad manifest line or a bad
  // per-image option is the user's to fix before anything runs.
  StatusOr<std::vector<BatchItem>> all = PlanAllShards(batch);
  if (!all.ok()) {
    PrintError(all.status().message());
    return all.status().code() == StatusCode::kInvalidArgument ? kExitUsage : kExitJobFailed;
  }
  if (all->empty()) {
    std::string extensions;
    for (const std::string& e : batch.input_extensions) {
      extensions += (extensions.empty() ? "" : " ") + e;
    }
    PrintError("no inputs: the inputs given hold no files named " + extensions +
               "; give image files or directories of them");
    return kExitJobFailed;
  }
  for (const BatchItem& item : *all) {
    if (item.options.empty()) continue;
    StatusOr<std::vector<std::string>> extra = ItemArgs(item.options);
    std::vector<std::string> item_args = base_args;
    if (extra.ok()) item_args.insert(item_args.end(), extra->begin(), extra->end());
    StatusOr<std::unique_ptr<BatchSetup>> check =
        extra.ok() ? ParseBatch(*info, item_args) : StatusOr<std::unique_ptr<BatchSetup>>(extra.status());
    if (!check.ok()) {
      PrintError("manifest options of \"" + item.input + "\": " + check.status().message());
      return kExitUsage;
    }
  }

  const bool json_progress = setup.progress == "json";
  ProgressLine progress(common.quiet || setup.progress != "auto");
  const nlohmann::json options = setup.flags.Values();
  auto job = [&](const BatchItem& item, int threads, nlohmann::json* entry) -> Status {
    // A Command of this job's own: jobs run concurrently, and a manifest
    // may give this image options of its own.
    std::vector<std::string> item_args = base_args;
    StatusOr<std::vector<std::string>> extra = ItemArgs(item.options);
    PARSIMONY_RETURN_IF_ERROR(extra.status());
    item_args.insert(item_args.end(), extra->begin(), extra->end());
    StatusOr<std::unique_ptr<BatchSetup>> mine = ParseBatch(*info, item_args);
    if (!mine.ok()) return mine.status();
    ProgressLine silent(/*quiet=*/true);  // the batch line speaks for its jobs
    JobMonitor monitor(&silent, common.time_limit);
    JobContext ctx = ContextFrom((*mine)->common, &silent);
    ctx.monitor = &monitor;
    ctx.num_threads = threads;
    ctx.input = item.input;
    ctx.output = item.output_stem + info->output_extension;
    ctx.image_id = ImageIdOf(fs::path(item.input).filename().string());
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<nlohmann::json> result = RunGuarded(*(*mine)->command, ctx);
    const double seconds = SecondsSince(t0);
    const std::string report_path = item.output_stem + ".json";
    const Status written = io::WriteJson(
        report_path, ReportOf(info->name, ctx, (*mine)->flags.Values(), result.status(),
                              result.ok() ? *result : nlohmann::json::object(), seconds,
                              monitor));
    (*entry)["seconds"] = seconds;
    if (monitor.cut()) (*entry)["cut"] = CutMessage(monitor);
    if (!result.ok()) return Status(result.status().code(),
                                    (*mine)->flags.UserTerms(result.status().message()));
    PARSIMONY_RETURN_IF_ERROR(written);
    (*entry)["outputs"] = {ctx.output, report_path};
    return Status::Ok();
  };
  auto on_event = [&](const BatchEvent& e) {
    const double rate = e.seconds > 0 ? e.done / e.seconds : 0;
    if (json_progress) {
      nlohmann::json line = {{"done", e.done}, {"to_run", e.to_run}, {"failed", e.failed},
                             {"seconds", e.seconds}};
      if (e.kind == BatchEvent::Kind::kStart) {
        line["event"] = "start";
        line["command"] = info->name;
        line["shard"] = setup.shard;
      } else {
        line["event"] = e.kind == BatchEvent::Kind::kJobStart ? "job_start" : "job_done";
        line["input"] = e.item->input;
      }
      if (e.kind == BatchEvent::Kind::kJobDone) {
        line["status"] = (*e.entry)["status"];
        if (e.entry->contains("message")) line["message"] = (*e.entry)["message"];
        if (e.entry->contains("cut")) line["cut"] = (*e.entry)["cut"];
        line["images_per_second"] = rate;
      }
      PrintJsonLine(line);
      return;
    }
    // Failures are said even with --quiet, which silences only progress.
    if (e.kind == BatchEvent::Kind::kJobDone && (*e.entry)["status"] == "failed") {
      progress.Finish();
      std::fprintf(stderr, "parsimony: %s failed: %s\n", e.item->input.c_str(),
                   (*e.entry)["message"].get<std::string>().c_str());
    }
    char line[256];
    const double eta = rate > 0 ? (e.to_run - e.done) / rate : -1;
    std::snprintf(line, sizeof(line), "batch %s: %d/%d done, %d failed, %.2f images/s%s%s",
                  info->name.c_str(), e.done, e.to_run, e.failed, rate,
                  eta >= 0 ? ", ETA " : "", eta >= 0 ? FormatDuration(eta).c_str() : "");
    progress.Update(line);
  };
  StatusOr<BatchSummary> summary = RunBatch(batch, *all, job, on_event);
  progress.Finish();
  if (!summary.ok()) {
    PrintError(summary.status().message());
    return summary.status().code() == StatusCode::kInvalidArgument ? kExitUsage
                                                                    : kExitJobFailed;
  }
  const int failed = summary->failed + summary->failed_earlier;
  if (json_progress) {
    PrintJsonLine({{"event", "end"}, {"planned", summary->planned},
                   {"succeeded", summary->succeeded}, {"skipped", summary->skipped},
                   {"failed", failed}, {"failed_earlier", summary->failed_earlier},
                   {"changed", summary->changed}, {"journal", summary->journal_path}});
  }
  if (!common.quiet) {
    if (summary->planned == 0) {
      std::fprintf(stderr, "parsimony: note: shard %s has none of the %d inputs\n",
                   setup.shard.c_str(), summary->total_inputs);
    }
    if (summary->stale_temporaries > 0) {
      std::fprintf(stderr, "parsimony: removed %d temporary file(s) an interrupted run left\n",
                   summary->stale_temporaries);
    }
    if (summary->changed > 0) {
      std::fprintf(stderr,
                   "parsimony: %d input(s) had results made with other options; they ran "
                   "again with these\n",
                   summary->changed);
    }
    std::printf("batch %s: %d input(s), %d done now, %d already done, %d failed; journal %s\n",
                info->name.c_str(), summary->planned, summary->succeeded, summary->skipped,
                failed, summary->journal_path.c_str());
    std::fflush(stdout);
  }
  if (failed > 0) {
    PrintError(std::to_string(failed) + " of " + std::to_string(summary->planned) +
               " input(s) failed (" + std::to_string(summary->failed) + " now, " +
               std::to_string(summary->failed_earlier) +
               " recorded earlier); the journal has their errors, --retry-failed reruns them");
    return kExitJobFailed;
  }
  return kExitOk;
}

int RunMergeCommand(const std::vector<std::string>& args) {
  FlagParser flags("merge", "parsimony merge DIR");
  std::vector<std::string> dirs;
  bool quiet = false;
  flags.AddBool("quiet", &quiet, "print only problems");
  flags.SetPositionals("DIR", &dirs, 1, 1, "the output directory of a (sharded) batch");
  const Status status = flags.Parse(args);
  if (status.ok() && flags.help_requested()) {
    std::cout << "Joins the journals of a batch's shards (journal.shard-I-of-N.jsonl) into\n"
                 "DIR/journal.jsonl and counts inputs done, failed, missing and done twice\n"
                 "against the batch's plan. Exit 0 only when every input is done.\n\n"
              << flags.Help();
    return kExitOk;
  }
  if (!status.ok()) {
    PrintError(status.message());
    return kExitUsage;
  }
  StatusOr<MergeSummary> merged = MergeShards(dirs[0]);
  if (!merged.ok()) {
    PrintError(merged.status().message());
    return kExitJobFailed;
  }
  const MergeSummary& m = *merged;
  for (int shard : m.absent_journals) {
    std::fprintf(stderr, "parsimony: shard %d/%d wrote no journal (never started?)\n", shard,
                 m.shard_count);
  }
  for (const auto& [input, message] : m.failures) {
    std::fprintf(stderr, "parsimony: failed: %s: %s\n", input.c_str(), message.c_str());
  }
  for (const std::string& input : m.missing) {
    std::fprintf(stderr, "parsimony: missing: %s\n", input.c_str());
  }
  if (!quiet || !m.missing.empty() || m.failed > 0) {
    std::printf("merge %s: %d input(s) in %d shard(s): %d done, %d failed, %zu missing, %d "
                "done twice%s%s\n",
                m.command.c_str(), m.planned, m.shard_count, m.done, m.failed, m.missing.size(),
                m.duplicated, m.merged_journal.empty() ? "" : "; joined into ",
                m.merged_journal.c_str());
  }
  if (!m.missing.empty() || m.failed > 0) {
    PrintError(std::to_string(m.missing.size()) + " missing and " + std::to_string(m.failed) +
               " failed: resubmit the batch (done inputs are skipped), or run it here on " +
               dirs[0] + " with --retry-failed");
    return kExitJobFailed;
  }
  return kExitOk;
}

}  // namespace

int RunCli(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::fputs(TopHelp().c_str(), stderr);
    return kExitUsage;
  }
  const std::string& name = args[0];
  if (name == "--help" || name == "-h" || name == "help") {
    std::fputs(TopHelp().c_str(), stdout);
    return kExitOk;
  }
  if (name == "--version") {
    std::printf("parsimony %s\n", PARSIMONY_VERSION);
    return kExitOk;
  }
  if (name == "merge") return RunMergeCommand({args.begin() + 1, args.end()});
  if (name == "report") return RunReportCommand({args.begin() + 1, args.end()});
  if (name == "batch") {
    std::vector<std::string> rest(args.begin() + 1, args.end());
    // Two-word commands ("dpp compress") are one table entry.
    if (rest.size() >= 2 && !FindJobCommand(rest[0]) && FindJobCommand(rest[0] + " " + rest[1])) {
      rest[1] = rest[0] + " " + rest[1];
      rest.erase(rest.begin());
    }
    return RunBatchCommand(rest);
  }
  if (const CommandInfo* info = FindJobCommand(name)) {
    return RunSingle(*info, {args.begin() + 1, args.end()});
  }
  if (args.size() >= 2) {
    if (const CommandInfo* info = FindJobCommand(name + " " + args[1])) {
      return RunSingle(*info, {args.begin() + 2, args.end()});
    }
  }
  if (name == "dpp") {
    std::string subcommands;
    for (const CommandInfo& c : JobCommands()) {
      if (c.name.rfind("dpp ", 0) != 0) continue;
      subcommands += (subcommands.empty() ? "" : ", ") + c.name.substr(4);
    }
    PrintError((args.size() < 2 || args[1].empty()
                    ? std::string("'dpp' needs a subcommand: ")
                    : "unknown dpp subcommand '" + args[1] + "'; the subcommands are: ") +
               subcommands + " (see 'parsimony --help')");
    return kExitUsage;
  }
  PrintError("unknown command '" + name + "' (see 'parsimony --help')");
  return kExitUsage;
}

}  // namespace parsimony::scheduler
