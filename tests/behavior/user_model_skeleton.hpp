#pragma once
// The smallest user-defined behavior model: everything otdf::behavior::BehaviorModel asks for
// and nothing else. beta(a|s) = uniform on [-max_action, max_action]^A: log_prob is the constant
// -A log(2 max_action) and its action gradient is 0. Used by the concept tests (behavior/ and
// algo/: it must compile and train inside OTDF) and shown in docs/concepts.md.
#include <cmath>
#include <cstdint>
#include <string>

#include "otdf/behavior/concepts.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace user {

struct UniformBehavior {
  using Scalar = float;
  struct Config {};

  UniformBehavior(otdf::Index state_dim, otdf::Index action_dim, float max_action, const Config&, otdf::Rng&)
      : S(state_dim), A(action_dim), max_action(max_action) {}

  [[nodiscard]] otdf::Index state_dim() const { return S; }
  [[nodiscard]] otdf::Index action_dim() const { return A; }
  otdf::behavior::FitResult fit(const otdf::ConstMatrixRef<float>&, const otdf::ConstMatrixRef<float>&, otdf::Rng&,
                                const otdf::behavior::FitConfig& cfg) {
    ++fits;
    return {0.0, cfg.steps};
  }
  const otdf::Vector<float>& log_prob(const otdf::ConstMatrixRef<float>& states, const otdf::ConstMatrixRef<float>&,
                                      otdf::Rng&, otdf::RowMatrix<float>* d_actions) {
    value.setConstant(states.rows(), -static_cast<float>(A) * std::log(2 * max_action));
    if (d_actions) d_actions->setZero(states.rows(), A);
    return value;
  }
  void save(otdf::nn::Checkpoint& ck, const std::string& prefix) const { ck.put_scalar(prefix + ".fits", static_cast<std::int64_t>(fits)); }
  void load(const otdf::nn::Checkpoint& ck, const std::string& prefix) { fits = ck.get_scalar<std::int64_t>(prefix + ".fits"); }

  otdf::Index S, A;
  float max_action;
  long long fits = 0;
  otdf::Vector<float> value;
};

}  // namespace user
