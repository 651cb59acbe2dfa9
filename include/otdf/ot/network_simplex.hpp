#pragma once
// Exact optimal transport between two discrete measures with a dense cost matrix:
//   min_P <P, C>  s.t.  P 1 = a,  P^T 1 = b,  P >= 0,
// solved by a primal network simplex (block-search pivot rule) on the implicit complete
// bipartite graph; see detail/network_simplex_tree.hpp and docs/ot.md, "Exact solver".
// Mirrors POT's ot.emd; the output is ott-style (plan, duals, cost, status).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "otdf/core/eigen.hpp"
#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/ot/detail/network_simplex_tree.hpp"
#include "otdf/ot/geometry.hpp"
#include "otdf/ot/problem.hpp"
#include "otdf/ot/solver.hpp"

namespace otdf::ot {

enum class ExactStatus {
  optimal,         // all reduced costs >= -tolerance: the plan and duals are optimal
  max_iterations,  // the pivot cap was hit: the plan is the current basis (marginals may fail)
  infeasible,      // artificial arcs still carry mass (numerical breakdown; never expected)
};

}  // namespace otdf::ot

template <>
struct otdf::EnumNames<otdf::ot::ExactStatus> {
  using E = otdf::ot::ExactStatus;
  static constexpr const char* parameter = "status";
  static constexpr std::array<EnumName<E>, 3> names{
      {{E::optimal, "optimal"}, {E::max_iterations, "max_iterations"}, {E::infeasible, "infeasible"}}};
};

namespace otdf::ot {

using otdf::to_string;

struct ExactOptions {
  std::int64_t max_iterations = 0;  // pivot cap; 0 = run to optimality (POT: numItermax)
  bool center_duals = true;         // shift u, v so that sum a.u = sum b.v (POT: center_dual)
};

// One non-zero of the transport plan.
struct PlanEntry {
  Eigen::Index i;
  Eigen::Index j;
  double mass;
};

struct ExactOutput {
  Eigen::Index n = 0, m = 0;
  std::vector<PlanEntry> plan;  // sorted by (i, j); at most n + m - 1 entries, all mass > 0
  Eigen::VectorXd u;            // row duals (n)
  Eigen::VectorXd v;            // column duals (m): u_i + v_j <= C_ij, equality on the plan
  double cost = 0.0;            // sum over the plan of mass * C_ij
  std::int64_t iterations = 0;  // pivots, including the heuristic initial ones
  ExactStatus status = ExactStatus::optimal;
  // The error record (LinearSolverOutput): one entry, ||colsum(P) - b||_1 against b as given.
  std::vector<double> errors;
  // C_ij of each plan entry as solved (the scaled cost C~ when solved from a LinearProblem),
  // and the geometry's inv_scale (C~ = C * inv_scale; 1 for a matrix solve).
  std::vector<double> plan_cost;
  double inv_scale = 1.0;

  [[nodiscard]] bool converged() const { return status == ExactStatus::optimal; }
  // Empty when the plan is optimal; otherwise why it must not be used.
  [[nodiscard]] std::string failure() const {
    return converged() ? std::string() : std::string("network simplex ended with status ") + to_string(status);
  }

