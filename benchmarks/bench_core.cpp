#include <benchmark/benchmark.h>

#include "otdf/core/random.hpp"

// Cost of the generators every sampler in the library draws from.
static void BM_core_rng_normal(benchmark::State& state) {
  otdf::Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(rng.normal());
}
BENCHMARK(BM_core_rng_normal)->Name("core/rng_normal");
