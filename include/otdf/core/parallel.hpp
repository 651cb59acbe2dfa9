#pragma once
// Thread-count handling. Every parallel routine takes a thread count; 0 means "all
// hardware threads OpenMP offers". Results never depend on scheduling, only on the count.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <omp.h>
#include <unistd.h>

namespace otdf {

inline int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, omp_get_max_threads());
}

// Threads of one parallel phase: the requested count (0 = all), but no more than leave each
// thread `min_work_per_thread` units of `work` (at least 1). A team on work too small to share
// costs more in fork/join than it saves, and when a core is taken by another process every
// join waits for a descheduled thread. The rule is a function of the work size and the
// requested count only (never of the machine's load), so a result that depends on a phase's
// thread count is still reproduced by the same seed and requested count.
inline int threads_for_work(int requested, double work, double min_work_per_thread) {
  const int t = resolve_threads(requested);
  if (!(min_work_per_thread > 0)) return t;
  const double fit = std::floor(work / min_work_per_thread);
  return fit >= t ? t : std::max(1, static_cast<int>(fit));
}

// For programs, first thing in main(): makes idle OpenMP threads sleep (OMP_WAIT_POLICY =
// PASSIVE) instead of spinning. libgomp reads OMP_WAIT_POLICY / GOMP_SPINCOUNT once, when it
// is loaded (before main), and by default spins ~300000 rounds at every barrier and between
// parallel regions; on a machine whose cores are shared, a spinning thread takes the core a
// descheduled teammate needs, and throughput collapses (issue 13). So when neither variable
// is set, this sets OMP_WAIT_POLICY=PASSIVE and re-executes the program once
// (/proc/self/exe, same argv); OTDF_OMP_WAIT_REEXEC guards against a loop. If the exec fails
// the program simply continues with libgomp's default. The environment variables are the
// only state touched, once, before anything else runs; setting either variable yourself
// (e.g. OMP_WAIT_POLICY=ACTIVE) keeps your choice. Results do not depend on the wait policy.
inline void prefer_passive_omp_wait(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") || std::getenv("GOMP_SPINCOUNT") || std::getenv("OTDF_OMP_WAIT_REEXEC")) return;
  if (setenv("OMP_WAIT_POLICY", "PASSIVE", 1) != 0 || setenv("OTDF_OMP_WAIT_REEXEC", "1", 1) != 0) return;
  execv("/proc/self/exe", argv);
  unsetenv("OMP_WAIT_POLICY");  // exec failed: libgomp keeps the policy it read at load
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
