// OTDF scoring through the same entry point `otdf score` uses (otdf::ot::deviation_scores):
// 100000 Gaussian source rows in 10 chunks of 10000, each solved against 5000 target rows,
// d = 40, cosine cost, max_cost scaling, default epsilon, exactly 100 Sinkhorn iterations.
#include <benchmark/benchmark.h>

#include "bench_util.hpp"
#include "otdf/core/random.hpp"
#include "otdf/ot/deviation_scores.hpp"

namespace {

otdf::RowMatrix<double> gaussian_features(Eigen::Index n, Eigen::Index d, std::uint64_t seed) {
  otdf::Rng rng(seed);
  otdf::RowMatrix<double> x(n, d);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
  return x;
}

void BM_score_chunked(benchmark::State& state) {
  constexpr Eigen::Index n = 100000, m = 5000;
  const auto xs = gaussian_features(n, 40, 1);
  const auto xt = gaussian_features(m, 40, 2);
  otdf::ot::ScoreOptions opt;  // official defaults: max_cost, 0.05 x mean
  opt.chunk = 10000;
  // cosine, 100 iterations; threshold 0: never stop early, exactly 100 iterations per chunk
  const otdf::ot::Sinkhorn solver({.threshold = 0.0, .max_iterations = 100});
  otdf::bench::WallRate rate(state);  // a wall-clock rate (kIsRate would divide by the main thread's CPU time)
  for (auto _ : state) {
    auto r = otdf::ot::deviation_scores(xs, xt, otdf::ot::Cosine{}, solver, opt);
    benchmark::DoNotOptimize(r.score.data());
  }
  rate.set("source_rows_per_s", static_cast<double>(n));
}

}  // namespace

// No Args/Iterations/UseRealTime: they would append suffixes to the contract name. The
// reported "Time" is wall-clock; one iteration runs since a solve exceeds the minimum time.
BENCHMARK(BM_score_chunked)->Name("ot/score_chunked/100000x5000x40")->Unit(benchmark::kSecond);
