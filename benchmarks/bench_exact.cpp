// Exact OT (network simplex) on OTDF-shaped inputs: Gaussian features, cosine cost scaled by
// its maximum, uniform marginals. One iteration = building the cost matrix + one full solve,
// the same work benchmarks/compare_pot_emd.py times for POT's ot.emd.
#include <benchmark/benchmark.h>

#include "otdf/core/random.hpp"
#include "otdf/ot/network_simplex.hpp"

namespace {

using otdf::RowMatrix;

RowMatrix<double> gaussian_features(otdf::Rng& rng, Eigen::Index rows, Eigen::Index dim) {
  RowMatrix<double> x(rows, dim);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index k = 0; k < dim; ++k) x(i, k) = rng.normal();
  return x;
}

// C = 1 - <x, y> / (|x| |y|), divided by max C: one GEMM on L2-normalised rows.
RowMatrix<double> scaled_cosine_cost(const RowMatrix<double>& x, const RowMatrix<double>& y) {
  const RowMatrix<double> xn = x.rowwise().normalized(), yn = y.rowwise().normalized();
  RowMatrix<double> c(x.rows(), y.rows());
  c.noalias() = -xn * yn.transpose();
  c.array() += 1.0;
  c /= c.maxCoeff();
  return c;
}

template <Eigen::Index n, Eigen::Index m, Eigen::Index d>
void BM_ot_exact(benchmark::State& state) {
  otdf::Rng rng(42);
  const RowMatrix<double> x = gaussian_features(rng, n, d), y = gaussian_features(rng, m, d);
  const Eigen::VectorXd a = Eigen::VectorXd::Constant(n, 1.0 / static_cast<double>(n));
  const Eigen::VectorXd b = Eigen::VectorXd::Constant(m, 1.0 / static_cast<double>(m));
  double pivots = 0.0, cost = 0.0;
  for (auto _ : state) {
    const RowMatrix<double> c = scaled_cosine_cost(x, y);
    const auto out = otdf::ot::solve_exact(c, a, b);
    if (!out.converged()) state.SkipWithError("exact solver did not reach optimality");
    pivots = static_cast<double>(out.iterations);
    cost = out.cost;
    benchmark::DoNotOptimize(out.plan.data());
  }
  state.counters["pivots"] = pivots;
  state.counters["cost"] = cost;
}

}  // namespace

BENCHMARK(BM_ot_exact<2000, 1000, 40>)->Name("ot/exact/2000x1000x40")->Unit(benchmark::kMillisecond);
// 5e7 arcs: slow, so a single iteration; run it explicitly with --benchmark_filter.
BENCHMARK(BM_ot_exact<10000, 5000, 40>)
    ->Name("ot/exact/10000x5000x40")
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