  // Dense n x m plan; meant for small problems.
  [[nodiscard]] RowMatrix<double> dense_plan() const {
    RowMatrix<double> p = RowMatrix<double>::Zero(n, m);
    for (const auto& e : plan) p(e.i, e.j) += e.mass;
    return p;
  }
  [[nodiscard]] Eigen::VectorXd row_marginal() const {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    for (const auto& e : plan) r[e.i] += e.mass;
    return r;
  }
  [[nodiscard]] Eigen::VectorXd col_marginal() const {
    Eigen::VectorXd c = Eigen::VectorXd::Zero(m);
    for (const auto& e : plan) c[e.j] += e.mass;
    return c;
  }
  // For each row i, sum_j P_ij D_ij for another n x m matrix D (e.g. the unscaled cost, as
  // the OTDF score needs).
  [[nodiscard]] Eigen::VectorXd row_costs(const ConstMatrixRef<double>& d) const {
    if (d.rows() != n || d.cols() != m) {
      throw InvalidArgument("ExactOutput::row_costs: D is " + std::to_string(d.rows()) + "x" +
                            std::to_string(d.cols()) + ", the plan is " + std::to_string(n) +
                            "x" + std::to_string(m));
    }
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    for (const auto& e : plan) r[e.i] += e.mass * d(e.i, e.j);
    return r;
  }
  // For each row i, sum_j P_ij D_ij with D the solved cost (CostView::scaled, C~) or C = C~ /
  // inv_scale (CostView::unscaled, the default; OTDF's score is minus this). O(plan) time.
  [[nodiscard]] Eigen::VectorXd row_transport_cost(CostView view = CostView::unscaled) const {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    for (std::size_t k = 0; k < plan.size(); ++k) r[plan[k].i] += plan[k].mass * plan_cost[k];
    if (view == CostView::unscaled) r /= inv_scale;
    return r;
  }
  // <P, D>, D = C~ (default) or C.
  [[nodiscard]] double transport_cost(CostView view = CostView::scaled) const {
    return row_transport_cost(view).sum();
  }
};

namespace detail {

inline std::string describe_number(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

inline void validate_weights(const ConstVectorRef<double>& w, const char* name) {
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    const double x = w[k];
    if (std::isnan(x)) {
      throw InvalidArgument(std::string("solve_exact: ") + name + "[" + std::to_string(k) + "] is NaN");
    }
    if (x < 0.0 || !std::isfinite(x)) {
      throw InvalidArgument(std::string("solve_exact: ") + name + "[" + std::to_string(k) + "] = " +
                            describe_number(x) + " (weights must be finite and non-negative)");
    }
  }
}

inline void validate_exact_inputs(const ConstMatrixRef<double>& cost, const ConstVectorRef<double>& a,
                                  const ConstVectorRef<double>& b) {
  if (cost.rows() == 0 || cost.cols() == 0) {
    throw InvalidArgument("solve_exact: cost matrix is empty (" + std::to_string(cost.rows()) + "x" +
                          std::to_string(cost.cols()) + ")");
  }
  if (a.size() != cost.rows()) {
    throw InvalidArgument("solve_exact: a has " + std::to_string(a.size()) +
                          " entries but cost has " + std::to_string(cost.rows()) + " rows");
  }
  if (b.size() != cost.cols()) {
    throw InvalidArgument("solve_exact: b has " + std::to_string(b.size()) +
                          " entries but cost has " + std::to_string(cost.cols()) + " columns");
  }
  if (cost.rows() >= std::numeric_limits<int>::max() / 2 ||
      cost.cols() >= std::numeric_limits<int>::max() / 2) {
    throw InvalidArgument("solve_exact: cost matrix too large for 32-bit node ids");
  }
  validate_weights(a, "a");
  validate_weights(b, "b");
  const double sa = a.sum(), sb = b.sum();
  if (std::abs(sa - sb) > 1e-9 * std::max(sa, sb)) {
    throw InvalidArgument("solve_exact: total masses differ: sum(a) = " + describe_number(sa) +
                          ", sum(b) = " + describe_number(sb));
  }
  // 0 * x is 0 for finite x and NaN otherwise; a vectorised sum (Eigen's allFinite() is a
  // scalar loop) is 0 exactly when every entry is finite. The loop below locates the culprit.
  if ((cost.array() * 0.0).sum() == 0.0) return;
  for (Eigen::Index i = 0; i < cost.rows(); ++i) {
    for (Eigen::Index j = 0; j < cost.cols(); ++j) {
      if (!std::isfinite(cost(i, j))) {
        throw InvalidArgument("solve_exact: cost(" + std::to_string(i) + ", " + std::to_string(j) +
                              ") = " + describe_number(cost(i, j)) + " is not finite");
      }
    }
  }
}

inline std::vector<Eigen::Index> positive_entries(const Eigen::VectorXd& w) {
  std::vector<Eigen::Index> idx;
  idx.reserve(static_cast<std::size_t>(w.size()));
  for (Eigen::Index k = 0; k < w.size(); ++k)
    if (w[k] > 0.0) idx.push_back(k);
  return idx;
}

// Duals of zero-mass bins (not part of the solved problem): the largest values that keep
// u_i + v_j <= C_ij, rows first against the solved columns, then columns against all rows.
inline void fill_removed_duals(const ConstMatrixRef<double>& cost, const std::vector<Eigen::Index>& rows,
                               const std::vector<Eigen::Index>& cols, Eigen::VectorXd& u,
                               Eigen::VectorXd& v) {
  const Eigen::Index n = cost.rows(), m = cost.cols();
  std::vector<char> row_kept(static_cast<std::size_t>(n), 0), col_kept(static_cast<std::size_t>(m), 0);
  for (auto i : rows) row_kept[i] = 1;
  for (auto j : cols) col_kept[j] = 1;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (row_kept[i]) continue;
    double best = std::numeric_limits<double>::infinity();
    for (auto j : cols) best = std::min(best, cost(i, j) - v[j]);
    u[i] = std::isfinite(best) ? best : 0.0;
  }
  for (Eigen::Index j = 0; j < m; ++j) {
    if (col_kept[j]) continue;
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < n; ++i) best = std::min(best, cost(i, j) - u[i]);
    v[j] = best;
  }
}

}  // namespace detail

