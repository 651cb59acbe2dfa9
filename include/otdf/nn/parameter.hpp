#pragma once
// A view of one trainable tensor and its gradient. Optimizers, target updates and
// checkpoints work on lists of these, so they never need to know which network owns them.
// Views stay valid while the owning network is alive and not reassigned.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "otdf/core/eigen.hpp"

#include "otdf/core/error.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace otdf::nn {

template <class T = float>
struct Parameter {
  std::string name;  // e.g. "layer0.weight"
  T* value = nullptr;
  T* grad = nullptr;
  Eigen::Index rows = 0, cols = 0;  // row-major

  [[nodiscard]] Eigen::Index size() const { return rows * cols; }
  [[nodiscard]] Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>> values() const { return {value, size()}; }
  [[nodiscard]] Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>> grads() const { return {grad, size()}; }
};

template <class T>
using ParameterList = std::vector<Parameter<T>>;

// Prefix every name (to keep several networks apart in one optimizer or checkpoint).
template <class T>
ParameterList<T> prefixed(ParameterList<T> ps, const std::string& prefix) {
  for (auto& p : ps) p.name = prefix + "." + p.name;
  return ps;
}

template <class T>
ParameterList<T> concat(ParameterList<T> a, const ParameterList<T>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

template <class T>
void zero_grad(const ParameterList<T>& ps) {
  for (const auto& p : ps) p.grads().setZero();
}

// Polyak (soft) target update, in PyTorch's expression order: t <- tau*s + (1 - tau)*t.
template <class T>
void soft_update(const ParameterList<T>& target, const ParameterList<T>& source, T tau) {
  detail::require(target.size() == source.size(), "soft_update: parameter lists differ in length");
  for (std::size_t i = 0; i < target.size(); ++i) {
    detail::require(target[i].size() == source[i].size(),
                    "soft_update: parameter '" + target[i].name + "' differs in size");
    target[i].values() = tau * source[i].values() + (T(1) - tau) * target[i].values();
  }
}

// Hard copy (target networks at construction).
template <class T>
void copy_values(const ParameterList<T>& target, const ParameterList<T>& source) {
  soft_update(target, source, T(1));
}

template <class T>
void save_parameters(Checkpoint& ck, const std::string& prefix, const ParameterList<T>& ps) {
  for (const auto& p : ps) ck.put(prefix + "." + p.name, p.value, Shape{p.rows, p.cols});
}

// All or nothing: every tensor is checked (present, dtype, shape, finite values) before any
// parameter is overwritten, so a refused checkpoint leaves the network as it was. A NaN or
// infinite weight (a diverged run's checkpoint) is refused, naming the tensor.
template <class T>
void load_parameters(const Checkpoint& ck, const std::string& prefix, const ParameterList<T>& ps) {
  for (const auto& p : ps) {
    const std::string name = prefix + "." + p.name;
    const auto& t = ck.require<T>(name, Shape{p.rows, p.cols});
    const std::size_t n = t.bytes.size() / sizeof(T);
    for (std::size_t i = 0; i < n; ++i) {
      T x;
      std::memcpy(&x, t.bytes.data() + i * sizeof(T), sizeof(T));
      if (!std::isfinite(x))
        throw DataError(ck.where() + "tensor '" + name + "' entry " + std::to_string(i) + " is " +
                        (std::isnan(x) ? "NaN" : "infinite") + ": a diverged run's weights are not loaded");
    }
  }
  for (const auto& p : ps) ck.get(prefix + "." + p.name, p.value, Shape{p.rows, p.cols});
}

}  // namespace otdf::nn
