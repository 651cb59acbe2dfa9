// main() of otdf_bench: the otdf program's OpenMP setting first (idle threads sleep; see
// otdf::prefer_passive_omp_wait in otdf/core/parallel.hpp), so the benchmarks measure what
// the program runs. Setting OMP_WAIT_POLICY or GOMP_SPINCOUNT yourself keeps your choice
// (e.g. OMP_WAIT_POLICY=ACTIVE for libgomp's spinning barriers).
#include <benchmark/benchmark.h>

#include "otdf/core/parallel.hpp"

int main(int argc, char** argv) {
  otdf::prefer_passive_omp_wait(argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
