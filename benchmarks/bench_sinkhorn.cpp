// Entropic OT as `otdf score` runs it per chunk: build the geometry (cost, max_cost scaling,
// default ε), solve 100 Sinkhorn iterations (threshold 0 is never reached), then the per-row
// reduction Σ_j P_ij·C_ij with the unscaled cost. Only making the input arrays is excluded.
// Inputs: i.i.d. standard normal features from otdf::Rng(seed 7), X first (row-major), then Y
// (benchmarks/compare_pot.py documents the same recipe for POT, using numpy's generator).
#include <benchmark/benchmark.h>

#include "otdf/core/random.hpp"
#include "otdf/ot/sinkhorn.hpp"

namespace {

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
  bool reuse = false;  // steady state of a chunk loop: the kernel buffer of a previous solve is reused
};

template <class S>
void score_chunk(benchmark::State& state, Variant v) {
  const Inputs<S> in(v.n, v.m, v.d);
  SinkhornOptions opt{.threshold = 0.0, .path = v.path, .kernel_memory_budget_bytes = v.kernel_budget,
                      .kernel_precision = v.precision};
  SinkhornWorkspace ws;
  auto solve = [&] {
    const PointCloud<Cosine, S> geom(in.x, in.y, {.storage = v.storage});
    const auto out = sinkhorn(LinearProblem(geom), opt, v.reuse ? &ws : nullptr);
    const auto scores = out.row_transport_cost(CostView::unscaled);
    benchmark::DoNotOptimize(scores.data());
    return out.iterations;
  };
  if (v.reuse) solve();  // the previous chunk (untimed)
  for (auto _ : state) state.counters["iterations"] = solve();
}

void score_double(benchmark::State& state, Variant v) { score_chunk<double>(state, v); }
void score_float(benchmark::State& state, Variant v) { score_chunk<float>(state, v); }

}  // namespace

// The target case (double, all threads, kernel path, K stored in double).
BENCHMARK_CAPTURE(score_double, main, Variant{})
    ->Name("ot/sinkhorn/10000x5000x40")  // no UseRealTime: it would append "/real_time" to the name
    ->Unit(benchmark::kMillisecond);
// K stored in float (half the memory traffic per iteration; plan within ~1e-7 relative).
BENCHMARK_CAPTURE(score_double, f32kernel, Variant{.precision = KernelPrecision::single})
    ->Name("ot/sinkhorn_f32kernel/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
// Chunk-loop steady state: the kernel buffer of the previous chunk is reused (no fresh pages).
BENCHMARK_CAPTURE(score_double, reuse, Variant{.reuse = true})
    ->Name("ot/sinkhorn_reuse/10000x5000x40")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(score_double, reuse_f32kernel, Variant{.precision = KernelPrecision::single, .reuse = true})
    ->Name("ot/sinkhorn_reuse_f32kernel/10000x5000x40")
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
