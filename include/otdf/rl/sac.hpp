#pragma once
// Online soft actor-critic (Haarnoja et al. 2018, "SAC v2" with learned temperature), as
// D4RL's behaviour policies were trained (rlkit):
//  * tanh-Gaussian policy, twin Q, Polyak-averaged target Q (tau 0.005), gamma 0.99;
//  * entropy temperature alpha = exp(log_alpha) tuned to a target entropy of -|A|;
//  * Adam 3e-4 for all three, batch 256, 2 x 256 hidden ReLU layers.
// Sac<T> is the agent (networks + one gradient update); the training loop that runs it on an
// environment is collect::SacRun (collect/sac_run.hpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/rl/online_buffer.hpp"

namespace otdf::rl {

struct SacConfig {
  nn::HiddenLayers hidden{256, 2};
  double lr = 3e-4;  // policy, critics and temperature
  Eigen::Index batch = 256;
  double gamma = 0.99;
  double tau = 0.005;
  double init_log_alpha = 0.0;         // alpha starts at 1 (rlkit, SpinningUp)
  std::optional<double> target_entropy;  // default -|A|
};

struct SacStats {
  double q_loss = 0, policy_loss = 0, alpha = 0, entropy = 0;  // entropy estimate: -mean log pi
};

// Action of a tanh-Gaussian policy for one observation: a stochastic sample with its
// log-probability (rng given) or the deterministic max_action * tanh(mean) (rng null, log-prob
// NaN). `row` is the caller's 1 x state_dim input buffer.
template <class T, class Obs>
const otdf::RowMatrix<T>& policy_act(nn::TanhGaussianPolicy<T>& pi, const Obs& obs, Rng* rng, T* logp, otdf::RowMatrix<T>& row) {
  otdf::ensure_shape(row, 1, pi.state_dim());
  for (Eigen::Index i = 0; i < row.cols(); ++i) row(0, i) = static_cast<T>(obs[i]);
  const otdf::RowMatrix<T>& det = pi.forward(row);
  if (!rng) {
    if (logp) *logp = std::numeric_limits<T>::quiet_NaN();
    return det;
  }
  const otdf::RowMatrix<T>& a = pi.sample(*rng);
  if (logp) *logp = pi.log_prob()[0];
  return a;
}

template <class T = float>
class Sac : public nn::StateCheckpoint<Sac<T>> {
 public:
  using Scalar = T;

  // Networks are drawn in the order policy, Q1, Q2 from `rng`; the target starts as a copy.
  Sac(Eigen::Index state_dim, Eigen::Index action_dim, T max_action, Rng& rng, SacConfig cfg = {})
      : cfg_(cfg),
        pi_(state_dim, action_dim, max_action, rng, cfg.hidden),
        q_(state_dim, action_dim, rng, cfg.hidden),
        q_targ_(q_),
        log_alpha_(static_cast<T>(cfg.init_log_alpha)),
        target_entropy_(static_cast<T>(cfg.target_entropy.value_or(-static_cast<double>(action_dim)))),
        pi_opt_(pi_.parameters(), nn::AdamConfig{cfg.lr}),
        q_opt_(q_.parameters(), nn::AdamConfig{cfg.lr}),
        alpha_opt_(nn::ParameterList<T>{{"log_alpha", &log_alpha_, &log_alpha_grad_, 1, 1}}, nn::AdamConfig{cfg.lr}) {
    detail::require(cfg.batch > 0 && cfg.gamma >= 0 && cfg.gamma <= 1 && cfg.tau >= 0 && cfg.tau <= 1,
                    "Sac: invalid hyper-parameters");
  }
  // The optimizers hold views of this object's parameters: no copies or moves.
  Sac(const Sac&) = delete;
  Sac& operator=(const Sac&) = delete;

  [[nodiscard]] const SacConfig& config() const { return cfg_; }
  [[nodiscard]] Eigen::Index state_dim() const { return pi_.state_dim(); }
  [[nodiscard]] Eigen::Index action_dim() const { return pi_.action_dim(); }
  [[nodiscard]] T alpha() const { return std::exp(log_alpha_); }
  nn::TanhGaussianPolicy<T>& policy() { return pi_; }
  nn::TwinQ<T>& critic() { return q_; }
  nn::TwinQ<T>& target_critic() { return q_targ_; }

