#include <benchmark/benchmark.h>

#include <type_traits>
#include <vector>

#include "bench_util.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/core/memory.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"
#include "otdf/core/simd.hpp"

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

// The input check of scoring over MPI (ot::detail::inputs_fingerprint): one pass over the
// features, on one thread; GB/s against core/read_bandwidth says what it costs a rank.
static void BM_core_fingerprint(benchmark::State& state) {
  const std::size_t count = 50'000'000;
  std::vector<double, otdf::HugePageAllocator<double>> buf(count);
  for (std::size_t i = 0; i < count; ++i) buf[i] = 1.0 + 1e-9 * static_cast<double>(i % 1000);
  otdf::bench::WallRate rate(state);
  for (auto _ : state) {
    otdf::Fingerprint64 f;
    f.update(buf.data(), count * sizeof(double));
    benchmark::DoNotOptimize(f.value());
  }
  rate.set("GB_per_s", static_cast<double>(count * sizeof(double)) / 1e9);
}
BENCHMARK(BM_core_fingerprint)->Name("core/fingerprint/400MB")->Unit(benchmark::kMillisecond);

// The machine's FP32 FMA peak, the denominator of GEMM efficiency (docs/performance.md):
// every thread runs independent FMA chains on registers only, with more accumulators than
// FMA latency x ports (24 zmm of AVX-512's 32 registers, 12 ymm of AVX2's 16), so the loop is
// bound by FMA throughput alone. Portable builds: separate multiply and add on 4-float vectors.
namespace {

template <int Bytes>
struct FmaChains {
  using P = otdf::simd::Packet<float, Bytes>;
  using V = typename P::type;
  static constexpr int chains = Bytes == 64 ? 24 : 12;
  static constexpr double flop_per_round = 2.0 * P::size * chains;
  static float run(long rounds, float seed) {
    V acc[chains];
    for (int c = 0; c < chains; ++c) acc[c] = P::set1(seed + 1e-3f * static_cast<float>(c));
    const V x = P::set1(0.999999f), y = P::set1(1e-7f);  // acc -> 0.1: no overflow, no subnormals
    for (long r = 0; r < rounds; ++r) {
#pragma GCC unroll 24
      for (int c = 0; c < chains; ++c) acc[c] = P::fmadd(acc[c], x, y);
    }
    for (int c = 1; c < chains; ++c) acc[0] = P::fmadd(acc[0], x, acc[c]);  // every chain is live
    alignas(64) float out[P::size];
    P::store(out, acc[0]);
    return out[0];
  }
};

struct PortableChains {
  using V = float __attribute__((vector_size(16)));
  static constexpr int chains = 12;
  static constexpr double flop_per_round = 2.0 * 4 * chains;
  static float run(long rounds, float seed) {
    V acc[chains];
    for (int c = 0; c < chains; ++c) acc[c] = V{} + (seed + 1e-3f * static_cast<float>(c));
    const V x = V{} + 0.999999f, y = V{} + 1e-7f;
    for (long r = 0; r < rounds; ++r)
      for (int c = 0; c < chains; ++c) acc[c] = acc[c] * x + y;
    for (int c = 1; c < chains; ++c) acc[0] += acc[c];
    return acc[0][0];
  }
};

using PeakChains = std::conditional_t<otdf::simd::packet_bytes == 64, FmaChains<64>,
                                      std::conditional_t<otdf::simd::packet_bytes == 32, FmaChains<32>, PortableChains>>;

}  // namespace

static void BM_core_fma_peak(benchmark::State& state) {
  const long rounds = 20'000'000;
  const int threads = otdf::resolve_threads(0);
  otdf::bench::WallRate rate(state);
  for (auto _ : state) {
    float sink = 0;
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    sink += PeakChains::run(rounds, 1.0f);
    benchmark::DoNotOptimize(sink);
  }
  rate.set("GFLOP/s", PeakChains::flop_per_round * static_cast<double>(rounds) * threads * 1e-9);
  state.counters["threads"] = threads;
  state.SetLabel(otdf::simd::name(otdf::simd::kernel_isa));
}
BENCHMARK(BM_core_fma_peak)->Name("core/fma_peak/fp32")->Unit(benchmark::kMillisecond);
