// main() of otdf_bench: the otdf program's OpenMP setting first (idle threads sleep; see
// otdf::prefer_passive_omp_wait in otdf/core/parallel.hpp), so the benchmarks measure what
// the program runs, and the build information as benchmark context. Setting OMP_WAIT_POLICY or GOMP_SPINCOUNT yourself keeps your choice
// (e.g. OMP_WAIT_POLICY=ACTIVE for libgomp's spinning barriers).
#include <benchmark/benchmark.h>

#include "otdf/core/build_info.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/simd.hpp"

int main(int argc, char** argv) {
  otdf::prefer_passive_omp_wait(argv);
  // What the numbers were computed with (the "context" of the JSON output): the build fields
  // every run records, and the ISA path of the hand-written kernels (GEMM, Sinkhorn sweeps).
  for (const auto& [key, value] : otdf::build_info_fields()) benchmark::AddCustomContext(key, value);
  benchmark::AddCustomContext("kernel_isa", otdf::simd::name(otdf::simd::kernel_isa));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
