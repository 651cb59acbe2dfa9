// One full training step of each agent, through the same code the trainer runs
// (OTDF<Backbone, CVAE>::train_step: sampling, filter, batch assembly, backbone step with the
// dataset constraint), at the official HalfCheetah shapes: state 17, action 6, batch
// 128 source + 128 target, xi 0.8 (230 rows), hidden 256, CVAE hidden 750, M = 10.
// The behavior model is not pre-trained (its cost does not depend on its weights).
#include <benchmark/benchmark.h>

#include "bench_util.hpp"

#include <xtensor/xbuilder.hpp>

#include "bench_data.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/rl/iql.hpp"
#if __has_include("otdf/rl/td3bc.hpp")
#include "otdf/rl/td3bc.hpp"
#endif
#if __has_include("otdf/rl/cql.hpp")
#include "otdf/rl/cql.hpp"
#endif

namespace {

constexpr std::size_t S = 17, A = 6;

using otdf::bench::random_dataset;

const otdf::data::TransitionDataset& source_data() {
  static const auto d = random_dataset(20000, 1);
  return d;
}
const otdf::data::TransitionDataset& target_data() {
  static const auto d = random_dataset(5000, 2);
  return d;
}
std::vector<double> random_scores(std::size_t n) {
  otdf::Rng rng(3);
  std::vector<double> s(n);
  for (auto& x : s) x = rng.uniform(-1, 0);
  return s;
}

// FLOPs of a forward pass through in -> h (x layers) -> out for `rows` rows; a backward
// with weight and input gradients costs about twice as much.
double mlp_flop(double rows, double in, double out, double h = 256, int hidden_layers = 2) {
  return 2.0 * rows * (in * h + (hidden_layers - 1) * h * h + h * out);
}
double cvae_logprob_grad_flop(double rows) {
  const double L = 2 * A, H = 750, N = rows * 10;
  return 2.0 * rows * ((S + A) * H + H * H + 2 * H * L) * 2 + 2.0 * N * ((S + L) * H + H * H + H * A) * 2;
}
// IQL at `rows` rows: target twin Q, V fwd+bwd, V(s'), Q fwd+bwd x2, actor fwd+bwd.
double iql_flop(double rows) {
  const double q = mlp_flop(rows, S + A, 1), v = mlp_flop(rows, S, 1), pi = mlp_flop(rows, S, 2 * A);
  return 2 * q + 3 * v + v + 2 * 3 * q + 3 * pi;
}

// Rates from the loop's wall time (the step is multi-threaded).
void report(otdf::bench::WallRate& wall, benchmark::State& state, double flop) {
  wall.set("steps/s", 1.0);
  wall.set("GFLOP/s", flop * 1e-9);
  state.counters["GFLOP"] = flop * 1e-9;
}

template <class Agent>
void run_agent(benchmark::State& state, typename Agent::Config cfg, double flop) {
  const auto& src = source_data();
  Agent agent(src, target_data(), random_scores(src.size()), cfg, 7);
  for (int warm = 0; warm < 2; ++warm) agent.train_step();  // workspaces reach their shapes
  otdf::bench::WallRate wall(state);
  for (auto _ : state) {
    auto st = agent.train_step();
    benchmark::DoNotOptimize(st);
  }
  report(wall, state, flop);
}

void BM_otdf_iql_step(benchmark::State& state) {
  using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>>;
  run_agent<Agent>(state, {}, iql_flop(230) + cvae_logprob_grad_flop(230));
}
BENCHMARK(BM_otdf_iql_step)->Name("algo/otdf_iql_step/halfcheetah")->Unit(benchmark::kMillisecond);

// The same step without the dataset constraint (reg_weight 0): the backbone's share.
void BM_iql_step(benchmark::State& state) {
  using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>>;
  Agent::Config c;
  c.agent.reg_weight = 0;
  run_agent<Agent>(state, c, iql_flop(230));
}
BENCHMARK(BM_iql_step)->Name("algo/iql_step/halfcheetah")->Unit(benchmark::kMillisecond);

#if __has_include("otdf/rl/td3bc.hpp")
void BM_td3bc_step(benchmark::State& state) {
  using Agent = otdf::OTDF<otdf::rl::TD3BC<float>, otdf::behavior::CVAE<float>>;
  Agent::Config c;
  c.agent.reg_weight = 0;
  // critic: target actor + 2 target Qs, 2 Qs fwd+bwd; actor (every 2nd step): actor fwd+bwd,
  // Q1 fwd + input gradient
  const double q = mlp_flop(230, S + A, 1), pi = mlp_flop(230, S, A);
  run_agent<Agent>(state, c, pi + 2 * q + 2 * 3 * q + 0.5 * (3 * pi + 2 * q));
}
BENCHMARK(BM_td3bc_step)->Name("algo/td3bc_step/halfcheetah")->Unit(benchmark::kMillisecond);
#endif

#if __has_include("otdf/rl/cql.hpp")
void BM_cql_step(benchmark::State& state) {
  using Agent = otdf::OTDF<otdf::rl::CQL<float>, otdf::behavior::CVAE<float>>;
  Agent::Config c;
  c.agent.reg_weight = 0;
  // 3 hidden layers: policy fwd+bwd, Qs at pi(s) fwd + input grad, policy at s' and on 2 x 10
  // repeated states, target Qs at s', Qs fwd+bwd on the data and on 30 actions per state.
  const double q = mlp_flop(230, S + A, 1, 256, 3), pi = mlp_flop(230, S, 2 * A, 256, 3);
  run_agent<Agent>(state, c, 3 * pi + 2 * 2 * q + pi + 20 * pi + 2 * q + 2 * 3 * q + 2 * 3 * 30 * q);
}
BENCHMARK(BM_cql_step)->Name("algo/cql_step/halfcheetah")->Unit(benchmark::kMillisecond);
#endif

}  // namespace
