// Using the library on your own data, without MuJoCo and without files: build
// TransitionDatasets from in-memory arrays (here: a toy problem; any (N x d) arrays work,
// e.g. loaded from CSV or .npy with xtensor's xt::load_csv / xt::load_npy), score the source
// transitions with OT, train IQL (target data only), IQL* (all data) and OTDF on IQL, and
// evaluate the policies with your own simulator of the target domain.
//
// Two choices make the toy meaningful, and are the ones to think about on your own data:
//  * the cost: on [x, y, a, x', y'] the reversed actuator moves x' by 0.1 of a feature range of
//    4, which the default cosine cost does not see (its top 80 % hold as many reversed rows as
//    the data). A cost that measures the dynamics residual (metric_cost.hpp) does;
//  * the actor weighting: with random behaviour actions, the official OTDF form
//    (ActorWeighting::batch_mean: one exp-advantage number per batch) is behaviour cloning of
//    random actions; per-sample weights (the IQL paper's form) let the critic steer the actor.
// Prints each policy's mean return and its actions at three states, next to the zero-action
// and the optimal policy; exit status 0 when OTDF beats doing nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "metric_cost.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/data/features.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/iql.hpp"
#include "toy_domains.hpp"

// One agent type for every run: the preset rule variant holds OTDF's rule or IQL*'s KeepAll.
using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
using Policy = std::function<otdf::RowMatrix<float>(const otdf::RowMatrix<float>&)>;

// Mean return over 20 episodes of 30 steps in the TARGET dynamics (x' = x + 0.1 a).
double target_return(const Policy& policy, std::uint64_t seed) {
  otdf::Rng rng(seed);
  otdf::RowMatrix<float> obs(20, 2);
  for (int i = 0; i < 20; ++i) obs(i, 0) = static_cast<float>(rng.uniform(-2, 2)), obs(i, 1) = 0.0f;
  double total = 0;
  for (int t = 0; t < 30; ++t) {
    const otdf::RowMatrix<float> a = policy(obs);
    for (int i = 0; i < 20; ++i) {
      obs(i, 0) += 0.1f * std::clamp(a(i, 0), -1.0f, 1.0f);
      total += toy::reward(obs(i, 0));
    }
  }
  return total / 20;
}

void report(const char* name, const Policy& policy) {
  otdf::RowMatrix<float> probe(3, 2);
  probe << -1.0f, 0.0f, 0.5f, 0.0f, 1.8f, 0.0f;
  const otdf::RowMatrix<float> a = policy(probe);
  std::printf("%-8s: mean target return %8.3f over 20 episodes; a(x=-1) %+.2f  a(x=0.5) %+.2f  a(x=1.8) %+.2f\n", name,
              target_return(policy, 99), a(0, 0), a(1, 0), a(2, 0));
}

int main(int argc, char** argv) {
  const long long steps = argc > 1 ? std::atoll(argv[1]) : 3000;
  otdf::Rng rng(5);
  const auto source = toy::make_dataset(rng, 4000, 0.3);  // 70 % of the source has the wrong dynamics
  const auto target = toy::make_dataset(rng, 200, 1.0);   // a little target data

  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);
  const auto sc = otdf::ot::deviation_scores(xs, xt, MetricSqEuclidean(toy::dynamics_metric()), otdf::ot::Sinkhorn{},
                                             otdf::ot::ScoreOptions{});
  const std::vector<double> scores(sc.score.data(), sc.score.data() + sc.score.size());

  const auto sign_policy = [](float gain) {  // a = clamp(gain (1 - x)): gain 0 = do nothing, large = optimal
    return [gain](const otdf::RowMatrix<float>& obs) {
      return otdf::RowMatrix<float>((gain * (1.0f - obs.col(0).array())).max(-1.0f).min(1.0f).matrix());
    };
  };
  report("zero", sign_policy(0.0f));
  report("optimal", sign_policy(1e3f));
  double otdf_return = NAN, zero_return = target_return(sign_policy(0.0f), 99);
  for (const auto algo : {otdf::algo::Algo::iql, otdf::algo::Algo::iql_star, otdf::algo::Algo::otdf}) {
    Agent::Config cfg;
    cfg.rule = otdf::algo::preset_rule(algo);
    cfg.agent.batch = 64;
    cfg.agent.reg_weight = 0.5;
    cfg.agent.behavior_fit.steps = 500;
    cfg.behavior.hidden = 64;
    cfg.backbone.hidden = {64, 2};
    cfg.backbone.actor_weighting = otdf::rl::ActorWeighting::per_sample;  // see the header comment
    Agent agent(source, target, scores, cfg, /*seed=*/2);
    agent.pretrain_behavior();
    for (long long t = 0; t < steps; ++t) (void)agent.train_step();
    const Policy policy = [&agent](const otdf::RowMatrix<float>& obs) { return otdf::RowMatrix<float>(agent.policy_action(obs)); };
    report(otdf::algo::to_string(algo), policy);
    if (algo == otdf::algo::Algo::otdf) otdf_return = target_return(policy, 99);
  }
  const bool ok = std::isfinite(otdf_return) && otdf_return > zero_return;
  std::printf("%s (%lld steps)\n", ok ? "ok: OTDF beats the zero-action policy" : "unexpected: OTDF does not beat doing nothing",
              steps);
  return ok ? 0 : 1;
}
