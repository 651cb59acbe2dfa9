// Using the library on your own data, without MuJoCo and without files: build
// TransitionDatasets from in-memory arrays (here: a toy problem; any (N x d) arrays work,
// e.g. loaded from CSV or .npy with xtensor's xt::load_csv / xt::load_npy), score the source
// transitions with OT, train OTDF and IQL* on IQL, and evaluate both policies with your own
// simulator of the target domain.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/data/features.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/iql.hpp"
#include "toy_domains.hpp"

// One agent type for both runs: the preset rule variant holds OTDF's rule or IQL*'s KeepAll.
using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;

// Mean return over 20 episodes of 30 steps in the TARGET dynamics (x' = x + 0.1 a).
double target_return(Agent& agent, std::uint64_t seed) {
  otdf::Rng rng(seed);
  otdf::RowMatrix<float> obs(20, 2);
  for (int i = 0; i < 20; ++i) obs(i, 0) = static_cast<float>(rng.uniform(-2, 2)), obs(i, 1) = 0.0f;
  double total = 0;
  for (int t = 0; t < 30; ++t) {
    const otdf::RowMatrix<float> a = agent.policy_action(obs);
    for (int i = 0; i < 20; ++i) {
      obs(i, 0) += 0.1f * a(i, 0);
      total += toy::reward(obs(i, 0));
    }
  }
  return total / 20;
}

int main(int argc, char** argv) {
  const long long steps = argc > 1 ? std::atoll(argv[1]) : 3000;
  otdf::Rng rng(5);
  const auto source = toy::make_dataset(rng, 4000, 0.3);  // 70 % of the source has the wrong dynamics
  const auto target = toy::make_dataset(rng, 200, 1.0);   // a little target data

  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);
  const auto sc = otdf::ot::deviation_scores(xs, xt, otdf::ot::ScoreOptions{});
  const std::vector<double> scores(sc.score.data(), sc.score.data() + sc.score.size());

  for (const auto algo : {otdf::algo::Algo::iql_star, otdf::algo::Algo::otdf}) {
    Agent::Config cfg;
    cfg.rule = otdf::algo::preset_rule(algo);
    cfg.agent.batch = 64;
    cfg.agent.reg_weight = 0.5;
    cfg.agent.behavior_fit.steps = 500;
    cfg.behavior.hidden = 64;
    cfg.backbone.hidden = {64, 2};
    Agent agent(source, target, scores, cfg, /*seed=*/2);
    agent.pretrain_behavior();
    for (long long t = 0; t < steps; ++t) (void)agent.train_step();
    const double ret = target_return(agent, 99);
    std::printf("%-8s: mean target return %.3f over 20 episodes (%lld steps)\n", otdf::algo::to_string(algo), ret, steps);
    if (!std::isfinite(ret)) return 1;
  }
  return 0;
}