  // One gradient step on a minibatch: critics, then policy (against the updated critics),
  // then temperature, then the Polyak target update. Draws 2 * B * A normals from rng
  // (next-state actions, then current-state actions).
  SacStats update(const TransitionBatch<T>& b, Rng& rng) {
    const Eigen::Index B = b.obs.rows();
    const T inv_b = T(1) / static_cast<T>(B);
    const T alpha = std::exp(log_alpha_);
    SacStats st;
    st.alpha = static_cast<double>(alpha);

    // Soft Bellman target y = r + gamma (1 - terminal) (min Q_targ(s', a') - alpha log pi(a'|s')).
    pi_.forward(b.next_obs);
    const otdf::RowMatrix<T>& a2 = pi_.sample(rng);
    const otdf::Vector<T>& lp2 = pi_.log_prob();
    const otdf::RowMatrix<T>& qt = q_targ_.min(b.next_obs, a2);
    target_ = b.reward.array() + static_cast<T>(cfg_.gamma) * (T(1) - b.terminal.array()) *
                                     (qt.col(0).array() - alpha * lp2.array());

    // Critics: L = mean (Q1 - y)^2 + mean (Q2 - y)^2.
    q_.zero_grad();
    for (nn::QNetwork<T>* q : {&q_.q1, &q_.q2}) {
      const otdf::RowMatrix<T>& qv = q->forward(b.obs, b.act);
      dq_ = qv.col(0) - target_;
      st.q_loss += static_cast<double>(dq_.squaredNorm() * inv_b);
      dq_ *= T(2) * inv_b;
      q->backward(dq_);
    }
    q_opt_.step();

    // Policy: L = mean (alpha log pi(a|s) - min Q(s, a)), a reparameterized; critics frozen.
    pi_.forward(b.obs);
    const otdf::RowMatrix<T>& a = pi_.sample(rng);
    const otdf::Vector<T>& lp = pi_.log_prob();
    q_.q1.set_frozen(true);
    q_.q2.set_frozen(true);
    q1v_ = q_.q1.forward(b.obs, a);
    const otdf::RowMatrix<T>& q2v = q_.q2.forward(b.obs, a);
    // d(-min)/dQ_k = -1/B where Q_k is the smaller one (ties: Q1, as torch.min's gradient).
    d1_ = (q1v_.array() <= q2v.array()).template cast<T>() * (-inv_b);
    d2_ = (q1v_.array() > q2v.array()).template cast<T>() * (-inv_b);
    st.policy_loss = static_cast<double>((alpha * lp.array() - q1v_.array().min(q2v.array())).mean());
    da_ = *q_.q2.backward(d2_, true);
    da_ += *q_.q1.backward(d1_, true);
    q_.q1.set_frozen(false);
    q_.q2.set_frozen(false);
    pi_.zero_grad();
    pi_.add_grad_sample(da_);
    dlogp_.setConstant(B, alpha * inv_b);
    pi_.add_grad_log_prob(dlogp_);
    pi_.backward();
    pi_opt_.step();

    // Temperature: L = -log_alpha * mean(log pi + target_entropy).
    const T mean_lp = lp.mean();
    st.entropy = -static_cast<double>(mean_lp);
    log_alpha_grad_ = -(mean_lp + target_entropy_);
    alpha_opt_.step();

    q_targ_.soft_update_from(q_, static_cast<T>(cfg_.tau));
    return st;
  }

  // Action for one observation (see policy_act).
  template <class Obs>
  const otdf::RowMatrix<T>& act(const Obs& obs, Rng* rng, T* logp = nullptr) {
    return policy_act(pi_, obs, rng, logp, obs_row_);
  }

  // The checkpointed state (save/load via nn::StateCheckpoint): f(key suffix, part).
  template <class F>
  void visit_state(F&& f) {
    f(".pi", pi_);
    f(".q", q_);
    f(".q_targ", q_targ_);
    f(".pi_opt", pi_opt_);
    f(".q_opt", q_opt_);
    f(".alpha_opt", alpha_opt_);
    f(".log_alpha", log_alpha_);
  }

 private:
  SacConfig cfg_;
  nn::TanhGaussianPolicy<T> pi_;
  nn::TwinQ<T> q_, q_targ_;
  T log_alpha_, log_alpha_grad_ = 0, target_entropy_;
  nn::Adam<T> pi_opt_, q_opt_, alpha_opt_;
  otdf::Vector<T> target_, dq_, dlogp_;
  otdf::RowMatrix<T> q1v_, d1_, d2_, da_, obs_row_;
};

}  // namespace otdf::rl
