#include "scheduler/cli.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "engine/rng.h"
#include "io/file_util.h"
#include "io/json_report.h"
#include "scheduler/batch.h"
#include "scheduler/command.h"
#include "scheduler/flags.h"
#include "scheduler/parallel.h"
#include "scheduler/progress.h"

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
  }
};

uint64_t ImageIdOf(const std::string& name) {
  uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, then mixed
  for (unsigned char c : name) h = (h ^ c) * 0x100000001b3ULL;
  return SplitMix64(h);
}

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
      "  batch           run a command on many images, resumable, shardable over a Slurm array\n\n"
      "exit codes: 0 success, 1 a job failed, 2 usage error\n";
  return out;
}

nlohmann::json ReportOf(const std::string& command, const JobContext& ctx,
                        const nlohmann::json& options, const Status& status,
                        const nlohmann::json& result, double seconds) {
  nlohmann::json report = {{"parsimony_version", PARSIMONY_VERSION},
                           {"command", command},
                           {"input", ctx.input},
                           {"output", ctx.output},
                           {"status", status.ok() ? "ok" : "failed"},
                           {"options", options},
                           {"seconds", seconds}};
  if (!status.ok()) report["message"] = status.message();
  if (status.ok()) report["result"] = result;
  return report;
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
  JobContext ctx = ContextFrom(common, &progress);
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
                                              result.ok() ? *result : empty, seconds));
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

int RunBatchCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << "usage: parsimony batch COMMAND INPUT... -o DIR [options]\n\n"
                 "Runs COMMAND on every image file given or found (recursively) in the\n"
                 "directories given. Each output goes to DIR with its report (.json);\n"
                 "DIR/journal.jsonl records every finished job, so rerunning the same\n"
                 "command resumes where it stopped. A job that fails is recorded and\n"
                 "the batch goes on. 'parsimony batch COMMAND --help' lists options.\n";
    return args.empty() ? kExitUsage : kExitOk;
  }
  const CommandInfo* info = FindJobCommand(args[0]);
  if (!info) {
    PrintError("unknown command '" + args[0] + "' for batch (see 'parsimony --help')");
    return kExitUsage;
  }
  std::unique_ptr<Command> command = info->make();
  FlagParser flags("batch " + info->name,
                   "parsimony batch " + info->name + " INPUT... -o DIR [options]");
  CommonOptions common;
  common.Register(flags, /*batch=*/true);
  std::string shard = "0/1";
  bool retry_failed = false;
  flags.AddString("shard", &shard,
                  "handle share I of N (0-based) of the inputs, or 'auto' from a Slurm array");
  flags.AddBool("retry-failed", &retry_failed,
                "rerun inputs that the journal records as failed");
  command->RegisterFlags(flags);
  BatchOptions batch;
  flags.SetPositionals("INPUT...", &batch.inputs, 1, -1,
                       "image files and directories of images");
  Status status = flags.Parse({args.begin() + 1, args.end()});
  if (status.ok() && flags.help_requested()) {
    std::cout << info->summary << "\n\n" << flags.Help();
    return kExitOk;
  }
  if (status.ok() && common.output.empty()) {
    status = InvalidArgument("batch needs an output directory: -o DIR");
  }
  if (status.ok()) status = ParseShard(shard, &batch.shard_index, &batch.shard_count);
  if (status.ok()) status = command->CheckOptions();
  if (!status.ok()) {
    PrintError(flags.UserTerms(status.message()));
    return kExitUsage;
  }
  batch.output_dir = common.output;
  batch.output_extension = info->output_extension;
  if (!info->input_extensions.empty()) batch.input_extensions = info->input_extensions;
  batch.retry_failed = retry_failed;

  ProgressLine progress(common.quiet);
  const nlohmann::json options = flags.Values();
  std::string current;
  auto job = [&](const BatchItem& item, nlohmann::json* entry) -> Status {
    JobContext ctx = ContextFrom(common, &progress);
    ctx.input = item.input;
    ctx.output = item.output_stem + info->output_extension;
    ctx.image_id = ImageIdOf(fs::path(item.input).filename().string());
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<nlohmann::json> result = RunGuarded(*command, ctx);
    const double seconds = SecondsSince(t0);
    const std::string report_path = item.output_stem + ".json";
    const Status written = io::WriteJson(
        report_path, ReportOf(info->name, ctx, options, result.status(),
                              result.ok() ? *result : nlohmann::json::object(),
                              seconds));
    (*entry)["seconds"] = seconds;
    if (!result.ok()) {
      progress.Finish();
      std::fprintf(stderr, "parsimony: %s failed: %s\n", item.input.c_str(),
                   flags.UserTerms(result.status().message()).c_str());
      return result.status();
    }
    PARSIMONY_RETURN_IF_ERROR(written);
    (*entry)["outputs"] = {ctx.output, report_path};
    return Status::Ok();
  };
  auto on_item = [&](int i, int n, const BatchItem& item) {
    current = "batch " + std::to_string(i + 1) + "/" + std::to_string(n) + ": " + item.input;
    progress.Update(current);
  };
  StatusOr<BatchSummary> summary = RunBatch(batch, job, on_item);
  progress.Finish();
  if (!summary.ok()) {
    PrintError(flags.UserTerms(summary.status().message()));
    return summary.status().code() == StatusCode::kInvalidArgument ? kExitUsage
                                                                    : kExitJobFailed;
  }
  if (!common.quiet) {
    std::printf("batch %s: %d input(s), %d done now, %d already done, %d failed; journal %s\n",
                info->name.c_str(), summary->planned, summary->succeeded,
                summary->skipped, summary->failed, summary->journal_path.c_str());
  }
  return summary->failed > 0 ? kExitJobFailed : kExitOk;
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
