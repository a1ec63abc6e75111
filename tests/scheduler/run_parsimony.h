// Runs the real `parsimony` binary of this build as a user would, for tests
// of exit codes, messages and files written.
#ifndef PARSIMONY_TESTS_SCHEDULER_RUN_PARSIMONY_H_
#define PARSIMONY_TESTS_SCHEDULER_RUN_PARSIMONY_H_

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace parsimony::scheduler {

struct Outcome {
  int code = -1;    // exit status; -1 when killed by a signal
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs parsimony with `args` (shell words) and an optional environment prefix
// ("OMP_NUM_THREADS=2"). stderr goes through a file of its own so that a
// full stderr cannot block the child while stdout is read.
inline Outcome RunParsimony(const std::string& args, const std::string& env = "") {
  namespace fs = std::filesystem;
  static int counter = 0;
  const std::string err_file =
      (fs::temp_directory_path() / ("parsimony_cli_err_" + std::to_string(::getpid()) +
                                    "_" + std::to_string(counter++)))
          .string();
  const std::string cmd = env + " " PARSIMONY_BINARY_DIR "/scheduler/parsimony " + args +
                          " 2>" + err_file;
  Outcome o;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) o.out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  std::stringstream ss;
  ss << in.rdbuf();
  o.err = ss.str();
  fs::remove(err_file);
  return o;
}

// The bytes of the file at `path`; empty when it cannot be read.
inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Number of lines (newlines) in `s`.
inline int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_TESTS_SCHEDULER_RUN_PARSIMONY_H_
