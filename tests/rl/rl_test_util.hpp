#pragma once
// Helpers of the backbone tests: random mixed batches and finite-difference checks of a loss
// with respect to every entry of a parameter list (double precision).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>

#include "otdf/core/random.hpp"
#include "otdf/nn/parameter.hpp"
#include "otdf/rl/transition_buffer.hpp"

namespace otdf::rl::testing {

template <class T = double>
MixedBatch<T> random_batch(Index rows, Index s, Index a, Rng& rng, bool random_weights = true) {
  MixedBatch<T> b;
  b.resize(rows, s, a);
  auto fill = [&](auto& m, double scale) {
    for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(scale * rng.normal());
  };
  fill(b.states, 1.0);
  fill(b.next_states, 1.0);
  for (Index i = 0; i < b.actions.size(); ++i) b.actions.data()[i] = static_cast<T>(rng.uniform(-0.9, 0.9));
  fill(b.rewards, 1.0);
  for (Index i = 0; i < rows; ++i) {
    b.not_done[i] = rng.uniform() < 0.2 ? T(0) : T(1);
    b.weights[i] = random_weights ? static_cast<T>(rng.uniform(0.3, 1.0)) : T(1);
  }
  return b;
}

// get(p) of every parameter of a list (values or gradients) in one flat double vector.
template <class T, class Get>
Eigen::VectorXd flatten(const nn::ParameterList<T>& ps, Get get) {
  Eigen::Index n = 0;
  for (const auto& p : ps) n += p.size();
  Eigen::VectorXd g(n);
  n = 0;
  for (const auto& p : ps) {
    g.segment(n, p.size()) = get(p).matrix().template cast<double>();
    n += p.size();
  }
  return g;
}
// The current gradients of a parameter list.
inline Eigen::VectorXd flat_grads(const nn::ParameterList<double>& ps) {
  return flatten(ps, [](const auto& p) { return p.grads(); });
}
// The current values of a parameter list.
template <class T>
Eigen::VectorXd flat_values(const nn::ParameterList<T>& ps) {
  return flatten(ps, [](const auto& p) { return p.values(); });
}

// Largest |analytic - numeric| / (1 + |numeric|) over about `per_tensor` entries of every
// tensor; `loss` is re-evaluated at p +- h.
inline double max_param_grad_error(const nn::ParameterList<double>& ps, const Eigen::VectorXd& analytic,
                                   const std::function<double()>& loss, Eigen::Index per_tensor = 12,
                                   double h = 1e-6) {
  double worst = 0;
  Eigen::Index off = 0;
  for (const auto& p : ps) {
    const Eigen::Index step = std::max<Eigen::Index>(1, p.size() / per_tensor);
    for (Eigen::Index i = 0; i < p.size(); i += step) {
      const double keep = p.value[i];
      p.value[i] = keep + h;
      const double fp = loss();
      p.value[i] = keep - h;
      const double fm = loss();
      p.value[i] = keep;
      const double num = (fp - fm) / (2 * h);
      worst = std::max(worst, std::abs(analytic[off + i] - num) / (1.0 + std::abs(num)));
    }
    off += p.size();
  }
  return worst;
}

// Bitwise equality of two parameter lists' values.
template <class T>
bool same_values(const nn::ParameterList<T>& a, const nn::ParameterList<T>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != b[i].size()) return false;
    if (std::memcmp(a[i].value, b[i].value, sizeof(T) * static_cast<std::size_t>(a[i].size())) != 0) return false;
  }
  return true;
}

// A test extra actor term c * mean_i ||a_i - s_i[0]||^2 (depends on states and actions).
struct QuadraticTerm {
  double c = 0.7;
  [[nodiscard]] bool active() const { return true; }
  template <class S, class A, class G>
  typename G::Scalar operator()(const S& s, const A& a, G& g) const {
    using T = typename G::Scalar;
    const Index B = a.rows();
    otdf::ensure_shape(g, B, a.cols());
    T v = 0;
    for (Index i = 0; i < B; ++i)
      for (Index d = 0; d < a.cols(); ++d) {
        const T e = a(i, d) - s(i, 0);
        v += static_cast<T>(c) * e * e / static_cast<T>(B);
        g(i, d) = T(2) * static_cast<T>(c) * e / static_cast<T>(B);
      }
    return v;
  }
};

}  // namespace otdf::rl::testing
