// The `parsimony` command line: one subcommand per model plus `check` and
// `batch`. Exit codes: 0 success, 1 a job failed, 2 a usage error. Every
// error is one line on stderr naming the file or option; stdout carries only
// results.
#ifndef PARSIMONY_SCHEDULER_CLI_H_
#define PARSIMONY_SCHEDULER_CLI_H_

#include <string>
#include <vector>

namespace parsimony::scheduler {

constexpr int kExitOk = 0;
constexpr int kExitJobFailed = 1;
constexpr int kExitUsage = 2;

// `args` without the program name.
int RunCli(const std::vector<std::string>& args);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_CLI_H_
