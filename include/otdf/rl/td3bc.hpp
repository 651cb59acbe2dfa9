#pragma once
// TD3+BC (Fujimoto & Gu 2021) as CORL's td3_bc.py (algorithms.md §3.2), with the weighted
// critic loss and the extra actor term OTDF needs:
//   critic (every step): a' = clip(pi'(s') + clip(0.2 max_a N(0, 1), +-0.5 max_a), +-max_a),
//            y = r + gamma not_done min(Q1', Q2')(s', a'),
//            L = mean(w (Q1 - y)^2) + mean(w (Q2 - y)^2)   (each critic its own Adam);
//   actor (every 2nd step): lambda = alpha / mean|Q1(s, pi(s))| (detached),
//            L = -lambda mean Q1(s, pi(s)) + mean over B x A of (pi(s) - a)^2 + extra(s, pi(s)),
//            then Polyak updates of both critic targets and the actor target.
#include <algorithm>
#include <cmath>
#include <string>

#include "otdf/core/error.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/rl/backbone.hpp"

namespace otdf::rl {

struct Td3bcConfig {
  double actor_lr = 3e-4;
  double critic_lr = 3e-4;
  double gamma = 0.99;
  double tau = 0.005;
  double alpha = 2.5;          // BC trade-off (lambda = alpha / mean |Q|)
  double policy_noise = 0.2;   // times max_action
  double noise_clip = 0.5;     // times max_action
  int policy_freq = 2;         // actor and target updates every policy_freq steps
  nn::HiddenLayers hidden{256, 2};
};

template <class T = float>
class TD3BC : public nn::StateCheckpoint<TD3BC<T>> {
 public:
  using Scalar = T;
  using Config = Td3bcConfig;

  TD3BC(Index state_dim, Index action_dim, T max_action, const Config& cfg, Rng& rng)
      : cfg_(cfg), S_(state_dim), A_(action_dim), max_action_(max_action),
        actor_(state_dim, action_dim, max_action, rng, cfg.hidden),
        actor_target_(state_dim, action_dim, max_action, rng, cfg.hidden),
        q1_(state_dim, action_dim, rng, cfg.hidden),
        q2_(state_dim, action_dim, rng, cfg.hidden),
        q1_target_(state_dim, action_dim, rng, cfg.hidden),
        q2_target_(state_dim, action_dim, rng, cfg.hidden),
        actor_opt_(actor_.parameters(), nn::AdamConfig{cfg.actor_lr}),
        q1_opt_(q1_.parameters(), nn::AdamConfig{cfg.critic_lr}),
        q2_opt_(q2_.parameters(), nn::AdamConfig{cfg.critic_lr}),
        polyak_{{actor_target_.parameters(), actor_.parameters()},
                {q1_target_.parameters(), q1_.parameters()},
                {q2_target_.parameters(), q2_.parameters()}} {
    detail::require(cfg.policy_freq >= 1 && cfg.alpha >= 0 && cfg.policy_noise >= 0 && cfg.noise_clip >= 0,
                    "TD3BC: invalid config");
    for (const auto& p : polyak_) nn::copy_values(p.target, p.source);
  }
  TD3BC(const TD3BC&) = delete;
  TD3BC& operator=(const TD3BC&) = delete;

  [[nodiscard]] const Config& config() const { return cfg_; }
  [[nodiscard]] long long steps() const { return steps_; }

  template <ActorLossTerm<T> X = NoActorTerm>
  StepLosses train_step(const MixedBatch<T>& b, Rng& rng, X&& extra = {}) {
    b.check(S_, A_, "TD3BC::train_step");
    ++steps_;
    StepLosses out;
    q1_opt_.zero_grad();
    q2_opt_.zero_grad();
    draw_target_noise(b.rows(), b.actions.cols(), rng);
    out.q = static_cast<double>(critic_loss(b, noise_));
    out.mean_q = static_cast<double>(q1_mean_);
    q1_opt_.step();
    q2_opt_.step();
    if (steps_ % cfg_.policy_freq == 0) {
      actor_opt_.zero_grad();
      T extra_value = 0;
      out.actor = static_cast<double>(actor_loss(b, extra, &extra_value));
      if (extra.active()) out.actor_extra = static_cast<double>(extra_value);
      actor_opt_.step();
      for (const auto& p : polyak_) p.update(static_cast<T>(cfg_.tau));
    }
    return out;
  }

  // Clipped target-policy noise, B x A, row by row from rng.
  void draw_target_noise(Index rows, Index action_dim, Rng& rng) {
    otdf::ensure_shape(noise_, rows, action_dim);
    const double clip = cfg_.noise_clip * static_cast<double>(max_action_);
    for (Index i = 0; i < noise_.size(); ++i)
      noise_.data()[i] =
          static_cast<T>(std::clamp(rng.normal() * cfg_.policy_noise * static_cast<double>(max_action_), -clip, clip));
  }

