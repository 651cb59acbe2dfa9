#pragma once
// The smallest user-defined offline-RL backbone: everything otdf::rl::Backbone asks for.
// A linear policy pi(s) = s W trained by behaviour cloning, mean_i |pi(s_i) - a_i|^2, plus
// the extra actor-loss term (OTDF's dataset constraint) at a = pi(s). It has no critic, so the
// batch weights (which multiply a critic's per-row loss) are unused. Used by tests/algo and
// shown in docs/concepts.md.
#include <cstdint>
#include <string>

#include "otdf/rl/backbone.hpp"

namespace user {

struct LinearBC {
  using Scalar = float;
  struct Config {
    double lr = 1e-2;
  };

  LinearBC(otdf::Index state_dim, otdf::Index action_dim, float /*max_action*/, const Config& cfg, otdf::Rng&)
      : cfg_(cfg), W(otdf::RowMatrix<float>::Zero(state_dim, action_dim)) {}

  [[nodiscard]] const Config& config() const { return cfg_; }

  template <class X = otdf::rl::NoActorTerm>
  otdf::rl::StepLosses train_step(const otdf::rl::MixedBatch<float>& b, otdf::Rng&, X&& extra = {}) {
    const float n = static_cast<float>(b.rows());
    pi_ = b.states * W;
    otdf::RowMatrix<float> grad = (pi_ - b.actions) * (2.0f / n);  // d loss / d pi
    otdf::rl::StepLosses losses;
    losses.actor = (pi_ - b.actions).squaredNorm() / n;
    if (extra.active()) {
      losses.actor_extra = extra(b.states, pi_, d_extra_);  // value, and d/d pi into d_extra_
      losses.actor += losses.actor_extra;
      grad += d_extra_;
    }
    W -= static_cast<float>(cfg_.lr) * (b.states.transpose() * grad);
    ++steps_;
    return losses;
  }
  const otdf::RowMatrix<float>& act(const otdf::ConstMatrixRef<float>& obs) {  // deterministic
    out_ = obs * W;
    return out_;
  }
  [[nodiscard]] long long steps() const { return steps_; }
  void save(otdf::nn::Checkpoint& ck, const std::string& prefix) const {
    ck.put(prefix + ".W", W);
    ck.put_scalar(prefix + ".steps", static_cast<std::int64_t>(steps_));
  }
  void load(const otdf::nn::Checkpoint& ck, const std::string& prefix) {
    ck.get(prefix + ".W", W);
    steps_ = ck.get_scalar<std::int64_t>(prefix + ".steps");
  }

  Config cfg_;
  otdf::RowMatrix<float> W;

 private:
  otdf::RowMatrix<float> pi_, d_extra_, out_;
  long long steps_ = 0;
};

}  // namespace user
