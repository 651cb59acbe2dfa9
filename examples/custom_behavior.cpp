// Composition example: a user-defined behavior model as OTDF's dataset constraint.
//   * example::KernelBehavior (kernel_behavior.hpp): a conditional kernel density estimate of
//     the target (s, a) pairs with the exact action gradient of log beta(a|s), written against
//     the otdf::behavior::BehaviorModel concept only (Config, the (S, A, max_action, Config,
//     Rng&) constructor, fit, log_prob, save/load) -- no library type knows it;
//   * plugged into OTDF on a TD3+BC backbone: the whole composition is one type alias.
// It checks the model's gradient against finite differences, trains on the toy domains, checks
// that the policy moves toward the goal and that a checkpoint restores the model and the
// policy exactly; exit status 1 if any check fails.
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

#include "kernel_behavior.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/data/features.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/td3bc.hpp"
#include "toy_domains.hpp"

using Agent = otdf::OTDF<otdf::rl::TD3BC<float>, example::KernelBehavior<float>>;  // filter: OTDF top 80 %

namespace {

// max over entries of |analytic - numeric| / (1 + |numeric|) for d log beta / d a (double).
double gradient_error(const otdf::data::TransitionDataset& target) {
  otdf::Rng rng(3);
  example::KernelBehavior<double> m(static_cast<otdf::Index>(target.obs_dim()), static_cast<otdf::Index>(target.act_dim()), 1.0, {}, rng);
  const otdf::RowMatrix<double> s = target.obs().cast<double>(), a = target.act().cast<double>();
  m.fit(s, a, rng);
  otdf::RowMatrix<double> ps = s.topRows(16), pa = a.topRows(16), grad;
  for (otdf::Index i = 0; i < pa.size(); ++i) pa.data()[i] += 0.05 * rng.normal();
  m.log_prob(ps, pa, rng, &grad);
  double worst = 0;
  for (otdf::Index i = 0; i < pa.size(); ++i) {
    const double keep = pa.data()[i], h = 1e-6;
    pa.data()[i] = keep + h;
    const double fp = m.log_prob(ps, pa, rng).sum();
    pa.data()[i] = keep - h;
    const double fm = m.log_prob(ps, pa, rng).sum();
    pa.data()[i] = keep;
    const double num = (fp - fm) / (2 * h);
    worst = std::max(worst, std::abs(grad.data()[i] - num) / (1 + std::abs(num)));
  }
  return worst;
}

}  // namespace

int main(int argc, char** argv) {
  const long long steps = argc > 1 ? std::atoll(argv[1]) : 2000;
  otdf::Rng data_rng(11);
  const auto source = toy::make_dataset(data_rng, 2000, 0.5);  // half of it has the reversed actuator
  const auto target = toy::make_dataset(data_rng, 300, 1.0);
  bool ok = true;

  const double gerr = gradient_error(target);
  std::printf("kernel-density behavior model: d log beta / d a vs central differences, max error %.2e\n", gerr);
  ok = ok && gerr < 1e-6;

  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);
  const auto sc = otdf::ot::deviation_scores(xs, xt, otdf::ot::ScoreOptions{});
  const std::vector<double> scores(sc.score.data(), sc.score.data() + sc.score.size());

  Agent::Config cfg;
  cfg.agent.batch = 64;
  cfg.agent.reg_weight = 0.5;
  cfg.agent.behavior_fit.steps = 100;  // one fit (the model picks its points and bandwidths once)
  cfg.behavior.max_points = 300;
  cfg.backbone.hidden = {64, 2};
  Agent agent(source, target, scores, cfg, /*seed=*/1);
  agent.pretrain_behavior();
  otdf::algo::StepStats last;
  double log_prob = std::numeric_limits<double>::quiet_NaN();  // of the last actor update (every 2nd step)
  for (long long t = 0; t < steps; ++t) {
    last = agent.train_step();
    if (!std::isnan(last.mean_log_prob)) log_prob = last.mean_log_prob;
  }
  std::printf("TD3+BC-OTDF with a kernel-density behavior model (%ld points): %lld steps, critic loss %.4g, "
              "mean log beta(pi(s)|s) %.3f\n",
              static_cast<long>(agent.behavior_model().points()), steps, last.losses.q, log_prob);
  ok = ok && std::isfinite(last.losses.q) && std::isfinite(log_prob);  // the constraint was active

  // The target optimum moves x toward 1: a > 0 left of 1, a < 0 right of it.
  otdf::RowMatrix<float> obs(2, 2);
  obs << -1.0f, 0.0f, 1.8f, 0.0f;
  const otdf::RowMatrix<float> act = agent.policy_action(obs);
  std::printf("policy action at x = -1: %+.3f, at x = 1.8: %+.3f\n", act(0, 0), act(1, 0));
  ok = ok && act(0, 0) > 0 && act(1, 0) < 0;

  // A checkpoint holds the user model's state: a fresh agent (other seed) restores it exactly.
  const auto path = std::filesystem::temp_directory_path() / ("otdf_custom_behavior_" + std::to_string(::getpid()) + ".ckpt");
  agent.save(path);
  Agent resumed(source, target, scores, cfg, /*seed=*/2);
  resumed.load(path);
  std::filesystem::remove(path);
  otdf::Rng unused(0);
  const otdf::RowMatrix<float> s = target.obs().topRows(8), a = target.act().topRows(8);
  const otdf::Vector<float> lp = agent.behavior_model().log_prob(s, a, unused);
  const bool same = resumed.policy_action(obs) == act && resumed.behavior_model().log_prob(s, a, unused) == lp;
  std::printf("checkpoint round trip: %s\n", same ? "identical policy and behavior model" : "DIFFERENT");
  ok = ok && same;

  std::printf(ok ? "ok: custom behavior model inside OTDF\n" : "FAILED\n");
  return ok ? 0 : 1;
}
