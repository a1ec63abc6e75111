// The process's own memory use, for tests that check a long run does not
// grow. Linux only (/proc); elsewhere the answer is "unknown".
#ifndef PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_
#define PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

namespace parsimony::testing {

// Resident set size of this process in bytes (VmRSS of /proc/self/status,
// which the kernel gives in kB), or -1 when it cannot be read. Pages the
// allocator keeps but no longer uses still count, so compare two readings
// of one process rather than trusting one.
inline int64_t ResidentBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) != 0) continue;
    std::istringstream fields(line.substr(6));
    int64_t kb = -1;
    std::string unit;
    if (fields >> kb >> unit && unit == "kB" && kb >= 0) return kb * 1024;
    return -1;
  }
  return -1;
}

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_PROCESS_MEMORY_H_
