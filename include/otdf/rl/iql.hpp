#pragma once
// Implicit Q-Learning exactly as the official OTDF code runs it (algorithms.md §2.3):
//   1. V step:  u = min(Qbar1, Qbar2)(s, a) - V(s);  L_V = mean |tau - 1[u < 0]| u^2;
//               the advantage A = u (V before its step) is kept for the policy.
//   2. Q step:  y = r + gamma * not_done * V(s') with the UPDATED V;
//               L_Q = mean(w (Q1 - y)^2) + mean(w (Q2 - y)^2)  (a sum, one shared Adam).
//   3. Polyak:  Qbar <- tau Q + (1 - tau) Qbar, every step.
//   4. Policy:  e_i = min(exp(temp * A_i), 100) (detached), bc_i = ||max_action tanh(mu(s_i)) - a_i||^2,
//               L_pi = mean(e) * mean_i bc_i + extra(s, pi~(s))          (ActorWeighting::batch_mean)
//               (the official `torch.mean(exp_adv * bc_loss)` broadcasts (N,1) x (N,) to N x N,
//               which is exactly this: uniform behaviour cloning scaled by one number per batch),
//               or L_pi = mean_i e_i bc_i + extra      (ActorWeighting::per_sample: the IQL paper's AWR);
//               pi~: reparameterized tanh-Gaussian sample. Adam step, then one cosine LR step with
//               horizon max_steps (official max_step = 1e6, independent of the run length).
// Differences from CORL's IQL (average of the two Q losses, V(s') before the V step, a
// state-independent Gaussian actor) are listed in docs/algorithms.md.
#include <algorithm>
#include <cmath>
#include <array>
#include <string>
#include <string_view>

#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/rl/actor_weighting.hpp"
#include "otdf/rl/backbone.hpp"

namespace otdf::rl {

using otdf::to_string;
// "unknown actor_weighting 'x' (expected batch_mean or per_sample)" otherwise.
inline ActorWeighting parse_actor_weighting(std::string_view s) { return parse_enum<ActorWeighting>(s); }

struct IqlConfig {
  double actor_lr = 3e-4;
  double value_lr = 3e-4;
  double q_lr = 3e-4;
  double gamma = 0.99;
  double tau = 0.005;          // Polyak rate of the target Qs
  double expectile = 0.7;      // lam
  double temperature = 3.0;    // AWR inverse temperature (temp)
  double exp_adv_max = 100.0;  // clamp of exp(temp * A)
  long long max_steps = 1000000;  // cosine LR horizon T_max (official max_step), not the run length
  ActorWeighting actor_weighting = ActorWeighting::batch_mean;  // the official code's form
  nn::HiddenLayers hidden{256, 2};
};

template <class T = float>
class IQL : public nn::StateCheckpoint<IQL<T>> {
 public:
  using Scalar = T;
  using Config = IqlConfig;

  IQL(Index state_dim, Index action_dim, T max_action, const Config& cfg, Rng& rng)
      : cfg_(cfg), S_(state_dim), A_(action_dim),
        actor_(state_dim, action_dim, max_action, rng, cfg.hidden),
        q_(state_dim, action_dim, rng, cfg.hidden),
        q_target_(state_dim, action_dim, rng, cfg.hidden),
        v_(state_dim, rng, cfg.hidden),
        actor_opt_(actor_.parameters(), nn::AdamConfig{cfg.actor_lr}),
        q_opt_(q_.parameters(), nn::AdamConfig{cfg.q_lr}),
        v_opt_(v_.parameters(), nn::AdamConfig{cfg.value_lr}),
        schedule_(cfg.actor_lr, cfg.max_steps),
        polyak_{q_target_.parameters(), q_.parameters()} {
    detail::require(cfg.gamma >= 0 && cfg.gamma <= 1 && cfg.tau >= 0 && cfg.tau <= 1 && cfg.expectile > 0 &&
                        cfg.expectile < 1 && cfg.exp_adv_max > 0,
                    "IQL: invalid config");
    nn::copy_values(q_target_.parameters(), q_.parameters());  // the target is a copy at construction
  }
  IQL(const IQL&) = delete;  // optimizers hold views of the weights
  IQL& operator=(const IQL&) = delete;

  [[nodiscard]] const Config& config() const { return cfg_; }
  [[nodiscard]] long long steps() const { return steps_; }

  template <ActorLossTerm<T> X = NoActorTerm>
  StepLosses train_step(const MixedBatch<T>& b, Rng& rng, X&& extra = {}) {
    b.check(S_, A_, "IQL::train_step");
    StepLosses out;
    v_opt_.zero_grad();
    out.v = static_cast<double>(value_loss(b));
    v_opt_.step();

    q_opt_.zero_grad();
    out.q = static_cast<double>(q_loss(b));
    out.mean_q = static_cast<double>(q1_mean_);
    q_opt_.step();

    polyak_.update(static_cast<T>(cfg_.tau));

    actor_opt_.zero_grad();
    T extra_value = 0;
    out.actor = static_cast<double>(actor_loss(b, advantage_, rng, extra, &extra_value));
    if (extra.active()) out.actor_extra = static_cast<double>(extra_value);
    actor_opt_.step();
    schedule_.step(actor_opt_);
    ++steps_;
    return out;
  }

