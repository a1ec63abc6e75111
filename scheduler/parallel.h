// Threads: the one place OpenMP is used. Engine code receives an executor and
// never sees a thread.
#ifndef PARSIMONY_SCHEDULER_PARALLEL_H_
#define PARSIMONY_SCHEDULER_PARALLEL_H_

#include <functional>

#include "engine/executor.h"

namespace parsimony::scheduler {

// Number of threads `requested` means: -1 all cores (omp_get_max_threads,
// which honours OMP_NUM_THREADS), otherwise at least 1.
int ResolveNumThreads(int requested);

// Runs ParallelFor bodies on an OpenMP team, one task per index with
// schedule(dynamic, 1) since replica workloads are uneven. An exception
// thrown by a body is caught inside the region (none may leave an OpenMP
// region) and rethrown on the calling thread after all bodies finished.
class OpenMpExecutor final : public ParallelExecutor {
 public:
  explicit OpenMpExecutor(int num_threads = -1);
  void ParallelFor(int n, const std::function<void(int)>& body) override;
  int num_threads() const override { return num_threads_; }

 private:
  int num_threads_;
};

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_PARALLEL_H_
