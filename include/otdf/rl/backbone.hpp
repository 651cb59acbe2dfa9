#pragma once
// What an offline-RL backbone must provide so OTDF can wrap it, and the loss pieces the
// backbones share.
//
// A backbone trains on a weighted MixedBatch (the weight multiplies each sample's critic
// loss) and accepts an extra actor-loss term: a function of the policy's (reparameterized)
// action at the batch states, given with its gradient w.r.t. that action. OTDF's dataset
// constraint -reg_weight * mean log beta_hat(pi(s)|s) is such a term.
#include <cmath>
#include <concepts>
#include <limits>
#include <string>
#include <utility>

#include "otdf/core/random.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/parameter.hpp"
#include "otdf/rl/transition_buffer.hpp"

namespace otdf::rl {

// Loss values of one training step, for logging. Fields a backbone does not have stay NaN.
struct StepLosses {
  static constexpr double none = std::numeric_limits<double>::quiet_NaN();
  double q = none;           // critic loss (weighted Bellman error, summed over the twin Qs)
  double v = none;           // IQL value (expectile) loss
  double actor = none;       // actor loss including the extra term
  double actor_extra = none; // the extra actor term alone (OTDF: -reg_weight * mean log beta)
  double alpha = none;       // SAC entropy temperature (CQL)
  double alpha_loss = none;
  double cql_penalty = none; // CQL(H) penalty, summed over the twin Qs, times alpha_cql
  double mean_q = none;      // mean Q1(s, a) over the batch

  // Calls f(name, value) for every field a backbone filled (logging).
  template <class F>
  void for_each(F&& f) const {
    const std::pair<const char*, double> fields[] = {{"q_loss", q},          {"v_loss", v},
                                                     {"actor_loss", actor},  {"actor_extra", actor_extra},
                                                     {"alpha", alpha},       {"alpha_loss", alpha_loss},
                                                     {"cql_penalty", cql_penalty}, {"mean_q", mean_q}};
    for (const auto& [name, value] : fields)
      if (!std::isnan(value)) f(name, value);
  }
};

// An extra actor-loss term L(s, a) (a = the policy's action at s). Returns its value and
// writes dL/da into d_actions (same shape as actions). active() == false skips it entirely.
template <class X, class T>
concept ActorLossTerm = requires(X& x, const X& cx, ConstMatrixRef<T> m, RowMatrix<T>& g) {
  { cx.active() } -> std::convertible_to<bool>;
  { x(m, m, g) } -> std::convertible_to<T>;
};

struct NoActorTerm {
  [[nodiscard]] bool active() const { return false; }
  template <class S, class A, class G>
  auto operator()(const S&, const A&, G&) const {
    return typename G::Scalar(0);
  }
};

// Any actor-loss term, as the concept sees it: OTDF passes its dataset constraint, another
// type, so a backbone must take every ActorLossTerm, not NoActorTerm alone.
template <class T>
struct ActorTermArchetype {
  [[nodiscard]] bool active() const { return false; }
  T operator()(const ConstMatrixRef<T>&, const ConstMatrixRef<T>&, RowMatrix<T>&) { return T(0); }
};
static_assert(ActorLossTerm<ActorTermArchetype<float>, float> && ActorLossTerm<NoActorTerm, float>);

template <class B>
concept Backbone = requires(B b, const B cb, const MixedBatch<typename B::Scalar>& batch, Rng& rng, NoActorTerm& none,
                            ActorTermArchetype<typename B::Scalar>& term, ConstMatrixRef<typename B::Scalar> obs,
                            nn::Checkpoint& ck, const nn::Checkpoint& cck, const std::string& prefix) {
  typename B::Scalar;
  typename B::Config;
  requires std::default_initializable<typename B::Config>;  // OTDF's config holds one
  requires std::constructible_from<B, Index, Index, typename B::Scalar, const typename B::Config&, Rng&>;
  { cb.config() } -> std::convertible_to<const typename B::Config&>;
  { b.train_step(batch, rng, none) } -> std::same_as<StepLosses>;
  { b.train_step(batch, rng, term) } -> std::same_as<StepLosses>;
  { b.act(obs) } -> std::convertible_to<const RowMatrix<typename B::Scalar>&>;  // deterministic
  { cb.steps() } -> std::convertible_to<long long>;
  b.save(ck, prefix);
  b.load(cck, prefix);
};

namespace loss {

// mean_i w_i (q_i - y_i)^2 and its gradient dL/dq (B x 1). Empty w: unweighted.
template <class T>
T weighted_mse(const RowMatrix<T>& q, const Vector<T>& y, const Vector<T>& w, RowMatrix<T>& dq) {
  const Index B = q.rows();
  otdf::ensure_shape(dq, B, 1);
  const T inv_b = T(1) / static_cast<T>(B);
  T sum = 0;
  for (Index i = 0; i < B; ++i) {
    const T e = q(i, 0) - y[i], wi = w.size() ? w[i] : T(1);
    sum += wi * e * e;
    dq(i, 0) = T(2) * inv_b * wi * e;
  }
  return sum * inv_b;
}

// Expectile loss mean_i |tau - 1[u_i < 0]| u_i^2 with u = target - v; writes dL/dv.
template <class T>
T expectile(const Vector<T>& u, T tau, RowMatrix<T>& dv) {
  const Index B = u.size();
  otdf::ensure_shape(dv, B, 1);
  const T inv_b = T(1) / static_cast<T>(B);
  T sum = 0;
  for (Index i = 0; i < B; ++i) {
    const T c = u[i] < T(0) ? T(1) - tau : tau;
    sum += c * u[i] * u[i];
    dv(i, 0) = -T(2) * inv_b * c * u[i];
  }
  return sum * inv_b;
}

}  // namespace loss

// The parameter lists of a network pair for Polyak updates, built once (building them
// allocates names), so the per-step update allocates nothing.
template <class T>
struct PolyakPair {
  nn::ParameterList<T> target, source;
  void update(T tau) const { nn::soft_update(target, source, tau); }
};

}  // namespace otdf::rl
