#pragma once
// The OT solver policy.
//
// LinearSolver<S, G>: an object `s` of type S solves a LinearProblem<G> with
//     auto out = s.solve(problem);
// (solve may be non-const: a solver may own reusable buffers, e.g. Sinkhorn's kernel), and
// the output `out` (LinearSolverOutput) provides
//     out.row_marginal()              plan row sums, n            (Eigen vector)
//     out.col_marginal()              plan column sums, m         (Eigen vector)
//     out.row_transport_cost(view)    Σ_j P_ij·D_ij per row, D = C (CostView::unscaled) or C̃
//     out.converged()                 bool
//     out.iterations                  iterations / pivots run (integer)
//     out.errors                      the error record: a range of doubles (marginal errors)
// and, where they exist, potentials (Sinkhorn: f, g; network simplex: the duals u, v).
// Unbalancedness belongs to the problem (tau_a, tau_b < 1, as in ott-jax); a solver that
// only handles balanced problems throws InvalidArgument naming tau_a / tau_b.
//
// Optional members a caller detects with `requires`, and uses when present:
//     s.solve(problem, OutputNeeds{...})   what the caller reads afterwards, so that the
//                                          solver may compute it during the solve
//     s.prefers_online(geometry)           given an online geometry (no stored cost), true
//                                          when solving on it is at least as fast as on a
//                                          stored one (Sinkhorn's kernel path keeps its own K)
//     out.failure()                        non-empty when the output is unusable (e.g. a
//                                          network simplex that did not reach optimality)
//
// Satisfied by Sinkhorn (sinkhorn.hpp; balanced and unbalanced problems) and NetworkSimplex
// (network_simplex.hpp). tests/ot/test_solver_concept.cpp checks both, a user skeleton and
// types that must not satisfy it; docs/ot.md has a skeleton.
#include <concepts>
#include <cstdint>
#include <ranges>
#include <string>
#include <type_traits>

#include "otdf/core/eigen.hpp"
#include "otdf/ot/geometry.hpp"
#include "otdf/ot/problem.hpp"

namespace otdf::ot {

// What a caller will read from a solver output (see the optional solve overload above).
struct OutputNeeds {
  bool row_transport_cost = false;  // row_transport_cost(CostView::unscaled)
};

namespace detail {
template <class V>
concept EigenVector = std::derived_from<std::remove_cvref_t<V>, Eigen::MatrixBase<std::remove_cvref_t<V>>> &&
                      std::remove_cvref_t<V>::ColsAtCompileTime == 1;
}  // namespace detail

template <class O>
concept LinearSolverOutput = requires(const O& o) {
  { o.row_marginal() } -> detail::EigenVector;
  { o.col_marginal() } -> detail::EigenVector;
  { o.row_transport_cost(CostView::unscaled) } -> detail::EigenVector;
  { o.converged() } -> std::convertible_to<bool>;
  { o.iterations } -> std::convertible_to<std::int64_t>;
  requires std::ranges::input_range<decltype(o.errors)>;
  requires std::convertible_to<std::ranges::range_value_t<decltype(o.errors)>, double>;
};

template <class S, class G = PointCloud<Cosine, double>>
concept LinearSolver = Geometry<G> && std::move_constructible<S> && requires(S& s, const LinearProblem<G>& p) {
  { s.solve(p) } -> LinearSolverOutput;
};

// The optional members, as concepts.
template <class S, class G>
concept AcceptsOutputNeeds = requires(S& s, const LinearProblem<G>& p, const OutputNeeds& needs) {
  { s.solve(p, needs) } -> LinearSolverOutput;
};
template <class S, class G>
concept ChoosesGeometryStorage = requires(const S& s, const G& online) {
  { s.prefers_online(online) } -> std::convertible_to<bool>;
};
template <class O>
concept ReportsFailure = requires(const O& o) {
  { o.failure() } -> std::convertible_to<std::string>;
};

// solver.solve(problem, needs) when the solver takes needs, else solver.solve(problem).
template <class S, Geometry G>
  requires LinearSolver<S, G>
auto solve_problem(S& solver, const LinearProblem<G>& problem, const OutputNeeds& needs = {}) {
  if constexpr (AcceptsOutputNeeds<S, G>)
    return solver.solve(problem, needs);
  else
    return solver.solve(problem);
}

}  // namespace otdf::ot
