#pragma once
// Element-wise activations. Each one knows its derivative as a function of its OUTPUT, so a
// network caches only post-activation values; `apply` fuses the bias add with the activation
// (one pass over memory instead of two).
#include <string_view>

#include "otdf/core/error.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::nn {

struct Identity {
  static constexpr std::string_view name = "identity";
  template <class Y>
  static void activate(Eigen::MatrixBase<Y>&) {}
  template <class Y, class B>
  static void apply(Eigen::MatrixBase<Y>& y, const Eigen::MatrixBase<B>& bias) {
    y.rowwise() += bias;
  }
  // dy <- dy * f'(x), written in terms of y = f(x).
  template <class D, class Y>
  static void backward(Eigen::MatrixBase<D>&, const Eigen::MatrixBase<Y>&) {}
};

struct ReLU {
  static constexpr std::string_view name = "relu";
  template <class Y>
  static void activate(Eigen::MatrixBase<Y>& y) {
    using S = typename Y::Scalar;
    y = y.cwiseMax(S(0));
  }
  template <class Y, class B>
  static void apply(Eigen::MatrixBase<Y>& y, const Eigen::MatrixBase<B>& bias) {
    using S = typename Y::Scalar;
    y = (y.rowwise() + bias).cwiseMax(S(0));
  }
  // PyTorch's convention: derivative 0 at x = 0 (y > 0 exactly when x > 0).
  template <class D, class Y>
  static void backward(Eigen::MatrixBase<D>& dy, const Eigen::MatrixBase<Y>& y) {
    using S = typename D::Scalar;
    dy = (y.array() > S(0)).select(dy, S(0));
  }
};

struct Tanh {
  static constexpr std::string_view name = "tanh";
  template <class Y>
  static void activate(Eigen::MatrixBase<Y>& y) {
    y = y.array().tanh().matrix();
  }
  template <class Y, class B>
  static void apply(Eigen::MatrixBase<Y>& y, const Eigen::MatrixBase<B>& bias) {
    y = (y.rowwise() + bias).array().tanh().matrix();
  }
  template <class D, class Y>
  static void backward(Eigen::MatrixBase<D>& dy, const Eigen::MatrixBase<Y>& y) {
    using S = typename D::Scalar;
    dy.array() *= S(1) - y.array().square();
  }
};

// Runtime choice of an activation (e.g. the output activation of an MLP).
enum class Activation { Identity, ReLU, Tanh };

inline std::string_view activation_name(Activation a) {
  switch (a) {
    case Activation::Identity: return Identity::name;
    case Activation::ReLU: return ReLU::name;
    case Activation::Tanh: return Tanh::name;
  }
  return "?";
}

// Calls f(ActivationType{}) for the runtime activation `a`.
template <class F>
decltype(auto) visit_activation(Activation a, F&& f) {
  switch (a) {
    case Activation::ReLU: return f(ReLU{});
    case Activation::Tanh: return f(Tanh{});
    case Activation::Identity: break;
  }
  return f(Identity{});
}

// y <- act(y + bias), in place.
template <class Y, class B>
void apply_bias_activation(Activation a, Eigen::MatrixBase<Y>& y, const Eigen::MatrixBase<B>& bias) {
  visit_activation(a, [&](auto act) { decltype(act)::apply(y, bias); });
}
// y <- act(y), in place.
template <class Y>
void apply_activation(Activation a, Eigen::MatrixBase<Y>& y) {
  visit_activation(a, [&](auto act) { decltype(act)::activate(y); });
}
// dy <- dy * act'(x), with y = act(x).
template <class D, class Y>
void activation_backward(Activation a, Eigen::MatrixBase<D>& dy, const Eigen::MatrixBase<Y>& y) {
  visit_activation(a, [&](auto act) { decltype(act)::backward(dy, y); });
}

}  // namespace otdf::nn