// Solves the exact OT problem. cost: n x m (any row-major view; a column-major argument is
// copied by Eigen::Ref), a: n, b: m, non-negative with |sum a - sum b| <= 1e-9 max(sum a, sum b);
// b is rescaled to sum(a) (as POT does). Zero-mass bins are removed before solving.
// Throws otdf::InvalidArgument on bad input (the message names the parameter and index).
namespace detail {
inline ExactOutput solve_exact_matrix(const ConstMatrixRef<double>& cost, const ConstVectorRef<double>& a,
                                      const ConstVectorRef<double>& b, const ExactOptions& options) {
  detail::validate_exact_inputs(cost, a, b);
  if (options.max_iterations < 0) {
    throw InvalidArgument("solve_exact: options.max_iterations = " + std::to_string(options.max_iterations) +
                          " (must be >= 0; 0 = no cap)");
  }
  const Eigen::Index n = cost.rows(), m = cost.cols();
  const double mass = a.sum();
  const Eigen::VectorXd a_full = a;
  const Eigen::VectorXd b_full = b.sum() > 0.0 ? Eigen::VectorXd(b * (mass / b.sum())) : Eigen::VectorXd(b);

  ExactOutput out;
  out.n = n;
  out.m = m;
  out.u = Eigen::VectorXd::Zero(n);
  out.v = Eigen::VectorXd::Zero(m);

  const auto rows = detail::positive_entries(a_full);
  const auto cols = detail::positive_entries(b_full);
  if (rows.empty() || cols.empty()) {  // nothing to transport
    detail::fill_removed_duals(cost, rows, cols, out.u, out.v);
    return out;
  }
  const bool compact = static_cast<Eigen::Index>(rows.size()) == n &&
                       static_cast<Eigen::Index>(cols.size()) == m;
  RowMatrix<double> reduced;  // only materialised when zero-mass bins were removed
  const double* cost_ptr = cost.data();
  std::ptrdiff_t stride = cost.outerStride();
  if (!compact) {
    reduced = cost(rows, cols);
    cost_ptr = reduced.data();
    stride = reduced.outerStride();
  }
  const Eigen::VectorXd a_red = a_full(rows), b_red = b_full(cols);
  const int nr = static_cast<int>(rows.size()), mr = static_cast<int>(cols.size());

  detail::BipartiteNetworkSimplex simplex(cost_ptr, stride, nr, mr, a_red.data(), b_red.data());
  const auto result = simplex.run(options.max_iterations);
  simplex.refresh_from_tree(a_red.data(), b_red.data());
  out.iterations = simplex.pivots();
  out.status = result == detail::BipartiteNetworkSimplex::Result::optimal ? ExactStatus::optimal
                                                                          : ExactStatus::max_iterations;

  // Plan = real tree arcs with positive flow; artificial arcs (parent = root) must be empty.
  const int root = simplex.root();
  double artificial = 0.0;
  out.plan.reserve(static_cast<std::size_t>(nr + mr - 1));
  for (int u = 0; u < root; ++u) {
    const int p = simplex.parent(u);
    const double f = simplex.tree_flow(u);
    if (p == root) {
      artificial += std::abs(f);
      continue;
    }
    if (f <= 0.0) continue;
    const int i = u < nr ? u : p, j = (u < nr ? p : u) - nr;
    out.plan.push_back({rows[i], cols[j], f});
  }
  if (out.status == ExactStatus::optimal && artificial > 1e-9 * mass) out.status = ExactStatus::infeasible;
  std::sort(out.plan.begin(), out.plan.end(),
            [](const PlanEntry& x, const PlanEntry& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; });
  out.plan_cost.reserve(out.plan.size());
  for (const auto& e : out.plan) out.plan_cost.push_back(cost(e.i, e.j));
  for (std::size_t k = 0; k < out.plan.size(); ++k) out.cost += out.plan[k].mass * out.plan_cost[k];

  // Duals from LEMON-convention potentials: u_i = -pi_i, v_j = pi_{n+j}.
  for (int i = 0; i < nr; ++i) out.u[rows[i]] = -simplex.potential(i);
  for (int j = 0; j < mr; ++j) out.v[cols[j]] = simplex.potential(nr + j);
  if (options.center_duals) {
    const double shift = (b_full.dot(out.v) - a_full.dot(out.u)) / (2.0 * mass);
    for (auto i : rows) out.u[i] += shift;
    for (auto j : cols) out.v[j] -= shift;
  }
  if (!compact) detail::fill_removed_duals(cost, rows, cols, out.u, out.v);
  return out;
}
}  // namespace detail

