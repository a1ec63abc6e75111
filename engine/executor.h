// How the engine runs independent tasks (the replicas of a tempering ladder
// between two swap rounds) without owning threads: the scheduler supplies an
// OpenMP implementation, tests and single-threaded callers the serial one.
#ifndef PARSIMONY_ENGINE_EXECUTOR_H_
#define PARSIMONY_ENGINE_EXECUTOR_H_

#include <functional>

namespace parsimony {

class ParallelExecutor {
 public:
  virtual ~ParallelExecutor() = default;
  // Calls body(i) once for every i in [0, n), possibly concurrently, and
  // returns when all calls have returned. Bodies touch disjoint data; results
  // must not depend on the order in which they run.
  virtual void ParallelFor(int n, const std::function<void(int)>& body) = 0;
  virtual int num_threads() const = 0;
};

class SerialExecutor final : public ParallelExecutor {
 public:
  void ParallelFor(int n, const std::function<void(int)>& body) override {
    for (int i = 0; i < n; ++i) body(i);
  }
  int num_threads() const override { return 1; }
};

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_EXECUTOR_H_
