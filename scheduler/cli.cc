#include "scheduler/cli.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "engine/rng.h"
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

  void Register(FlagParser& flags, bool batch) {
    if (batch) {
      flags.AddString("output", &output, "output directory (created if missing)", 'o');
    } else {
      flags.AddString("output", &output, "output file", 'o');
      flags.AddString("report", &report,
                      "write a JSON report (result, options used, timings) here");
    }
    flags.AddBool("quiet", &quiet, "no progress line on stderr");
    flags.AddInt("threads", &threads, "threads to use; -1: all cores");
    flags.AddInt("seed", &seed, "random seed; the same seed gives the same result");
    flags.AddInt("max-pixels", &max_pixels,
                 "refuse images with more pixels than this");
  }
  Status Check() const {
    if (threads != -1 && threads < 1) {
      return InvalidArgument("option --threads = " + std::to_string(threads) +
                             " must be -1 (all cores) or >= 1");
    }
    if (seed < 0) {
      return InvalidArgument("option --seed = " + std::to_string(seed) + " must be >= 0");
    }
    io::ImageLoadOptions load;
    load.max_pixels = max_pixels;
    if (!load.Check().ok()) {
      return InvalidArgument("option --max-pixels = " + std::to_string(max_pixels) +
                             " must be > 0");
    }
    return Status::Ok();
  }
};

uint64_t ImageIdOf(const std::string& name) {
  uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, then mixed
  for (unsigned char c : name) h = (h ^ c) * 0x100000001b3ULL;
  return SplitMix64(h);
}

void PrintError(const std::string& message) {
  std::fprintf(stderr, "parsimony: error: %s\n", message.c_str());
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
  if (status.ok()) status = common.Check();
  if (status.ok()) status = command->CheckOptions();
  if (!status.ok()) {
    PrintError(status.message());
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
      PrintError(written.message());
      return kExitJobFailed;
    }
  }
  if (!result.ok()) {
    PrintError(result.status().message());
    return kExitJobFailed;
  }
  if (!common.quiet && result->contains("brief")) {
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
  if (status.ok()) status = common.Check();
  if (status.ok()) status = command->CheckOptions();
  if (!status.ok()) {
    PrintError(status.message());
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
                   result.status().message().c_str());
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
    PrintError(summary.status().message());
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
    PrintError(args.size() < 2 ? "'dpp' needs a subcommand: compress or decompress"
                               : "unknown dpp subcommand '" + args[1] +
                                     "' (see 'parsimony --help')");
    return kExitUsage;
  }
  PrintError("unknown command '" + name + "' (see 'parsimony --help')");
  return kExitUsage;
}

}  // namespace parsimony::scheduler
