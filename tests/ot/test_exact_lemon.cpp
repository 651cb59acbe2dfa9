// Cross-check of otdf's exact OT solver against an independent implementation: LEMON's
// NetworkSimplex on an explicit bipartite ListDigraph. LEMON wants integral supplies, so
// the marginals are random integers (some zero) and otdf gets the same integers divided by
// their total; costs are doubles for both. The optimal costs must agree to ~1e-9 relative.
#include <doctest/doctest.h>

#include <cstdint>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/network_simplex.hpp"

#ifdef OTDF_HAVE_LEMON
#include <lemon/list_graph.h>
#include <lemon/network_simplex.h>
#endif

namespace ot_test_exact_lemon {

namespace {

using otdf::RowMatrix;

// Random positive integers (a few zeros when `with_zeros`) with a prescribed total.
std::vector<long long> integer_marginal(otdf::Rng& rng, int size, long long total, bool with_zeros) {
  std::vector<long long> w(static_cast<std::size_t>(size), 0);
  long long sum = 0;
  for (auto& x : w) {
    x = (with_zeros && rng.uniform() < 0.15) ? 0 : 1 + static_cast<long long>(rng.below(1000));
    sum += x;
  }
  if (sum == 0) w[0] = sum = 1;
  // Rescale to `total` with integer rounding, then fix the remainder on a positive entry.
  long long acc = 0;
  for (auto& x : w) {
    x = x * total / sum;
    acc += x;
  }
  for (auto& x : w) {
    if (x > 0 || acc == 0) {
      x += total - acc;
      break;
    }
  }
  return w;
}

#ifdef OTDF_HAVE_LEMON
double lemon_optimal_cost(const RowMatrix<double>& c, const std::vector<long long>& a,
                          const std::vector<long long>& b) {
  lemon::ListDigraph g;
  const int n = static_cast<int>(c.rows()), m = static_cast<int>(c.cols());
  std::vector<lemon::ListDigraph::Node> src, dst;
  for (int i = 0; i < n; ++i) src.push_back(g.addNode());
  for (int j = 0; j < m; ++j) dst.push_back(g.addNode());
  lemon::ListDigraph::ArcMap<double> cost(g);
  lemon::ListDigraph::NodeMap<long long> supply(g);
  for (int i = 0; i < n; ++i) supply[src[i]] = a[i];
  for (int j = 0; j < m; ++j) supply[dst[j]] = -b[j];
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) cost[g.addArc(src[i], dst[j])] = c(i, j);
  lemon::NetworkSimplex<lemon::ListDigraph, long long, double> ns(g);
  ns.costMap(cost).supplyMap(supply);
  REQUIRE(ns.run() == lemon::NetworkSimplex<lemon::ListDigraph, long long, double>::OPTIMAL);
  return ns.totalCost<double>();
}
#endif

}  // namespace

TEST_CASE("optimal costs agree with LEMON's NetworkSimplex on rectangular non-uniform problems") {
#ifndef OTDF_HAVE_LEMON
  MESSAGE("LEMON not found at configure time; skipping the cross-check");
  return;
#else
  otdf::Rng rng(2024);
  const int shapes[][2] = {{2, 3}, {7, 4}, {13, 29}, {31, 17}, {50, 80}, {120, 45}, {90, 200}};
  for (const auto& shape : shapes) {
    for (int trial = 0; trial < 3; ++trial) {
      const int n = shape[0], m = shape[1];
      RowMatrix<double> c(n, m);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j)
          c(i, j) = trial == 2 ? static_cast<double>(rng.below(5)) : rng.normal(0.0, 2.0);  // ties / signs
      const long long total = 1000000;
      const auto a_int = integer_marginal(rng, n, total, trial == 1);
      const auto b_int = integer_marginal(rng, m, total, trial == 1);
      Eigen::VectorXd a(n), b(m);
      for (int i = 0; i < n; ++i) a[i] = static_cast<double>(a_int[i]) / total;
      for (int j = 0; j < m; ++j) b[j] = static_cast<double>(b_int[j]) / total;

      const auto out = otdf::ot::solve_exact(c, a, b);
      const double reference = lemon_optimal_cost(c, a_int, b_int) / total;
      CAPTURE(n);
      CAPTURE(m);
      CAPTURE(trial);
      REQUIRE(out.converged());
      CHECK(out.cost == doctest::Approx(reference).epsilon(1e-9));
      CHECK(static_cast<Eigen::Index>(out.plan.size()) <= n + m - 1);
      CHECK((out.row_marginal() - a).cwiseAbs().maxCoeff() <= 1e-12);
      CHECK((out.col_marginal() - b).cwiseAbs().maxCoeff() <= 1e-12);
    }
  }
#endif
}

TEST_CASE("uniform weights (highly degenerate pivots) agree with LEMON") {
#ifndef OTDF_HAVE_LEMON
  MESSAGE("LEMON not found at configure time; skipping the cross-check");
  return;
#else
  otdf::Rng rng(77);
  const int shapes[][2] = {{60, 40}, {45, 100}, {128, 64}};
  for (const auto& shape : shapes) {
    const int n = shape[0], m = shape[1];
    RowMatrix<double> c(n, m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) c(i, j) = rng.uniform();
    const long long total = static_cast<long long>(n) * m;  // divisible by n and m
    const std::vector<long long> a_int(static_cast<std::size_t>(n), total / n), b_int(static_cast<std::size_t>(m), total / m);
    const Eigen::VectorXd a = Eigen::VectorXd::Constant(n, 1.0 / n), b = Eigen::VectorXd::Constant(m, 1.0 / m);
    const auto out = otdf::ot::solve_exact(c, a, b);
    CAPTURE(n);
    CAPTURE(m);
    REQUIRE(out.converged());
    CHECK(out.cost == doctest::Approx(lemon_optimal_cost(c, a_int, b_int) / total).epsilon(1e-9));
  }
#endif
}

}  // namespace ot_test_exact_lemon
