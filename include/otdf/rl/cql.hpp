#pragma once
// CQL(H) on SAC as CORL's cql.py (algorithms.md §3.3), with the weighted Bellman loss and the
// extra actor term OTDF needs. Per step, in CORL's order:
//   1. alpha:  pi~ ~ pi(.|s) (reparameterized), L_alpha = -mean(log_alpha (log pi~ + H_target)),
//              H_target = -action_dim; alpha = exp(log_alpha) before its step;
//   2. policy: L_pi = mean(alpha log pi~ - min(Q1, Q2)(s, pi~)) + extra(s, pi~);
//   3. critic (samples from the actor before its step): a' ~ pi(.|s'), y = r + gamma not_done min(Q1', Q2')(s', a') (no entropy backup),
//              L = sum_j [mean(w (Q_j - y)^2) + alpha_cql mean_i(lse_i^j - Q_j(s_i, a_i))],
//              lse_i^j = logsumexp over 3 x n_actions entries, all evaluated at s_i:
//                Q_j(s_i, u) - log(0.5^A)        u ~ U[-1, 1]^A,
//                Q_j(s_i, a~) - log pi(a~|s'_i)  a~ ~ pi(.|s'_i),
//                Q_j(s_i, a~) - log pi(a~|s_i)   a~ ~ pi(.|s_i)   (actions, log-probs detached);
//   4. Polyak update of both critic targets (tau 5e-3), every step.
// Differences from CORL (documented in docs/algorithms.md): PyTorch default initialization
// instead of orthogonal init, and log_std taken directly from the head (no learnable
// multiplier/offset).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "otdf/core/error.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/rl/backbone.hpp"

namespace otdf::rl {

struct CqlConfig {
  double policy_lr = 3e-5;
  double q_lr = 3e-4;
  std::optional<double> alpha_lr;  // unset: policy_lr, as CORL's alpha optimizer
  double gamma = 0.99;
  double tau = 5e-3;
  double cql_alpha = 10.0;    // penalty weight (OTDF rebuttal / CORL medium configs)
  int n_actions = 10;         // sampled actions per source (random, pi(s), pi(s'))
  double cql_temp = 1.0;
  bool auto_alpha = true;     // automatic entropy tuning
  double target_entropy = 0;  // 0: -action_dim
  nn::HiddenLayers hidden{256, 3};
};

template <class T = float>
class CQL : public nn::StateCheckpoint<CQL<T>> {
 public:
  using Scalar = T;
  using Config = CqlConfig;

  CQL(Index state_dim, Index action_dim, T max_action, const Config& cfg, Rng& rng)
      : cfg_(cfg), S_(state_dim), A_(action_dim),
        actor_(state_dim, action_dim, max_action, rng, cfg.hidden),
        q_(state_dim, action_dim, rng, cfg.hidden),
        q_target_(state_dim, action_dim, rng, cfg.hidden),
        actor_opt_(actor_.parameters(), nn::AdamConfig{cfg.policy_lr}),
        q_opt_(q_.parameters(), nn::AdamConfig{cfg.q_lr}),
        alpha_opt_(nn::ParameterList<T>{{"log_alpha", &log_alpha_, &log_alpha_grad_, 1, 1}},
                   nn::AdamConfig{cfg.alpha_lr.value_or(cfg.policy_lr)}),
        polyak_{q_target_.parameters(), q_.parameters()} {
    detail::require(cfg.n_actions >= 1 && cfg.cql_temp > 0 && cfg.cql_alpha >= 0, "CQL: invalid config");
    detail::require(cfg.alpha_lr.value_or(cfg.policy_lr) > 0, "CQL: alpha_lr must be > 0");
    nn::copy_values(q_target_.parameters(), q_.parameters());
  }
  CQL(const CQL&) = delete;
  CQL& operator=(const CQL&) = delete;

  [[nodiscard]] const Config& config() const { return cfg_; }
  [[nodiscard]] long long steps() const { return steps_; }
  [[nodiscard]] T alpha() const { return cfg_.auto_alpha ? std::exp(log_alpha_) : T(1); }
  [[nodiscard]] T target_entropy() const {
    return cfg_.target_entropy != 0 ? static_cast<T>(cfg_.target_entropy) : -static_cast<T>(A_);
  }

  template <ActorLossTerm<T> X = NoActorTerm>
  StepLosses train_step(const MixedBatch<T>& b, Rng& rng, X&& extra = {}) {
    b.check(S_, A_, "CQL::train_step");
    StepLosses out;
    const T alpha_now = alpha();
    actor_opt_.zero_grad();
    T extra_value = 0;
    out.actor = static_cast<double>(actor_loss(b, alpha_now, rng, extra, &extra_value));
    if (extra.active()) out.actor_extra = static_cast<double>(extra_value);
    out.alpha = static_cast<double>(alpha_now);
    if (cfg_.auto_alpha) {  // uses the log-probs of the policy step's sample
      log_alpha_grad_ = 0;
      out.alpha_loss = static_cast<double>(alpha_loss(logp_));
      alpha_opt_.step();
    }
    // The critic's samples come from the actor before its update: CORL computes every loss
    // first and then steps the optimizers.
    draw_critic_samples(b, rng);
    actor_opt_.step();

    q_opt_.zero_grad();
    T penalty = 0;
    out.q = static_cast<double>(critic_loss(b, &penalty));
    out.cql_penalty = static_cast<double>(penalty);
    out.mean_q = static_cast<double>(q1_mean_);
    q_opt_.step();
    polyak_.update(static_cast<T>(cfg_.tau));
    ++steps_;
    return out;
  }

