// Online SAC speed: one full update (critics, policy, temperature, Polyak target) on a
// batch of 256 with 2 x 256 hidden layers and HalfCheetah dimensions (17 -> 6), one thread.
#include <benchmark/benchmark.h>

#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"
#include "otdf/rl/sac.hpp"

namespace {

void BM_sac_update(benchmark::State& state) {
  const Eigen::Index B = 256, S = 17, A = 6;
  const otdf::ThreadScope threads(1);
  otdf::Rng rng(1);
  otdf::rl::Sac<float> agent(S, A, 1.0f, rng);
  otdf::rl::OnlineBuffer replay({static_cast<int>(S), static_cast<int>(A), 0, 0});
  std::vector<float> o(S), a(A), n(S);
  for (int i = 0; i < 10000; ++i) {
    for (auto& x : o) x = static_cast<float>(rng.normal());
    for (auto& x : a) x = static_cast<float>(rng.uniform(-1, 1));
    for (auto& x : n) x = static_cast<float>(rng.normal());
    replay.add(o.data(), a.data(), static_cast<float>(rng.normal()), n.data(), false, false, 0.0f);
  }
  otdf::rl::TransitionBatch<float> batch;
  for (auto _ : state) {
    replay.sample(B, rng, batch);
    const auto st = agent.update(batch, rng);
    benchmark::DoNotOptimize(st.q_loss);
  }
  state.counters["updates/s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_sac_update)->Name("rl/sac_update/256")->Unit(benchmark::kMillisecond);

}  // namespace
