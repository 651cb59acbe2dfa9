#include <benchmark/benchmark.h>

#include <vector>

#include "bench_util.hpp"
#include "otdf/core/memory.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"

// Cost of the generators every sampler in the library draws from.
static void BM_core_rng_normal(benchmark::State& state) {
  otdf::Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(rng.normal());
}
BENCHMARK(BM_core_rng_normal)->Name("core/rng_normal");

// The roofline of the stored-kernel Sinkhorn: one sweep reads the n·m kernel once, so
// 101 sweeps over a 10000 x 5000 double kernel cannot beat 101 x 400 MB / (this rate).
// Reads 400 MB (already touched, huge-page backed like the kernel) with all threads.
static void BM_core_read_bandwidth(benchmark::State& state) {
  const std::size_t count = 50'000'000;
  std::vector<double, otdf::HugePageAllocator<double>> buf(count);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < count; ++i) buf[i] = 1.0 + 1e-9 * static_cast<double>(i % 1000);
  const double* p = buf.data();
  otdf::bench::WallRate rate(state);
  for (auto _ : state) {
    double total = 0;
    // vectorised per-thread sums: the adds never limit the read rate
#pragma omp parallel for simd schedule(static) reduction(+ : total)
    for (std::size_t i = 0; i < count; ++i) total += p[i];
    benchmark::DoNotOptimize(total);
  }
  rate.set("GB_per_s", static_cast<double>(count * sizeof(double)) / 1e9);
}
BENCHMARK(BM_core_read_bandwidth)->Name("core/read_bandwidth/400MB")->Unit(benchmark::kMillisecond);
