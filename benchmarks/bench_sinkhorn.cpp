// Entropic OT as `otdf score` runs it per chunk: build the geometry (cost, max_cost scaling,
// default ε), solve 100 Sinkhorn iterations (threshold 0 is never reached), then the per-row
// reduction Σ_j P_ij·C_ij with the unscaled cost. Only making the input arrays is excluded.
// Inputs: i.i.d. standard normal features from otdf::Rng(seed 7), X first (row-major), then Y
// (benchmarks/compare_pot.py documents the same recipe for POT, using numpy's generator).
//
// The contract case runs the very function `otdf score` calls for each chunk
// (ot::detail::score_chunk) with one Sinkhorn solver object (and so one kernel buffer) kept
// across iterations, as otdf score keeps it across chunks: the steady state of scoring a large
// source. `_cold` variants give every solve a fresh solver (a first solve pays the OS page
// faults of the n·m kernel).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <type_traits>
#include <vector>

#include "bench_util.hpp"
#include "otdf/core/memory.hpp"
#include "otdf/core/random.hpp"
#include "otdf/core/simd.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/ot/sinkhorn.hpp"

namespace {

using namespace otdf;
using namespace otdf::ot;

template <class S>
struct Inputs {
  RowMatrix<S> x, y;
  Inputs(Index n, Index m, Index d) : x(n, d), y(m, d) {
    otdf::Rng rng(7);
    for (Index i = 0; i < x.size(); ++i) x.data()[i] = static_cast<S>(rng.normal());
    for (Index i = 0; i < y.size(); ++i) y.data()[i] = static_cast<S>(rng.normal());
  }
};

struct Variant {
  Index n = 10000, m = 5000, d = 40;
  Storage storage = Storage::online;  // the kernel path keeps K; the geometry needs no C̃
  SinkhornPath path = SinkhornPath::automatic;
  KernelPrecision precision = KernelPrecision::scalar;
  std::size_t kernel_budget = std::size_t(2) << 30;
};

// Variants through the solver API directly (fresh kernel buffer per solve).
template <class S>
void solve_variant(benchmark::State& state, Variant v) {
  const Inputs<S> in(v.n, v.m, v.d);
  // as otdf score's sinkhorn_chunk sets them (row_costs: the score from the stored kernel)
  SinkhornOptions opt{.threshold = 0.0, .path = v.path, .kernel_memory_budget_bytes = v.kernel_budget,
                      .kernel_precision = v.precision, .row_costs = true};
  for (auto _ : state) {
    const PointCloud<Cosine, S> geom(in.x, in.y, {.storage = v.storage});
    const auto out = sinkhorn(LinearProblem(geom), opt);
    const auto scores = out.row_transport_cost(CostView::unscaled);
    benchmark::DoNotOptimize(scores.data());
    state.counters["iterations"] = out.iterations;
  }
}

void score_double(benchmark::State& state, Variant v) { solve_variant<double>(state, v); }
void score_float(benchmark::State& state, Variant v) { solve_variant<float>(state, v); }

// One chunk of `otdf score` (10000 source rows against 5000 target rows), official defaults.
// iterations = 20: the `_20iter` variants, whose difference to the full solve splits it into
// per-sweep and per-solve time (benchmarks/efficiency.py).
void otdf_score_chunk(benchmark::State& state, bool cold, KernelPrecision precision, int iterations = 100) {
  const Inputs<double> in(10000, 5000, 40);
  ScoreOptions opt;  // max_cost, ε = 0.05 · mean(C̃)
  opt.chunk = 10000;
  const Cosine cost;
  // 100 iterations (threshold 0 is never reached), otdf score's Sinkhorn otherwise
  Sinkhorn kept({.threshold = 0.0, .max_iterations = iterations, .kernel_precision = precision});
  Eigen::VectorXd score(in.x.rows());
  auto solve = [&] {
    Sinkhorn fresh(kept.options());
    return otdf::ot::detail::score_chunk(in.x, 0, in.x.rows(), in.y, cost, cold ? fresh : kept, opt, score).iterations;
  };
  if (!cold) solve();  // the previous chunk (untimed)
  for (auto _ : state) {
    state.counters["iterations"] = solve();
    benchmark::DoNotOptimize(score.data());
  }
}

#ifdef OTDF_SIMD_KERNELS
// One stored-kernel sweep (10000 x 5000 K) split into its two phases, on one thread, with the
// solver's own kernels (ot::detail::SimdSweep) and block structure: `dots` streams K from
// memory for the row dot products, `column_update` streams it for the column accumulation
// alone, `fused` is the solver's sweep (dots of 4 rows from memory, then their column update
// from L2; on a float K in float arithmetic, column updates of SimdSweep::single_rows rows). Against core/read_bandwidth/400MB at OMP_NUM_THREADS=1 they show what caps the
// sweep (docs/performance.md, "Fourth round").
enum class Phase { fused, dots, column_update };
using SweepKernels = otdf::ot::detail::SimdSweep<otdf::simd::packet_bytes>;

// The two steps out of line, as in the solver's sweep: inlined into this loop with its phase
// branches, GCC spilled the dot-product accumulators to the stack.
template <class KS>
[[gnu::noinline]] void row_dots(const KS* const (&rows)[4], const float* vf, const double* v, Index m, double (&d)[4]) {
  SweepKernels::row_dots(rows, vf, v, 2.0, m, std::is_same_v<KS, float>, d);
}
template <class KS, int R>
[[gnu::noinline]] void column_update(const KS* const (&rows)[R], const double (&u)[R], double* acc, Index m, bool first) {
  SweepKernels::column_update(rows, u, acc, m, std::is_same_v<KS, float>, first);
}

template <class KS>
void sweep_phase(benchmark::State& state, Phase phase) {
  constexpr Index n = 10000, m = 5000, block = 64;
  constexpr Index ld = otdf::ot::detail::kernel_row_stride<KS>(m);  // the solver's row stride
  constexpr int R = std::is_same_v<KS, float> ? SweepKernels::single_rows : 4;  // rows per column update
  std::vector<KS, HugePageAllocator<KS>> kernel(static_cast<std::size_t>(n * ld));
  otdf::Rng rng(3);
  for (auto& k : kernel) k = static_cast<KS>(rng.uniform(0.01, 1.0));
  std::vector<double> v(m, 1.0), u(n, 1.0), parts(static_cast<std::size_t>((n + block - 1) / block * m));
  std::vector<float> vf(m, 0.5f);
  otdf::bench::WallRate rate(state);
  for (auto _ : state) {
    for (Index r0 = 0; r0 < n; r0 += block) {
      double* acc = parts.data() + r0 / block * m;
      for (Index i = r0; i + R <= std::min(n, r0 + block); i += R) {
        const KS* rows[R];
        for (int r = 0; r < R; ++r) rows[r] = kernel.data() + (i + r) * ld;
        double* ui = u.data() + i;
        for (int q0 = 0; q0 < R && phase != Phase::column_update; q0 += 4) {
          const KS* const four[4] = {rows[q0], rows[q0 + 1], rows[q0 + 2], rows[q0 + 3]};
          double d[4];
          row_dots(four, vf.data(), v.data(), m, d);
          for (int q = 0; q < 4; ++q) ui[q0 + q] = 1.0 / d[q];
        }
        if (phase == Phase::dots) continue;
        double ur[R];
        for (int r = 0; r < R; ++r) ur[r] = ui[r];
        column_update(rows, ur, acc, m, i == r0);
      }
    }
    benchmark::DoNotOptimize(u.data());
    benchmark::DoNotOptimize(parts.data());
  }
  rate.set("GB_per_s", static_cast<double>(n * m * sizeof(KS)) / 1e9);
}
void sweep_phase_double(benchmark::State& state, Phase phase) { sweep_phase<double>(state, phase); }
void sweep_phase_float(benchmark::State& state, Phase phase) { sweep_phase<float>(state, phase); }
#endif

}  // namespace

