// Composition example: swap the offline-RL backbone and the OT problem.
//   * scores from an UNBALANCED problem (relaxed marginals, KL weights as ott-jax taus; the same
//     Sinkhorn solver object solves it) instead of the balanced problem of the official OTDF;
//   * OTDF on a TD3+BC backbone instead of IQL: only the first template argument changes.
// Any type satisfying otdf::rl::Backbone (weighted mixed batch in, an extra actor-loss term
// hook, save/load) can be used the same way.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "otdf/algo/otdf.hpp"
#include "otdf/data/features.hpp"
#include "otdf/ot/problem.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/td3bc.hpp"
#include "toy_domains.hpp"

using Agent = otdf::algo::OTDF<otdf::rl::TD3BC<float>, otdf::behavior::CVAE<float>>;
static_assert(otdf::rl::Backbone<otdf::rl::TD3BC<float>>);

int main(int argc, char** argv) {
  const long long steps = argc > 1 ? std::atoll(argv[1]) : 2000;
  otdf::Rng data_rng(11);
  const auto source = toy::make_dataset(data_rng, 2000, 0.5);
  const auto target = toy::make_dataset(data_rng, 300, 1.0);

  // 1. the solver: unbalanced Sinkhorn on the same features
  otdf::ot::ScoreOptions opt;
  // unbalanced: the default Sinkhorn solver on problems with tau_a, tau_b < 1
  opt.epsilon = 0.01;  // absolute, on the max-scaled cost
  opt.tau_a = otdf::ot::tau_from_kl_weight(0.05, 0.01);
  opt.tau_b = otdf::ot::tau_from_kl_weight(0.5, 0.01);
  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);
  const auto scores = otdf::ot::deviation_scores(xs, xt, opt);
  std::vector<double> s(scores.score.data(), scores.score.data() + scores.score.size());

  // 2. the backbone: TD3+BC (small networks for the example)
  Agent::Config cfg;
  cfg.agent.batch = 64;
  cfg.agent.reg_weight = 0.1;
  cfg.agent.behavior_fit.steps = 300;
  cfg.behavior.hidden = 64;
  cfg.backbone.hidden = {64, 2};
  Agent agent(source, target, std::move(s), cfg, /*seed=*/1);
  agent.pretrain_behavior();
  otdf::algo::StepStats last;
  for (long long t = 0; t < steps; ++t) last = agent.train_step();
  std::printf("TD3+BC-OTDF with unbalanced-OT scores: %lld steps, critic loss %.4g, %ld of %ld source rows kept per batch\n",
              steps, last.losses.q, static_cast<long>(last.source_kept), static_cast<long>(cfg.agent.batch));

  // The target optimum moves x toward 1: a > 0 left of 1, a < 0 right of it.
  otdf::RowMatrix<float> obs(2, 2);
  obs << -1.0f, 0.0f, 1.8f, 0.0f;
  const auto& act = agent.policy_action(obs);
  std::printf("policy action at x = -1: %+.3f, at x = 1.8: %+.3f\n", act(0, 0), act(1, 0));
  return std::isfinite(last.losses.q) ? 0 : 1;
}
