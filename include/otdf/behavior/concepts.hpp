#pragma once
// What a behavior model must provide to serve as the OTDF policy constraint log beta_hat(a|s):
// pre-training on a (target) dataset and a per-sample log-likelihood with its exact gradient
// with respect to the action (the policy's sampled action is differentiated through it), built
// like an rl::Backbone from (state_dim, action_dim, max_action, Config, Rng&).
#include <concepts>
#include <functional>
#include <string>

#include "otdf/core/random.hpp"
#include "otdf/core/eigen.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace otdf::behavior {

// Pre-training schedule (OTDF: 10^4 steps, Adam 1e-3, batch 128, uniform with replacement).
struct FitConfig {
  long long steps = 10000;
  Eigen::Index batch = 128;
  double lr = 1e-3;
  bool progress = false;  // progress bar on stderr
  // Called after every step with its index (from 0) and its loss (before the step's update),
  // e.g. to trace pre-training; the model's last batch is readable from it at that point.
  std::function<void(long long step, double loss)> on_step;
};

struct FitResult {
  double final_loss = 0;  // mean training loss over the last min(100, steps) steps
  long long steps = 0;
};

// How a model is built and configured (the same form as rl::Backbone):
//   typename M::Config; M(state_dim, action_dim, max_action, const Config&, Rng&)
//   (models that do not need max_action ignore it).
// fit(states, actions, rng, cfg): train on the rows of (states, actions).
// log_prob(states, actions, rng, d_actions): per-row log-likelihood (B); when d_actions is
// not null it receives d log_prob_i / d a_i (B x A). Stochastic estimators draw from rng.
// save(ck, prefix) / load(ck, prefix): the model's complete state in a checkpoint (a run
// resumes without pre-training again), under keys that start with prefix.
template <class M>
concept BehaviorModel =
    requires(M m, const M cm, ConstMatrixRef<typename M::Scalar> x, Rng& rng, RowMatrix<typename M::Scalar>* grad,
             FitConfig cfg, nn::Checkpoint& ck, const nn::Checkpoint& cck, const std::string& prefix) {
      typename M::Scalar;
      typename M::Config;
      requires std::default_initializable<typename M::Config>;  // OTDF's config holds one
      requires std::constructible_from<M, Index, Index, typename M::Scalar, const typename M::Config&, Rng&>;
      { cm.state_dim() } -> std::convertible_to<Index>;
      { cm.action_dim() } -> std::convertible_to<Index>;
      { m.fit(x, x, rng, cfg) } -> std::same_as<FitResult>;
      { m.log_prob(x, x, rng, grad) } -> std::convertible_to<const Vector<typename M::Scalar>&>;
      m.save(ck, prefix);
      m.load(cck, prefix);
    };

}  // namespace otdf::behavior