#ifdef OTDF_SIMD_KERNELS
BENCHMARK_CAPTURE(sweep_phase_double, fused, Phase::fused)->Name("ot/sweep_phase/fused")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_phase_double, dots, Phase::dots)->Name("ot/sweep_phase/dots")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_phase_double, column_update, Phase::column_update)
    ->Name("ot/sweep_phase/column_update")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sweep_phase_float, fused_f32, Phase::fused)->Name("ot/sweep_phase/fused_f32")->Unit(benchmark::kMillisecond);
#endif

// The contract case: double, all threads, K stored in double, otdf score's chunk steady state.
BENCHMARK_CAPTURE(otdf_score_chunk, main, false, KernelPrecision::scalar)
    ->Name("ot/sinkhorn/10000x5000x40")  // no UseRealTime: it would append "/real_time" to the name
    ->Unit(benchmark::kMillisecond);
// A fresh kernel buffer for every solve (one 10000-row call of otdf score).
BENCHMARK_CAPTURE(otdf_score_chunk, cold, true, KernelPrecision::scalar)
    ->Name("ot/sinkhorn_cold/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// K stored in float (half the memory traffic per iteration; plan within ~1e-7 relative).
BENCHMARK_CAPTURE(otdf_score_chunk, f32kernel, false, KernelPrecision::single)
    ->Name("ot/sinkhorn_f32kernel/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(otdf_score_chunk, cold_f32kernel, true, KernelPrecision::single)
    ->Name("ot/sinkhorn_cold_f32kernel/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// The same chunks with 20 iterations (21 sweeps): 80 sweeps fewer than the full solve, so the
// difference gives the time of a steady-state sweep and the rest what a solve costs besides
// its sweeps (cost passes, kernel fill, row costs). Not 1 iteration: the first sweeps after
// the fill are slower than the steady state.
BENCHMARK_CAPTURE(otdf_score_chunk, main_20iter, false, KernelPrecision::scalar, 20)
    ->Name("ot/sinkhorn_20iter/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(otdf_score_chunk, f32kernel_20iter, false, KernelPrecision::single, 20)
    ->Name("ot/sinkhorn_f32kernel_20iter/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// Dense geometry (C̃ stored as well as K).
BENCHMARK_CAPTURE(score_double, dense, Variant{.storage = Storage::dense})
    ->Name("ot/sinkhorn_dense/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// Float compute type.
BENCHMARK_CAPTURE(score_float, float, Variant{})
    ->Name("ot/sinkhorn_float/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// Log-domain path on the stored C̃ (two exp per entry and iteration).
BENCHMARK_CAPTURE(score_double, log, Variant{.storage = Storage::dense, .path = SinkhornPath::log})
    ->Name("ot/sinkhorn_log/10000x5000x40")->Iterations(1)
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// Fully matrix-free: neither C̃ nor K stored, kernel blocks recomputed (GEMM + exp) every iteration.
BENCHMARK_CAPTURE(score_double, online, Variant{.kernel_budget = 0})
    ->Name("ot/sinkhorn_online/10000x5000x40")->Iterations(1)
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(score_double, small, Variant{.n = 2000, .m = 1000})
    ->Name("ot/sinkhorn/2000x1000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
