// Neural-network layer speed: the machine's GEMM peak, the CVAE dataset log-likelihood with
// its action gradient (the dominant cost of an OTDF step), and an MLP training step.
#include <benchmark/benchmark.h>

#include "bench_util.hpp"

#include "otdf/behavior/cvae.hpp"
#include "otdf/core/random.hpp"
#include "otdf/core/gemm.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/nn/optim.hpp"

namespace {

using otdf::RowMatrix;

RowMatrix<float> random_matrix(Eigen::Index r, Eigen::Index c, otdf::Rng& rng, double lo = -1, double hi = 1) {
  RowMatrix<float> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(lo, hi));
  return m;
}

// GFLOP/s from the loop's wall time (all threads work; the main thread's CPU time would not do).
void set_gflops(otdf::bench::WallRate& wall, benchmark::State& state, double flop_per_iteration) {
  wall.set("GFLOP/s", flop_per_iteration * 1e-9);
  state.counters["GFLOP"] = flop_per_iteration * 1e-9;
}

// C = A B^T with A 2300 x 750, B 750 x 750 (the layout of a Linear forward), all threads,
// through nn::gemm as the layers call it (the kernel path is the context's kernel_isa; compare
// with core/fma_peak/fp32).
void BM_gemm_probe(benchmark::State& state) {
  otdf::Rng rng(1);
  const RowMatrix<float> a = random_matrix(2300, 750, rng), b = random_matrix(750, 750, rng);
  RowMatrix<float> c(2300, 750);
  otdf::nn::GemmContext<float> ctx;
  otdf::bench::WallRate wall(state);
  for (auto _ : state) {
    otdf::nn::gemm(ctx, otdf::nn::operand<float>(a), otdf::nn::operand<float>(b).transposed(), c, false);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  set_gflops(wall, state, 2.0 * 2300 * 750 * 750);
}
BENCHMARK(BM_gemm_probe)->Name("nn/gemm_probe/2300x750x750")->Unit(benchmark::kMillisecond);

// dataset_prob + d/da for 230 (s, a) pairs, M = 10, HalfCheetah dims (17, 6).
void BM_cvae_logprob_grad(benchmark::State& state) {
  otdf::Rng rng(2);
  const Eigen::Index B = 230, S = 17, A = 6;
  otdf::behavior::CVAE<float> cvae(S, A, 1.0f, {}, rng);
  const RowMatrix<float> s = random_matrix(B, S, rng), a = random_matrix(B, A, rng, -0.9, 0.9);
  RowMatrix<float> da;
  otdf::bench::WallRate wall(state);
  for (auto _ : state) {
    benchmark::DoNotOptimize(cvae.log_prob(s, a, rng, &da).data());
    benchmark::ClobberMemory();
  }
  const double L = 2 * A, H = 750, N = B * 10;
  const double encoder = 2.0 * B * ((S + A) * H + H * H + 2 * H * L) * 2;  // forward + input gradient
  const double decoder = 2.0 * N * ((S + L) * H + H * H + H * A) * 2;
  set_gflops(wall, state, encoder + decoder);
}
BENCHMARK(BM_cvae_logprob_grad)->Name("nn/cvae_logprob_grad/230x10")->Unit(benchmark::kMillisecond);

// Forward + backward (weight gradients) + Adam of a 256 -> 256 -> 256 -> 256 MLP, batch 256.
void BM_mlp_train_step(benchmark::State& state) {
  otdf::Rng rng(3);
  otdf::nn::MLP<float> net({256, 256, 256, 256}, rng);
  otdf::nn::Adam<float> opt(net.parameters(), otdf::nn::AdamConfig{3e-4});
  const RowMatrix<float> x = random_matrix(256, 256, rng);
  RowMatrix<float> dy(256, 256);
  otdf::bench::WallRate wall(state);
  for (auto _ : state) {
    const RowMatrix<float>& y = net.forward(x);
    dy = y * (2.0f / static_cast<float>(y.size()));  // d mean(y^2) / dy
    opt.zero_grad();
    net.backward(dy);
    opt.step();
    benchmark::ClobberMemory();
  }
  // 3 forward GEMMs, 3 weight-gradient GEMMs, 2 input-gradient GEMMs.
  set_gflops(wall, state, 8 * 2.0 * 256 * 256 * 256);
}
BENCHMARK(BM_mlp_train_step)->Name("nn/mlp_train_step/256x256x256")->Unit(benchmark::kMillisecond);

}  // namespace
