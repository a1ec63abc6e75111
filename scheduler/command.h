// A subcommand of the `parsimony` CLI: its options, how it runs one input,
// and what it writes. The same definition serves a single run
// (`parsimony check in.png -o out.png`) and every item of a batch.
#ifndef PARSIMONY_SCHEDULER_COMMAND_H_
#define PARSIMONY_SCHEDULER_COMMAND_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/status.h"
#include "engine/summary.h"
#include "io/image.h"
#include "scheduler/flags.h"
#include "scheduler/progress.h"

namespace parsimony::scheduler {

// What one job needs besides the command's options.
struct JobContext {
  std::string input;
  // The main output file (the command's extension); empty: none asked for.
  std::string output;
  // Identifies the image in random stream keys: a hash of the input's file
  // name, so that an image's result does not depend on the rest of a batch.
  uint64_t image_id = 0;
  // Threads the job may use; >= 1.
  int num_threads = 1;
  // Limits for reading the input image.
  io::ImageLoadOptions load;
  // Random seed of the run (recorded in the report).
  uint64_t seed = 0;
  ProgressLine* progress = nullptr;  // never null while a job runs
  // Runs report through it (progress, energy trace, --time-limit); never
  // null while a job runs.
  JobMonitor* monitor = nullptr;
};

// A file a command reads or writes besides INPUT, -o and --report, named by
// its flag, so that the CLI can check every path before any work: that no
// output is an input or another output, that outputs can be written and
// carry the extension of what is written in them.
struct NamedPath {
  std::string flag;       // "--svg"
  std::string path;       // empty: not asked for
  std::string extension;  // what is written (".svg"); empty: anything
};

class Command {
 public:
  virtual ~Command() = default;
  // Declares the command's own options (not input, output, or the common
  // --report, --quiet and --threads).
  virtual void RegisterFlags(FlagParser& flags) = 0;
  // Checks the parsed options; a usage error (exit 2) when not OK.
  virtual Status CheckOptions() const = 0;
  // Runs one job: reads ctx.input, writes ctx.output (atomically) and
  // returns the "result" part of the report. A non-OK Status fails this job
  // alone (exit 1, or a failed entry in a batch journal).
  virtual StatusOr<nlohmann::json> Run(const JobContext& ctx) = 0;
  // Files read (--scribbles) and written (--svg) besides INPUT, -o and
  // --report; see NamedPath.
  virtual std::vector<NamedPath> ExtraInputs() const { return {}; }
  virtual std::vector<NamedPath> ExtraOutputs() const { return {}; }
};

// io::LoadImage for a job: what the loader warns of (a damaged JPEG the user
// accepted) goes to stderr as one "parsimony: warning:" line each.
StatusOr<io::LoadedImage> LoadJobImage(const std::string& path, const io::ImageLoadOptions& load);

struct CommandInfo {
  std::string name;
  std::string summary;  // one line for `parsimony --help`
  std::string output_extension;  // ".png", ".svg", ".dpp"
  std::function<std::unique_ptr<Command>()> make;
  // Inputs a batch takes from directories (lower case, with the dot);
  // empty: image files.
  std::vector<std::string> input_extensions = {};
};

// All subcommands that run jobs, in the order `--help` lists them.
const std::vector<CommandInfo>& JobCommands();
const CommandInfo* FindJobCommand(const std::string& name);

// The "run" block of a report: how a Monte Carlo run ended and what it did.
inline nlohmann::json RunReport(const RunSummary& s) {
  return {{"termination", TerminationName(s.termination)},
          {"brief", s.BriefReport()},
          {"initial_energy", s.initial_energy},
          {"best_energy", s.best_energy},
          {"proposals", s.proposals},
          {"swap_acceptance", s.swap_acceptance},
          {"seconds", s.wall_seconds}};
}

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_COMMAND_H_
