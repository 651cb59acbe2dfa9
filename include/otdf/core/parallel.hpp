#pragma once
// Thread-count handling. Every parallel routine takes a thread count; 0 means "all
// hardware threads OpenMP offers". Results never depend on scheduling, only on the count.
#include <algorithm>
#include <omp.h>

namespace otdf {

inline int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, omp_get_max_threads());
}

// Sets OpenMP's and therefore Eigen's thread count for the lifetime of the guard.
class ThreadScope {
 public:
  explicit ThreadScope(int threads) : previous_(omp_get_max_threads()) {
    omp_set_num_threads(resolve_threads(threads));
  }
  ~ThreadScope() { omp_set_num_threads(previous_); }
  ThreadScope(const ThreadScope&) = delete;
  ThreadScope& operator=(const ThreadScope&) = delete;

 private:
  int previous_;
};

}  // namespace otdf
