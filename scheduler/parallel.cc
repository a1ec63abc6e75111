#include "scheduler/parallel.h"

#include <exception>

#include <omp.h>

namespace parsimony::scheduler {

int ResolveNumThreads(int requested) {
  if (requested == -1) return omp_get_max_threads();
  return requested < 1 ? 1 : requested;
}

OpenMpExecutor::OpenMpExecutor(int num_threads)
    : num_threads_(ResolveNumThreads(num_threads)) {}

void OpenMpExecutor::ParallelFor(int n, const std::function<void(int)>& body) {
  if (n <= 0) return;
  if (num_threads_ == 1 || n == 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(num_threads_)
  for (int i = 0; i < n; ++i) {
    try {
      body(i);
    } catch (...) {
#pragma omp critical(parsimony_executor_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace parsimony::scheduler
