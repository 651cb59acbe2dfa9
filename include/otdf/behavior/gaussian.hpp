#pragma once
// A second behavior model satisfying BehaviorModel: a Gaussian MLP policy
// beta(a|s) = N(a; mu(s), diag sigma(s)^2), MLP s -> h -> h -> [mu | log_sigma] with log_sigma
// clamped to [-5, 2], fitted by maximum likelihood. Its log-likelihood is exact and
// deterministic (the rng of log_prob is unused).
#include <cmath>
#include <numbers>
#include <string>

#include "otdf/behavior/concepts.hpp"
#include "otdf/behavior/fit.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/policies.hpp"

namespace otdf::behavior {

struct GaussianBehaviorConfig {
  nn::HiddenLayers hidden{};  // 2 x 256
};

template <class T = float>
class GaussianBehavior {
 public:
  using Scalar = T;
  static constexpr T log_std_min = T(-5);
  static constexpr T log_std_max = T(2);

  using Config = GaussianBehaviorConfig;

  // max_action is not used (the Gaussian is unbounded); the argument keeps the BehaviorModel form.
  GaussianBehavior(Eigen::Index state_dim, Eigen::Index action_dim, T /*max_action*/, const Config& cfg, Rng& rng)
      : A_(action_dim), cfg_(cfg), net_(nn::mlp_widths(state_dim, cfg.hidden, 2 * action_dim), rng),
        opt_(net_.parameters()) {}
  GaussianBehavior(const GaussianBehavior&) = delete;
  GaussianBehavior& operator=(const GaussianBehavior&) = delete;

  [[nodiscard]] Eigen::Index state_dim() const { return net_.in_features(); }
  [[nodiscard]] Eigen::Index action_dim() const { return A_; }
  [[nodiscard]] const Config& config() const { return cfg_; }
  nn::MLP<T>& net() { return net_; }
  nn::ParameterList<T> parameters() { return net_.parameters(); }

  // The weights (the optimizer state is not kept: the model is frozen after pre-training).
  void save(nn::Checkpoint& ck, const std::string& prefix) { nn::save_parameters(ck, prefix, parameters()); }
  void load(const nn::Checkpoint& ck, const std::string& prefix) { nn::load_parameters(ck, prefix, parameters()); }

  // Negative mean log-likelihood of a batch; accumulates its gradient.
  T loss(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions) {
    const Eigen::Index B = evaluate(states, actions);
    const T inv_b = T(1) / static_cast<T>(B);
    otdf::ensure_shape(dhead_, B, 2 * A_);
    // -log N: d/dmu = -(a - mu)/s^2, d/dlog_s = 1 - (a - mu)^2/s^2.
    dhead_.leftCols(A_) = (-inv_b * z_.array() / std_.array()).matrix();
    dhead_.rightCols(A_) = (inv_b * (T(1) - z_.array().square()) * mask_.array()).matrix();
    net_.backward(dhead_);
    return -value_.sum() * inv_b;
  }

  FitResult fit(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng& rng, FitConfig cfg = {}) {
    opt_.set_lr(cfg.lr);
    return detail::fit_loop<T>(states, actions, rng, cfg, batch_s_, batch_a_, "GaussianBehavior",
                               [&](const RowMatrix<T>& s, const RowMatrix<T>& a) {
                                 opt_.zero_grad();
                                 const T l = loss(s, a);
                                 opt_.step();
                                 return l;
                               });
  }

  const Vector<T>& log_prob(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng&,
                            RowMatrix<T>* d_actions = nullptr) {
    evaluate(states, actions);
    if (d_actions) {
      otdf::ensure_shape(*d_actions, states.rows(), A_);
      *d_actions = (-z_.array() / std_.array()).matrix();
    }
    return value_;
  }

 private:
  // Forward pass; caches z = (a - mu)/sigma and the per-row log-likelihood.
  Eigen::Index evaluate(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions) {
    otdf::detail::require(actions.cols() == A_ && states.rows() == actions.rows() && states.rows() > 0,
                          "GaussianBehavior: expected matching B x state_dim and B x action_dim batches");
    const RowMatrix<T>& head = net_.forward(states);
    const Eigen::Index B = head.rows();
    otdf::ensure_shape(std_, B, A_);
    otdf::ensure_shape(mask_, B, A_);
    otdf::ensure_shape(z_, B, A_);
    otdf::ensure_shape(value_, B, 1);
    const auto raw = head.rightCols(A_).array();
    const auto log_std = raw.cwiseMax(log_std_min).cwiseMin(log_std_max);
    std_ = log_std.exp().matrix();
    mask_ = ((raw >= log_std_min) && (raw <= log_std_max)).template cast<T>().matrix();
    z_ = ((actions.array() - head.leftCols(A_).array()) / std_.array()).matrix();
    const T half_log_2pi = static_cast<T>(0.5 * std::log(2.0 * std::numbers::pi));
    value_ = (-T(0.5) * z_.array().square() - log_std - half_log_2pi).rowwise().sum().matrix();
    return B;
  }

  Eigen::Index A_;
  Config cfg_;
  nn::MLP<T> net_;
  nn::Adam<T> opt_;
  RowMatrix<T> std_, mask_, z_, dhead_, batch_s_, batch_a_;
  Vector<T> value_;
};

}  // namespace otdf::behavior