  // Weighted twin-critic loss with the given target-policy noise; accumulates its gradients.
  T critic_loss(const MixedBatch<T>& b, const RowMatrix<T>& noise) {
    const RowMatrix<T>& an = actor_target_.forward(b.next_states);
    otdf::ensure_shape(next_action_, an.rows(), an.cols());
    next_action_ = (an + noise).cwiseMax(-max_action_).cwiseMin(max_action_);
    const RowMatrix<T>& t1 = q1_target_.forward(b.next_states, next_action_);
    otdf::ensure_shape(target_, b.rows(), 1);
    target_ = t1.col(0);
    const RowMatrix<T>& t2 = q2_target_.forward(b.next_states, next_action_);
    target_ = (b.rewards.array() + static_cast<T>(cfg_.gamma) * b.not_done.array() *
                                       target_.array().min(t2.col(0).array()))
                  .matrix();
    T l = 0;
    for (auto* q : {&q1_, &q2_}) {
      const RowMatrix<T>& qv = q->forward(b.states, b.actions);
      if (q == &q1_) q1_mean_ = qv.mean();
      l += loss::weighted_mse(qv, target_, b.weights, grad_);
      q->backward(grad_);
    }
    return l;
  }

  // -lambda mean Q1(s, pi(s)) + BC mean squared error + extra; accumulates the actor's
  // gradients. lambda is detached; a positive `fixed_lambda` replaces it (gradient checks).
  template <ActorLossTerm<T> X>
  T actor_loss(const MixedBatch<T>& b, X& extra, T* extra_value = nullptr, T fixed_lambda = 0) {
    const Index B = b.rows(), A = b.actions.cols();
    const RowMatrix<T>& pi = actor_.forward(b.states);
    q1_.set_frozen(true);
    const RowMatrix<T>& q = q1_.forward(b.states, pi);
    const T mean_q = q.mean();
    const T lambda = fixed_lambda > 0 ? fixed_lambda : static_cast<T>(cfg_.alpha) / q.cwiseAbs().mean();
    otdf::ensure_shape(grad_, B, 1);
    grad_.setConstant(-lambda / static_cast<T>(B));
    const RowMatrix<T>& dq_da = *q1_.backward(grad_, true);
    q1_.set_frozen(false);
    otdf::ensure_shape(d_action_, B, A);
    d_action_ = dq_da + (T(2) / static_cast<T>(B * A)) * (pi - b.actions);
    T l = -lambda * mean_q + (pi - b.actions).squaredNorm() / static_cast<T>(B * A);
    if (extra.active()) {
      const T e = extra(b.states, pi, extra_grad_);
      d_action_ += extra_grad_;
      l += e;
      if (extra_value) *extra_value = e;
    }
    actor_.backward(d_action_);
    return l;
  }

  const RowMatrix<T>& act(const ConstMatrixRef<T>& obs) { return actor_.forward(obs); }
  [[nodiscard]] const RowMatrix<T>& target_noise() const { return noise_; }

  // The checkpointed state (save/load via nn::StateCheckpoint): f(key suffix, part).
  template <class F>
  void visit_state(F&& f) {
    f(".actor", actor_);
    f(".actor_target", actor_target_);
    f(".q1", q1_);
    f(".q2", q2_);
    f(".q1_target", q1_target_);
    f(".q2_target", q2_target_);
    f(".actor_adam", actor_opt_);
    f(".q1_adam", q1_opt_);
    f(".q2_adam", q2_opt_);
    f(".steps", steps_);
  }

  nn::DeterministicActor<T>& actor() { return actor_; }
  nn::QNetwork<T>& q1() { return q1_; }
  nn::QNetwork<T>& q2() { return q2_; }
  nn::ParameterList<T> parameters() {
    return nn::concat(nn::concat(nn::prefixed(actor_.parameters(), "actor"), nn::prefixed(q1_.parameters(), "q1")),
                      nn::prefixed(q2_.parameters(), "q2"));
  }

 private:
  Config cfg_;
  Index S_, A_;
  T max_action_;
  nn::DeterministicActor<T> actor_, actor_target_;
  nn::QNetwork<T> q1_, q2_, q1_target_, q2_target_;
  nn::Adam<T> actor_opt_, q1_opt_, q2_opt_;
  PolyakPair<T> polyak_[3];
  long long steps_ = 0;
  T q1_mean_ = 0;
  Vector<T> target_;
  RowMatrix<T> noise_, next_action_, grad_, d_action_, extra_grad_;
};

}  // namespace otdf::rl
