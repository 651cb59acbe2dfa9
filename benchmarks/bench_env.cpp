// MuJoCo harness: env step overhead over a bare mj_step frame-skip loop (target <= 5%),
// and a 10-episode evaluation with a 256-256 MLP policy.
#ifdef OTDF_HAVE_MUJOCO
#include <benchmark/benchmark.h>

#include <vector>

#include "otdf/core/parallel.hpp"
#include "otdf/env/env.hpp"

namespace {

using namespace otdf::env;
using otdf::RowMatrix;

constexpr int kEpisode = 1000;

std::vector<Eigen::VectorXd> action_bank(int act_dim) {
  otdf::Rng rng(77);
  std::vector<Eigen::VectorXd> bank(kEpisode, Eigen::VectorXd(act_dim));
  for (auto& a : bank)
    for (int i = 0; i < act_dim; ++i) a[i] = rng.uniform(-1, 1);
  return bank;
}

// One env step per iteration; an episode restarts (same reset state) every 1000 steps.
void BM_env_step(benchmark::State& state) {
  GymEnv env(Robot::halfcheetah);
  const auto bank = action_bank(env.act_dim());
  int t = 0;
  for (auto _ : state) {
    if (t == 0) {
      otdf::Rng rng(1);
      env.reset(rng);
    }
    const StepResult r = env.step(bank[t]);
    benchmark::DoNotOptimize(r.reward);
    t = (t + 1) % kEpisode;
  }
}
BENCHMARK(BM_env_step)->Name("env/step/halfcheetah")->Unit(benchmark::kMillisecond);

// The baseline: the same states and actions with bare mj_step calls.
void BM_mj_step_raw(benchmark::State& state) {
  GymEnv env(Robot::halfcheetah);
  otdf::Rng rng(1);
  env.reset(rng);
  const mjModel* m = env.model();
  const std::vector<double> qpos0(env.data()->qpos, env.data()->qpos + m->nq);
  const std::vector<double> qvel0(env.data()->qvel, env.data()->qvel + m->nv);
  mjData* d = mj_makeData(m);
  const auto bank = action_bank(m->nu);
  int t = 0;
  for (auto _ : state) {
    if (t == 0) {
      mj_resetData(m, d);
      for (int i = 0; i < m->nq; ++i) d->qpos[i] = qpos0[static_cast<std::size_t>(i)];
      for (int i = 0; i < m->nv; ++i) d->qvel[i] = qvel0[static_cast<std::size_t>(i)];
      mj_forward(m, d);
    }
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = bank[static_cast<std::size_t>(t)][i];
    for (int k = 0; k < 5; ++k) mj_step(m, d);
    benchmark::DoNotOptimize(d->qpos[0]);
    t = (t + 1) % kEpisode;
  }
  mj_deleteData(d);
}
BENCHMARK(BM_mj_step_raw)->Name("env/mj_step_raw/halfcheetah")->Unit(benchmark::kMillisecond);

// Self-contained deterministic MLP policy obs -> 256 -> 256 -> act (ReLU, tanh output).
struct Mlp {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Mat w1, w2, w3;
  Eigen::RowVectorXd b1, b2, b3;
  Mlp(int in, int out, otdf::Rng& rng) {
    auto init = [&](Mat& w, Eigen::RowVectorXd& b, int r, int c) {
      w.resize(r, c);
      b = Eigen::RowVectorXd::Zero(c);
      const double s = 1.0 / std::sqrt(static_cast<double>(r));
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = rng.uniform(-s, s);
    };
    init(w1, b1, in, 256);
    init(w2, b2, 256, 256);
    init(w3, b3, 256, out);
  }
  Mat operator()(const RowMatrix<double>& x) const {
    const otdf::ThreadScope serial(1);  // a 10-row batch is too small for a parallel GEMM
    Mat h1 = ((x * w1).rowwise() + b1).cwiseMax(0.0);
    Mat h2 = ((h1 * w2).rowwise() + b2).cwiseMax(0.0);
    return ((h2 * w3).rowwise() + b3).array().tanh().matrix();
  }
};

void BM_eval_10_episodes(benchmark::State& state) {
  const GymEnv env(Robot::halfcheetah);
  otdf::Rng rng(3);
  const Mlp policy(env.obs_dim(), env.act_dim(), rng);
  const otdf::Rng seed(9);
  for (auto _ : state) {
    const EvalResult r = evaluate(env, policy, Domain::source, 10, seed, 0);
    benchmark::DoNotOptimize(r.mean_return);
  }
}
BENCHMARK(BM_eval_10_episodes)->Name("env/eval_10_episodes/halfcheetah")->Unit(benchmark::kMillisecond);

}  // namespace
#endif
