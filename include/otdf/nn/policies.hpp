#pragma once
// Actor and critic networks of the offline-RL backbones (OTDF/IQL, TD3+BC, CQL).
//  * TanhGaussianPolicy: MLP -> (mean, log_std), log_std hard-clamped to [-20, 2], a =
//    max_action * tanh(mean + std * eps). Loss gradients are collected per head with add_grad_*
//    (sampled action, its log-probability, the deterministic action tanh(mean)), then one
//    backward() pushes them through the MLP.
//  * DeterministicActor: max_action * tanh(MLP(s)) (TD3+BC).
//  * QNetwork / TwinQ: Q(s, a) = MLP(concat(s, a)) -> 1; ValueNetwork: V(s) = MLP(s) -> 1.
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::nn {

// Hidden layers of the actor/critic MLPs (OTDF/IQL/TD3+BC: 2 x 256; CQL: 3 x 256).
struct HiddenLayers {
  Eigen::Index width = 256;
  int count = 2;
};

inline std::vector<Eigen::Index> mlp_widths(Eigen::Index in, HiddenLayers h, Eigen::Index out) {
  detail::require(in > 0 && out > 0 && h.width > 0 && h.count >= 0, "network sizes must be positive");
  std::vector<Eigen::Index> w{in};
  for (int i = 0; i < h.count; ++i) w.push_back(h.width);
  w.push_back(out);
  return w;
}

// softplus(x) = log(1 + e^x) without overflow.
template <class T>
inline T softplus(T x) {
  return std::max(x, T(0)) + std::log1p(std::exp(-std::abs(x)));
}

template <class T = float>
class TanhGaussianPolicy {
 public:
  static constexpr T log_std_min = T(-20);
  static constexpr T log_std_max = T(2);

  TanhGaussianPolicy(Eigen::Index state_dim, Eigen::Index action_dim, T max_action, Rng& rng, HiddenLayers h = {})
      : net_(mlp_widths(state_dim, h, 2 * action_dim), rng), action_dim_(action_dim), max_action_(max_action) {}

  [[nodiscard]] Eigen::Index state_dim() const { return net_.in_features(); }
  [[nodiscard]] Eigen::Index action_dim() const { return action_dim_; }
  [[nodiscard]] T max_action() const { return max_action_; }
  MLP<T>& net() { return net_; }

  // Runs the network on a batch of states and caches mean, clamped log_std and std. Clears
  // the head gradients. Returns the deterministic action max_action * tanh(mean).
  const RowMatrix<T>& forward(const ConstMatrixRef<T>& states) {
    const RowMatrix<T>& out = net_.forward(states);
    const Eigen::Index B = out.rows(), A = action_dim_;
    ensure_shape(mean_, B, A);
    ensure_shape(log_std_, B, A);
    ensure_shape(std_, B, A);
    ensure_shape(det_, B, A);
    ensure_shape(head_grad_, B, 2 * A);
    mean_ = out.leftCols(A);
    const auto raw = out.rightCols(A).array();
    log_std_ = raw.cwiseMax(log_std_min).cwiseMin(log_std_max).matrix();
    std_ = log_std_.array().exp().matrix();
    // Hard clamp: no gradient where the raw value lies outside [min, max] (PyTorch clamp).
    ensure_shape(clamp_mask_, B, A);
    clamp_mask_ = ((raw >= log_std_min) && (raw <= log_std_max)).template cast<T>().matrix();
    det_ = (max_action_ * mean_.array().tanh()).matrix();
    head_grad_.setZero();
    return det_;
  }

  [[nodiscard]] const RowMatrix<T>& mean() const { return mean_; }
  [[nodiscard]] const RowMatrix<T>& log_std() const { return log_std_; }
  [[nodiscard]] const RowMatrix<T>& deterministic_action() const { return det_; }

  // Reparameterized sample a = max_action * tanh(mean + std * eps), eps ~ N(0, I) drawn
  // row by row from rng.
  const RowMatrix<T>& sample(Rng& rng) {
    ensure_shape(eps_, mean_.rows(), action_dim_);
    for (Eigen::Index i = 0; i < eps_.size(); ++i) eps_.data()[i] = static_cast<T>(rng.normal());
    return apply_noise();
  }
  // Same with given noise (tests, common random numbers).
  const RowMatrix<T>& sample_with_noise(const ConstMatrixRef<T>& eps) {
    detail::require(eps.rows() == mean_.rows() && eps.cols() == action_dim_, "sample_with_noise: noise shape");
    eps_ = eps;
    return apply_noise();
  }
  [[nodiscard]] const RowMatrix<T>& sampled_action() const { return action_; }
  [[nodiscard]] const RowMatrix<T>& noise() const { return eps_; }

  // log pi(a|s) of the last sample, summed over action dims, with the tanh correction
  // log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x)) (the max_action scale is not part of
  // it, as in the official TanhTransform).
  const Vector<T>& log_prob() {
    const Eigen::Index B = mean_.rows();
    ensure_shape(logp_, B, 1);
    const T half_log_2pi = static_cast<T>(0.5 * std::log(2.0 * std::numbers::pi));
    const T log2 = static_cast<T>(std::numbers::ln2);
    for (Eigen::Index i = 0; i < B; ++i) {
      T s = 0;
      for (Eigen::Index d = 0; d < action_dim_; ++d) {
        const T x = pre_(i, d), e = eps_(i, d);
        s += -T(0.5) * e * e - log_std_(i, d) - half_log_2pi - T(2) * (log2 - x - softplus(T(-2) * x));
      }
      logp_[i] = s;
    }
    return logp_;
  }

  // ---- gradients of a loss, collected per head -------------------------------------
  // dL/d(sampled action): through tanh into mean and (via eps * std) log_std.
  void add_grad_sample(const ConstMatrixRef<T>& d_action) {
    ensure_shape(dpre_, d_action.rows(), action_dim_);
    dpre_ = (d_action.array() * max_action_ * (T(1) - tanh_pre_.array().square())).matrix();
    add_pre_grad(dpre_.array());
  }
  // dL/d(log_prob) per row. With eps fixed, d logp/d pre = 2 tanh(pre), d logp/d log_std = -1 directly.
  void add_grad_log_prob(const Eigen::Ref<const Vector<T>>& d_logp) {
    const auto g = d_logp.array().replicate(1, action_dim_);
    ensure_shape(dpre_, d_logp.size(), action_dim_);
    dpre_ = (g * T(2) * tanh_pre_.array()).matrix();
    add_pre_grad(dpre_.array());
    head_grad_.rightCols(action_dim_).array() -= g * clamp_mask_.array();
  }
  // dL/d(deterministic action max_action * tanh(mean)).
  void add_grad_deterministic(const ConstMatrixRef<T>& d_action) {
    head_grad_.leftCols(action_dim_).array() +=
        d_action.array() * max_action_ * (T(1) - (det_.array() / max_action_).square());
  }
  // The official OTDF/IQL actor term: mean_i w_i * sum_d (max_action tanh(mean) - a)^2.
  // Adds its gradient and returns its value. Empty weights mean all ones.
  T add_bc_loss(const ConstMatrixRef<T>& actions, const Eigen::Ref<const Vector<T>>& weights) {
    const Eigen::Index B = det_.rows();
    detail::require(actions.rows() == B && actions.cols() == action_dim_, "add_bc_loss: action shape");
    detail::require(weights.size() == 0 || weights.size() == B, "add_bc_loss: weight count");
    ensure_shape(diff_, B, action_dim_);
    diff_ = det_ - actions;
    if (weights.size()) diff_.array().colwise() *= weights.array();
    const T loss = (diff_.array() * (det_ - actions).array()).sum() / static_cast<T>(B);
    diff_ *= T(2) / static_cast<T>(B);
    add_grad_deterministic(diff_);
    return loss;
  }
  // Pushes the collected head gradients into the MLP's weight gradients.
  void backward() { net_.backward(head_grad_); }
  [[nodiscard]] const RowMatrix<T>& head_grad() const { return head_grad_; }

  ParameterList<T> parameters() { return net_.parameters(); }
  void zero_grad() { net_.zero_grad(); }
  void save(Checkpoint& ck, const std::string& prefix) { net_.save(ck, prefix); }
  void load(const Checkpoint& ck, const std::string& prefix) { net_.load(ck, prefix); }

 private:
  const RowMatrix<T>& apply_noise() {
    pre_ = (mean_.array() + std_.array() * eps_.array()).matrix();
    tanh_pre_ = pre_.array().tanh().matrix();
    action_ = (max_action_ * tanh_pre_.array()).matrix();
    return action_;
  }
  // dL/d(pre-tanh sample) -> mean and log_std heads (pre = mean + exp(log_std) * eps).
  template <class D>
  void add_pre_grad(const D& dpre) {
    head_grad_.leftCols(action_dim_).array() += dpre;
    head_grad_.rightCols(action_dim_).array() += dpre * eps_.array() * std_.array() * clamp_mask_.array();
  }

  MLP<T> net_;
  Eigen::Index action_dim_;
  T max_action_;
  RowMatrix<T> mean_, log_std_, std_, clamp_mask_, det_, eps_, pre_, tanh_pre_, action_, head_grad_, diff_, dpre_;
  Vector<T> logp_;
};

// TD3+BC actor: a = max_action * tanh(MLP(s)).
template <class T = float>
class DeterministicActor {
 public:
  DeterministicActor(Eigen::Index state_dim, Eigen::Index action_dim, T max_action, Rng& rng, HiddenLayers h = {})
      : net_(mlp_widths(state_dim, h, action_dim), rng, Activation::Tanh), max_action_(max_action) {}

  const RowMatrix<T>& forward(const ConstMatrixRef<T>& states) {
    action_ = max_action_ * net_.forward(states);
    return action_;
  }
  // dL/d(action) -> weight gradients.
  void backward(const ConstMatrixRef<T>& d_action) {
    ensure_shape(grad_, d_action.rows(), d_action.cols());
    grad_ = max_action_ * d_action;
    net_.backward(grad_);
  }
  [[nodiscard]] T max_action() const { return max_action_; }
  MLP<T>& net() { return net_; }
  ParameterList<T> parameters() { return net_.parameters(); }
  void zero_grad() { net_.zero_grad(); }
  void save(Checkpoint& ck, const std::string& prefix) { net_.save(ck, prefix); }
  void load(const Checkpoint& ck, const std::string& prefix) { net_.load(ck, prefix); }

 private:
  MLP<T> net_;
  T max_action_;
  RowMatrix<T> action_, grad_;
};

// Q(s, a) = MLP(concat(s, a)) -> 1, written into the MLP's input buffer without a copy.
template <class T = float>
class QNetwork {
 public:
  QNetwork(Eigen::Index state_dim, Eigen::Index action_dim, Rng& rng, HiddenLayers h = {})
      : net_(mlp_widths(state_dim + action_dim, h, 1), rng), state_dim_(state_dim), action_dim_(action_dim) {}

  // Returns Q as a B x 1 matrix.
  const RowMatrix<T>& forward(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions) {
    detail::require(states.rows() == actions.rows() && states.cols() == state_dim_ && actions.cols() == action_dim_,
                    "QNetwork: state/action shapes");
    RowMatrix<T>& in = net_.input_buffer(states.rows());
    in.leftCols(state_dim_) = states;
    in.rightCols(action_dim_) = actions;
    return net_.forward_input();
  }
  // dL/dQ (B x 1) -> weight gradients (unless frozen); returns dL/da if asked, else nullptr.
  const RowMatrix<T>* backward(const ConstMatrixRef<T>& d_q, bool want_action_grad = false) {
    const RowMatrix<T>* dx = net_.backward(d_q, want_action_grad);
    if (!dx) return nullptr;
    ensure_shape(action_grad_, dx->rows(), action_dim_);
    action_grad_ = dx->rightCols(action_dim_);
    return &action_grad_;
  }
  MLP<T>& net() { return net_; }
  ParameterList<T> parameters() { return net_.parameters(); }
  void zero_grad() { net_.zero_grad(); }
  void set_frozen(bool f) { net_.set_frozen(f); }
  void save(Checkpoint& ck, const std::string& prefix) { net_.save(ck, prefix); }
  void load(const Checkpoint& ck, const std::string& prefix) { net_.load(ck, prefix); }

 private:
  MLP<T> net_;
  Eigen::Index state_dim_, action_dim_;
  RowMatrix<T> action_grad_;
};

// Two independent Q networks (drawn q1 first, then q2) with a joint parameter list, so one
// optimizer can step both (OTDF/IQL) or each can have its own (TD3+BC).
template <class T = float>
class TwinQ {
 public:
  TwinQ(Eigen::Index state_dim, Eigen::Index action_dim, Rng& rng, HiddenLayers h = {})
      : q1(state_dim, action_dim, rng, h), q2(state_dim, action_dim, rng, h) {}

  // Element-wise min(Q1, Q2)(s, a) as a B x 1 matrix.
  const RowMatrix<T>& min(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions) {
    const RowMatrix<T>& a = q1.forward(states, actions);
    const RowMatrix<T>& b = q2.forward(states, actions);
    ensure_shape(min_, a.rows(), 1);
    min_ = a.cwiseMin(b);
    return min_;
  }
  ParameterList<T> parameters() { return concat(prefixed(q1.parameters(), "q1"), prefixed(q2.parameters(), "q2")); }
  void zero_grad() {
    q1.zero_grad();
    q2.zero_grad();
  }
  void soft_update_from(TwinQ& source, T tau) { soft_update(parameters(), source.parameters(), tau); }
  void save(Checkpoint& ck, const std::string& prefix) { save_parameters(ck, prefix, parameters()); }
  void load(const Checkpoint& ck, const std::string& prefix) { load_parameters(ck, prefix, parameters()); }

  QNetwork<T> q1, q2;

 private:
  RowMatrix<T> min_;
};

// V(s) = MLP(s) -> 1.
template <class T = float>
class ValueNetwork {
 public:
  ValueNetwork(Eigen::Index state_dim, Rng& rng, HiddenLayers h = {}) : net_(mlp_widths(state_dim, h, 1), rng) {}
  const RowMatrix<T>& forward(const ConstMatrixRef<T>& states) { return net_.forward(states); }
  void backward(const ConstMatrixRef<T>& d_v) { net_.backward(d_v); }
  MLP<T>& net() { return net_; }
  ParameterList<T> parameters() { return net_.parameters(); }
  void zero_grad() { net_.zero_grad(); }
  void save(Checkpoint& ck, const std::string& prefix) { net_.save(ck, prefix); }
  void load(const Checkpoint& ck, const std::string& prefix) { net_.load(ck, prefix); }

 private:
  MLP<T> net_;
};

}  // namespace otdf::nn