  // ---- the three losses (each zero-free: accumulates into its network's gradients) -----
  // Expectile loss of V on the target-Q minimum; keeps the advantage u for the policy.
  T value_loss(const MixedBatch<T>& b) {
    const RowMatrix<T>& tq = q_target_.min(b.states, b.actions);
    const RowMatrix<T>& v = v_.forward(b.states);
    otdf::ensure_shape(advantage_, b.rows(), 1);
    advantage_ = tq - v;
    const T l = loss::expectile(advantage_, static_cast<T>(cfg_.expectile), grad_);
    v_.backward(grad_);
    return l;
  }

  // Weighted Q loss to r + gamma * not_done * V(s') (V as it is now: after its step).
  T q_loss(const MixedBatch<T>& b) {
    const RowMatrix<T>& vn = v_.forward(b.next_states);
    otdf::ensure_shape(target_, b.rows(), 1);
    target_ = (b.rewards.array() + static_cast<T>(cfg_.gamma) * b.not_done.array() * vn.col(0).array()).matrix();
    T l = 0;
    for (auto* q : {&q_.q1, &q_.q2}) {
      const RowMatrix<T>& qv = q->forward(b.states, b.actions);
      if (q == &q_.q1) q1_mean_ = qv.mean();
      l += loss::weighted_mse(qv, target_, b.weights, grad_);
      q->backward(grad_);
    }
    return l;
  }

  // Exp-advantage-weighted BC on tanh(mean) (weights per ActorWeighting) plus the extra term
  // at the reparameterized sample.
  template <ActorLossTerm<T> X>
  T actor_loss(const MixedBatch<T>& b, const Vector<T>& adv, Rng& rng, X& extra, T* extra_value = nullptr) {
    actor_.forward(b.states);
    otdf::ensure_shape(exp_adv_, b.rows(), 1);
    const T temp = static_cast<T>(cfg_.temperature), cap = static_cast<T>(cfg_.exp_adv_max);
    exp_adv_ = (temp * adv.array()).exp().min(cap).matrix();
    if (cfg_.actor_weighting == ActorWeighting::batch_mean) exp_adv_.setConstant(exp_adv_.mean());
    T l = actor_.add_bc_loss(b.actions, exp_adv_);
    if (extra.active()) {
      const RowMatrix<T>& a = actor_.sample(rng);
      const T e = extra(b.states, a, extra_grad_);
      actor_.add_grad_sample(extra_grad_);
      l += e;
      if (extra_value) *extra_value = e;
    }
    actor_.backward();
    return l;
  }

  // Deterministic action max_action * tanh(mean(s)).
  const RowMatrix<T>& act(const ConstMatrixRef<T>& obs) { return actor_.forward(obs); }

  // ---- state -----------------------------------------------------------------------------
  // The checkpointed state (save/load via nn::StateCheckpoint): f(key suffix, part).
  template <class F>
  void visit_state(F&& f) {
    f(".actor", actor_);
    f(".q", q_);
    f(".q_target", q_target_);
    f(".v", v_);
    f(".actor_adam", actor_opt_);
    f(".q_adam", q_opt_);
    f(".v_adam", v_opt_);
    f(".actor_cosine", schedule_);
    f(".steps", steps_);
  }

  nn::TanhGaussianPolicy<T>& actor() { return actor_; }
  nn::TwinQ<T>& q() { return q_; }
  nn::TwinQ<T>& q_target() { return q_target_; }
  nn::ValueNetwork<T>& v() { return v_; }
  [[nodiscard]] double actor_lr() const { return actor_opt_.lr(); }
  [[nodiscard]] const nn::Adam<T>& actor_optimizer() const { return actor_opt_; }
  [[nodiscard]] const nn::Adam<T>& q_optimizer() const { return q_opt_; }
  [[nodiscard]] const nn::Adam<T>& v_optimizer() const { return v_opt_; }
  [[nodiscard]] const Vector<T>& advantage() const { return advantage_; }
  // Every trainable tensor (for determinism checks and tests).
  nn::ParameterList<T> parameters() {
    return nn::concat(nn::concat(nn::prefixed(actor_.parameters(), "actor"), nn::prefixed(q_.parameters(), "q")),
                      nn::prefixed(v_.parameters(), "v"));
  }

 private:
  Config cfg_;
  Index S_, A_;
  nn::TanhGaussianPolicy<T> actor_;
  nn::TwinQ<T> q_, q_target_;
  nn::ValueNetwork<T> v_;
  nn::Adam<T> actor_opt_, q_opt_, v_opt_;
  nn::CosineAnnealingLR schedule_;
  PolyakPair<T> polyak_;
  long long steps_ = 0;
  T q1_mean_ = 0;
  Vector<T> advantage_, target_, exp_adv_;
  RowMatrix<T> grad_, extra_grad_;
};

}  // namespace otdf::rl
