#pragma once
// Wall-clock rates for multi-threaded benchmarks without changing their names: Google
// Benchmark's UseRealTime() would append "/real_time" to the contract names outside checks
// read, and its kIsRate counters divide by the main thread's CPU time otherwise. WallRate
// measures the loop's wall time itself and sets plain counters from it.
#include <benchmark/benchmark.h>

#include <chrono>
#include <string>

namespace otdf::bench {

class WallRate {
 public:
  explicit WallRate(benchmark::State& state) : state_(state), start_(Clock::now()) {}

  // counter = work_per_iteration * iterations / wall seconds of the whole loop
  void set(const std::string& counter, double work_per_iteration) {
    const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
    const double iters = static_cast<double>(state_.iterations());
    state_.counters[counter] = seconds > 0 ? work_per_iteration * iters / seconds : 0.0;
    state_.counters["wall_s_per_iter"] = iters > 0 ? seconds / iters : 0.0;
  }

 private:
  using Clock = std::chrono::steady_clock;
  benchmark::State& state_;
  Clock::time_point start_;
};

}  // namespace otdf::bench
