#include <glog/logging.h>

#include "scheduler/cli.h"

int main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = 1;  // stderr is the user's: warnings and errors only
  std::vector<std::string> args(argv + 1, argv + argc);
  return parsimony::scheduler::RunCli(args);
}