  // -mean(log_alpha (log pi + H_target)); adds d/d log_alpha.
  T alpha_loss(const Vector<T>& logp) {
    const T m = (logp.array() + target_entropy()).mean();
    log_alpha_grad_ += -m;
    return -log_alpha_ * m;
  }

  // mean(alpha log pi~ - min Q(s, pi~)) + extra(s, pi~); keeps log pi~ for the alpha loss.
  template <ActorLossTerm<T> X>
  T actor_loss(const MixedBatch<T>& b, T alpha, Rng& rng, X& extra, T* extra_value = nullptr) {
    const Index B = b.rows();
    actor_.forward(b.states);
    const RowMatrix<T>& a = actor_.sample(rng);
    logp_ = actor_.log_prob();
    q_.q1.set_frozen(true);
    q_.q2.set_frozen(true);
    const RowMatrix<T>& q1 = q_.q1.forward(b.states, a);  // q1 and q2 have separate workspaces
    const RowMatrix<T>& q2 = q_.q2.forward(b.states, a);
    otdf::ensure_shape(dq1_, B, 1);
    otdf::ensure_shape(dq2_, B, 1);
    T min_sum = 0;
    for (Index i = 0; i < B; ++i) {
      const bool first = q1(i, 0) <= q2(i, 0);
      min_sum += first ? q1(i, 0) : q2(i, 0);
      dq1_(i, 0) = first ? -T(1) / static_cast<T>(B) : T(0);
      dq2_(i, 0) = first ? T(0) : -T(1) / static_cast<T>(B);
    }
    otdf::ensure_shape(d_action_, B, A_);
    d_action_ = *q_.q1.backward(dq1_, true);
    d_action_ += *q_.q2.backward(dq2_, true);
    q_.q1.set_frozen(false);
    q_.q2.set_frozen(false);
    T l = alpha * logp_.mean() - min_sum / static_cast<T>(B);
    if (extra.active()) {
      const T e = extra(b.states, a, extra_grad_);
      d_action_ += extra_grad_;
      l += e;
      if (extra_value) *extra_value = e;
    }
    actor_.add_grad_sample(d_action_);
    otdf::ensure_shape(dlogp_, B, 1);
    dlogp_.setConstant(alpha / static_cast<T>(B));
    actor_.add_grad_log_prob(dlogp_);
    actor_.backward();
    return l;
  }

  // Draws a' ~ pi(s'), the random actions and the pi(s), pi(s') samples of the CQL term
  // (all detached), in that order from rng.
  void draw_critic_samples(const MixedBatch<T>& b, Rng& rng) {
    const Index B = b.rows(), N = cfg_.n_actions;
    actor_.forward(b.next_states);
    next_action_ = actor_.sample(rng);
    otdf::ensure_shape(cql_states_, 3 * N * B, S_);
    otdf::ensure_shape(cql_actions_, 3 * N * B, A_);
    otdf::ensure_shape(cql_log_density_, 3 * N * B, 1);
    // rows i * 3N + k: k < N random, N <= k < 2N from pi(s'), 2N <= k < 3N from pi(s)
    for (Index i = 0; i < B; ++i)
      for (Index k = 0; k < 3 * N; ++k) cql_states_.row(i * 3 * N + k) = b.states.row(i);
    const T log_uniform = static_cast<T>(static_cast<double>(A_) * std::log(0.5));
    for (Index i = 0; i < B; ++i)
      for (Index k = 0; k < N; ++k) {
        for (Index d = 0; d < A_; ++d) cql_actions_(i * 3 * N + k, d) = static_cast<T>(rng.uniform(-1, 1));
        cql_log_density_[i * 3 * N + k] = log_uniform;
      }
    policy_samples(b.next_states, N, rng);
    scatter_samples(N);
    policy_samples(b.states, N, rng);
    scatter_samples(2 * N);
  }

