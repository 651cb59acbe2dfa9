#pragma once
// Linear OT problem (ott-jax's LinearProblem): a geometry plus marginals a (n) and b (m) and
// the unbalancedness parameters tau_a, tau_b ∈ (0, 1] (tau = 1: that marginal is a hard
// constraint). In ott's convention the KL penalty weight is ρ = ε·tau / (1 − tau); UOTDF's
// λ maps to tau = λ / (λ + ε) (tau_from_kl_weight).
#include <cmath>
#include <string>

#include "otdf/core/error.hpp"
#include "otdf/ot/detail/blocks.hpp"
#include "otdf/ot/geometry.hpp"

namespace otdf::ot {

// tau for a KL marginal penalty of weight lambda (ρ = λ), ott convention.
inline double tau_from_kl_weight(double lambda, double epsilon) {
  detail::require(lambda > 0 && std::isfinite(lambda), "tau_from_kl_weight: lambda must be finite and > 0");
  detail::require(epsilon > 0 && std::isfinite(epsilon), "tau_from_kl_weight: epsilon must be finite and > 0");
  return lambda / (lambda + epsilon);
}

template <Geometry Geom>
class LinearProblem {
 public:
  using geometry_type = Geom;
  using Scalar = typename Geom::scalar_type;
  using Vec = Vector<Scalar>;

  // Empty a / b mean uniform weights 1/n, 1/m. The problem references geom (no copy).
  explicit LinearProblem(const Geom& geom, Vec a = Vec(), Vec b = Vec(), double tau_a = 1.0, double tau_b = 1.0)
      : geom_(&geom), a_(std::move(a)), b_(std::move(b)), tau_a_(tau_a), tau_b_(tau_b) {
    if (a_.size() == 0) a_ = Vec::Constant(geom.n(), Scalar(1) / static_cast<Scalar>(geom.n()));
    if (b_.size() == 0) b_ = Vec::Constant(geom.m(), Scalar(1) / static_cast<Scalar>(geom.m()));
    check_weights(a_, "a", geom.n(), "source points (n)");
    check_weights(b_, "b", geom.m(), "target points (m)");
    check_tau(tau_a_, "tau_a");
    check_tau(tau_b_, "tau_b");
    if (is_balanced()) {
      const double sa = a_.template cast<double>().sum(), sb = b_.template cast<double>().sum();
      detail::require(std::abs(sa - sb) <= 1e-6 * std::max(sa, sb),
                      "LinearProblem: balanced problem (tau_a = tau_b = 1) needs equal total mass, but sum(a) = " +
                          std::to_string(sa) + " and sum(b) = " + std::to_string(sb));
    }
  }
  LinearProblem(Geom&&, Vec = Vec(), Vec = Vec(), double = 1.0, double = 1.0) = delete;

  [[nodiscard]] const Geom& geometry() const { return *geom_; }
  [[nodiscard]] const Vec& a() const { return a_; }
  [[nodiscard]] const Vec& b() const { return b_; }
  [[nodiscard]] double tau_a() const { return tau_a_; }
  [[nodiscard]] double tau_b() const { return tau_b_; }
  [[nodiscard]] bool is_balanced() const { return tau_a_ == 1.0 && tau_b_ == 1.0; }

 private:
  static void check_weights(const Vec& w, const char* name, Index expected, const char* what) {
    detail::require(w.size() == expected, std::string("LinearProblem: ") + name + " has " +
                                              std::to_string(w.size()) + " entries but there are " +
                                              std::to_string(expected) + " " + what);
    for (Index i = 0; i < w.size(); ++i)
      detail::require(std::isfinite(w[i]) && w[i] > 0,
                      std::string("LinearProblem: ") + name + "[" + std::to_string(i) + "] = " +
                          std::to_string(static_cast<double>(w[i])) +
                          " must be finite and > 0 (drop zero-mass points instead)");
  }
  static void check_tau(double tau, const char* name) {
    detail::require(tau > 0 && tau <= 1, std::string("LinearProblem: ") + name + " = " + std::to_string(tau) +
                                             " must be in (0, 1]");
  }

  const Geom* geom_;
  Vec a_, b_;
  double tau_a_, tau_b_;
};

}  // namespace otdf::ot