// POT-style entry point (ot.emd): a dense cost matrix and the two weight vectors.
inline ExactOutput solve_exact(const ConstMatrixRef<double>& cost, const ConstVectorRef<double>& a,
                               const ConstVectorRef<double>& b, const ExactOptions& options = {}) {
  ExactOutput out = detail::solve_exact_matrix(cost, a, b, options);
  out.errors.push_back((out.col_marginal() - b).lpNorm<1>());
  return out;
}

// The problem form: min <P, C~> over the plans of a balanced LinearProblem (tau_a = tau_b = 1),
// with C~ the geometry's scaled cost (read in place when the geometry stores it, else
// materialised once: the network simplex reads arbitrary entries). The geometry's epsilon is
// not used. row_transport_cost(CostView::unscaled) divides by the geometry's inv_scale.
template <Geometry G>
ExactOutput solve_exact(const LinearProblem<G>& problem, const ExactOptions& options = {}) {
  detail::require(problem.is_balanced(), "NetworkSimplex: solves balanced problems only (tau_a = tau_b = 1), got tau_a = " +
                                             std::to_string(problem.tau_a()) + ", tau_b = " +
                                             std::to_string(problem.tau_b()) + "; use Sinkhorn for unbalanced problems");
  const G& geom = problem.geometry();
  using S = typename G::scalar_type;
  ExactOutput out;
  if constexpr (std::is_same_v<S, double>) {
    if (const RowMatrix<double>* stored = geom.stored_cost()) {
      out = solve_exact(*stored, problem.a(), problem.b(), options);
    } else {
      const RowMatrix<double> c = cost_matrix(geom, CostView::scaled);
      out = solve_exact(c, problem.a(), problem.b(), options);
    }
  } else {
    const RowMatrix<double> c = cost_matrix(geom, CostView::scaled).template cast<double>();
    out = solve_exact(c, problem.a().template cast<double>(), problem.b().template cast<double>(), options);
  }
  out.inv_scale = static_cast<double>(geom.inv_scale());
  return out;
}

// The network simplex as a LinearSolver (ot/solver.hpp): NetworkSimplex(options).solve(problem).
class NetworkSimplex {
 public:
  using options_type = ExactOptions;
  NetworkSimplex() = default;
  explicit NetworkSimplex(ExactOptions options) : opt_(options) {
    detail::require(opt_.max_iterations >= 0, "NetworkSimplex: max_iterations must be >= 0 (0 = no cap), got " +
                                                  std::to_string(opt_.max_iterations));
  }
  template <Geometry G>
  ExactOutput solve(const LinearProblem<G>& problem) const {
    return solve_exact(problem, opt_);
  }
  [[nodiscard]] const ExactOptions& options() const { return opt_; }

 private:
  ExactOptions opt_;
};

static_assert(LinearSolver<NetworkSimplex>);

}  // namespace otdf::ot