  // Weighted Bellman loss + CQL penalty of both critics; accumulates their gradients.
  T critic_loss(const MixedBatch<T>& b, T* penalty_out = nullptr) {
    const Index B = b.rows(), N3 = 3 * cfg_.n_actions;
    const RowMatrix<T>& t1 = q_target_.q1.forward(b.next_states, next_action_);
    otdf::ensure_shape(target_, B, 1);
    target_ = t1.col(0);
    const RowMatrix<T>& t2 = q_target_.q2.forward(b.next_states, next_action_);
    target_ = (b.rewards.array() +
               static_cast<T>(cfg_.gamma) * b.not_done.array() * target_.array().min(t2.col(0).array()))
                  .matrix();
    const T ca = static_cast<T>(cfg_.cql_alpha), temp = static_cast<T>(cfg_.cql_temp);
    T total = 0, penalty = 0;
    for (auto* q : {&q_.q1, &q_.q2}) {
      const RowMatrix<T>& qd = q->forward(b.states, b.actions);
      if (q == &q_.q1) q1_mean_ = qd.mean();
      total += loss::weighted_mse(qd, target_, b.weights, grad_);
      const T q_data_mean = qd.mean();
      grad_.array() -= ca / static_cast<T>(B);
      q->backward(grad_);
      // temp * logsumexp(x / temp) over the 3N entries of each state
      const RowMatrix<T>& qs = q->forward(cql_states_, cql_actions_);
      otdf::ensure_shape(cql_grad_, qs.rows(), 1);
      T lse_sum = 0;
      for (Index i = 0; i < B; ++i) {
        T mx = -std::numeric_limits<T>::infinity();
        for (Index k = 0; k < N3; ++k) mx = std::max(mx, (qs(i * N3 + k, 0) - cql_log_density_[i * N3 + k]) / temp);
        T sum = 0;
        for (Index k = 0; k < N3; ++k) {
          const T e = std::exp((qs(i * N3 + k, 0) - cql_log_density_[i * N3 + k]) / temp - mx);
          cql_grad_(i * N3 + k, 0) = e;
          sum += e;
        }
        lse_sum += temp * (mx + std::log(sum));
        cql_grad_.middleRows(i * N3, N3) *= ca / (sum * static_cast<T>(B));
      }
      q->backward(cql_grad_);
      const T pen = ca * (lse_sum / static_cast<T>(B) - q_data_mean);
      penalty += pen;
      total += pen;
    }
    if (penalty_out) *penalty_out = penalty;
    return total;
  }

  const RowMatrix<T>& act(const ConstMatrixRef<T>& obs) { return actor_.forward(obs); }

  // The checkpointed state (save/load via nn::StateCheckpoint): f(key suffix, part).
  template <class F>
  void visit_state(F&& f) {
    f(".actor", actor_);
    f(".q", q_);
    f(".q_target", q_target_);
    f(".actor_adam", actor_opt_);
    f(".q_adam", q_opt_);
    f(".alpha_adam", alpha_opt_);
    f(".log_alpha", log_alpha_);
    f(".steps", steps_);
  }

  nn::TanhGaussianPolicy<T>& actor() { return actor_; }
  nn::TwinQ<T>& q() { return q_; }
  nn::TwinQ<T>& q_target() { return q_target_; }
  T& log_alpha() { return log_alpha_; }
  [[nodiscard]] T log_alpha_grad() const { return log_alpha_grad_; }
  nn::ParameterList<T> parameters() {
    return nn::concat(nn::prefixed(actor_.parameters(), "actor"), nn::prefixed(q_.parameters(), "q"));
  }

 private:
  // n samples of pi(.|s_i) per state (rows i * n + k), with their log-probs.
  void policy_samples(const RowMatrix<T>& states, Index n, Rng& rng) {
    const Index B = states.rows();
    otdf::ensure_shape(rep_states_, B * n, S_);
    for (Index i = 0; i < B; ++i)
      for (Index k = 0; k < n; ++k) rep_states_.row(i * n + k) = states.row(i);
    actor_.forward(rep_states_);
    sample_actions_ = actor_.sample(rng);
    sample_logp_ = actor_.log_prob();
  }
  // The last policy_samples into entries [k0, k0 + n) of every state's 3n block.
  void scatter_samples(Index k0) {
    const Index n = cfg_.n_actions, N3 = 3 * n, B = sample_actions_.rows() / n;
    for (Index i = 0; i < B; ++i)
      for (Index k = 0; k < n; ++k) {
        cql_actions_.row(i * N3 + k0 + k) = sample_actions_.row(i * n + k);
        cql_log_density_[i * N3 + k0 + k] = sample_logp_[i * n + k];
      }
  }

  Config cfg_;
  Index S_, A_;
  nn::TanhGaussianPolicy<T> actor_;
  nn::TwinQ<T> q_, q_target_;
  T log_alpha_ = 0, log_alpha_grad_ = 0;
  nn::Adam<T> actor_opt_, q_opt_, alpha_opt_;
  PolyakPair<T> polyak_;
  long long steps_ = 0;
  T q1_mean_ = 0;
  Vector<T> logp_, target_, cql_log_density_, sample_logp_, dlogp_;
  RowMatrix<T> dq1_, dq2_, d_action_, extra_grad_, next_action_, cql_states_, cql_actions_, cql_grad_, rep_states_,
      sample_actions_, grad_;
};

}  // namespace otdf::rl
