// Exact OT solver (network simplex): brute force over permutations, LP optimality
// certificates (primal feasibility, dual feasibility, complementary slackness, strong
// duality), zero-mass bins, degenerate cases and bad input.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/network_simplex.hpp"

namespace ot_test_network_simplex {

using otdf::RowMatrix;
using otdf::ot::ExactOutput;
using otdf::ot::ExactStatus;
using otdf::ot::solve_exact;

namespace {

RowMatrix<double> random_cost(otdf::Rng& rng, int n, int m) {
  RowMatrix<double> c(n, m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) c(i, j) = rng.uniform();
  return c;
}

// Integer costs in {0, ..., levels - 1}: many ties. (A plain loop: Eigen's AVX-512 floor
// trips a false -Wmaybe-uninitialized in g++ 12.)
RowMatrix<double> integer_cost(otdf::Rng& rng, int n, int m, int levels) {
  RowMatrix<double> c(n, m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) c(i, j) = static_cast<double>(rng.below(static_cast<std::uint64_t>(levels)));
  return c;
}

Eigen::VectorXd random_weights(otdf::Rng& rng, int n, double total) {
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) w[i] = 0.05 + rng.uniform();
  return w * (total / w.sum());
}

// Every optimality certificate of the LP, with tolerances relative to the problem scale.
void check_certificates(const RowMatrix<double>& c, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                        const ExactOutput& out) {
  const double mass = a.sum();
  const double scale = std::max(1.0, c.cwiseAbs().maxCoeff());
  REQUIRE(out.status == ExactStatus::optimal);
  CHECK(out.n == c.rows());
  CHECK(out.m == c.cols());
  CHECK(static_cast<Eigen::Index>(out.plan.size()) <= c.rows() + c.cols() - 1);
  CHECK((out.row_marginal() - a).cwiseAbs().maxCoeff() <= 1e-12 * mass);
  CHECK((out.col_marginal() - b).cwiseAbs().maxCoeff() <= 1e-12 * mass);
  double cost = 0.0;
  for (const auto& e : out.plan) {
    CHECK(e.mass > 0.0);
    cost += e.mass * c(e.i, e.j);
    CHECK(std::abs(out.u[e.i] + out.v[e.j] - c(e.i, e.j)) <= 1e-10 * scale);  // slackness
  }
  CHECK(out.cost == doctest::Approx(cost).epsilon(1e-12));
  double worst_violation = 0.0;
  for (Eigen::Index i = 0; i < c.rows(); ++i)
    for (Eigen::Index j = 0; j < c.cols(); ++j)
      worst_violation = std::max(worst_violation, out.u[i] + out.v[j] - c(i, j));
  CHECK(worst_violation <= 1e-10 * scale);  // dual feasibility
  const double dual = a.dot(out.u) + b.dot(out.v);
  CHECK(std::abs(dual - out.cost) <= 1e-10 * scale * mass);  // strong duality
}

double brute_force_assignment(const RowMatrix<double>& c) {
  const int n = static_cast<int>(c.rows());
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += c(i, perm[i]);
    best = std::min(best, s);
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best;
}

}  // namespace

TEST_CASE("uniform assignment problems match brute force over all permutations") {
  otdf::Rng rng(7);
  for (int n = 1; n <= 7; ++n) {
    for (int trial = 0; trial < 6; ++trial) {
      RowMatrix<double> c = random_cost(rng, n, n);
      if (trial == 1) c = integer_cost(rng, n, n, 4);  // many ties
      if (trial == 2) c.array() -= 0.5;               // negative costs are fine
      const Eigen::VectorXd w = Eigen::VectorXd::Constant(n, 1.0 / n);
      const ExactOutput out = solve_exact(c, w, w);
      CAPTURE(n);
      CAPTURE(trial);
      CHECK(out.cost == doctest::Approx(brute_force_assignment(c) / n).epsilon(1e-12));
      check_certificates(c, w, w, out);
    }
  }
}

TEST_CASE("random rectangular non-uniform problems satisfy all optimality certificates") {
  otdf::Rng rng(11);
  const int shapes[][2] = {{1, 5}, {5, 1}, {3, 8}, {8, 3}, {17, 9}, {40, 25}, {60, 120}, {150, 70}};
  for (const auto& shape : shapes) {
    const int n = shape[0], m = shape[1];
    const RowMatrix<double> c = random_cost(rng, n, m) * 3.0;
    const Eigen::VectorXd a = random_weights(rng, n, 2.5), b = random_weights(rng, m, 2.5);
    CAPTURE(n);
    CAPTURE(m);
    const ExactOutput out = solve_exact(c, a, b);
    check_certificates(c, a, b, out);
    CHECK(out.iterations > 0);
  }
}

TEST_CASE("the plan is the same on a strided view and on a compact copy") {
  otdf::Rng rng(3);
  const RowMatrix<double> big = random_cost(rng, 30, 40);
  const auto view = big.block(2, 5, 20, 30);
  const RowMatrix<double> copy = view;
  const Eigen::VectorXd a = random_weights(rng, 20, 1.0), b = random_weights(rng, 30, 1.0);
  const ExactOutput x = solve_exact(view, a, b), y = solve_exact(copy, a, b);
  const Eigen::MatrixXd column_major = view;  // Eigen::Ref makes a row-major temporary
  CHECK(solve_exact(column_major, a, b).cost == x.cost);
  CHECK(x.cost == y.cost);
  REQUIRE(x.plan.size() == y.plan.size());
  for (std::size_t k = 0; k < x.plan.size(); ++k) {
    CHECK(x.plan[k].i == y.plan[k].i);
    CHECK(x.plan[k].j == y.plan[k].j);
    CHECK(x.plan[k].mass == y.plan[k].mass);
  }
}

TEST_CASE("zero-mass bins are removed and mapped back") {
  otdf::Rng rng(5);
  const int n = 12, m = 9;
  const RowMatrix<double> c = random_cost(rng, n, m);
  Eigen::VectorXd a = random_weights(rng, n, 1.0), b = random_weights(rng, m, 1.0);
  for (int i : {0, 4, 11}) a[i] = 0.0;
  for (int j : {3, 8}) b[j] = 0.0;
  a /= a.sum();
  b /= b.sum();
  const ExactOutput out = solve_exact(c, a, b);
  check_certificates(c, a, b, out);
  for (const auto& e : out.plan) {
    CHECK(a[e.i] > 0.0);
    CHECK(b[e.j] > 0.0);
  }
  // Same optimum as the problem without those bins.
  std::vector<Eigen::Index> rows, cols;
  for (int i = 0; i < n; ++i)
    if (a[i] > 0) rows.push_back(i);
  for (int j = 0; j < m; ++j)
    if (b[j] > 0) cols.push_back(j);
  const RowMatrix<double> c_red = c(rows, cols);
  const Eigen::VectorXd a_red = a(rows), b_red = b(cols);
  CHECK(solve_exact(c_red, a_red, b_red).cost == doctest::Approx(out.cost).epsilon(1e-12));

  SUBCASE("all mass zero: empty plan, zero cost, feasible duals") {
    const ExactOutput z = solve_exact(c, Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(m));
    CHECK(z.plan.empty());
    CHECK(z.cost == 0.0);
    CHECK(z.status == ExactStatus::optimal);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) CHECK(z.u[i] + z.v[j] <= c(i, j) + 1e-15);
  }
}

TEST_CASE("degenerate problems") {
  otdf::Rng rng(9);
  SUBCASE("1 x 1") {
    RowMatrix<double> c(1, 1);
    c(0, 0) = 2.5;
    const Eigen::VectorXd w = Eigen::VectorXd::Constant(1, 0.7);
    const ExactOutput out = solve_exact(c, w, w);
    REQUIRE(out.plan.size() == 1);
    CHECK(out.plan[0].mass == doctest::Approx(0.7));
    CHECK(out.cost == doctest::Approx(1.75));
    check_certificates(c, w, w, out);
  }
  SUBCASE("one row: the plan is b") {
    const RowMatrix<double> c = random_cost(rng, 1, 6);
    const Eigen::VectorXd a = Eigen::VectorXd::Constant(1, 1.0), b = random_weights(rng, 6, 1.0);
    const ExactOutput out = solve_exact(c, a, b);
    CHECK((out.dense_plan().row(0).transpose() - b).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK(out.cost == doctest::Approx(c.row(0).dot(b)));
    check_certificates(c, a, b, out);
  }
  SUBCASE("one column: the plan is a") {
    const RowMatrix<double> c = random_cost(rng, 6, 1);
    const Eigen::VectorXd a = random_weights(rng, 6, 1.0), b = Eigen::VectorXd::Constant(1, 1.0);
    const ExactOutput out = solve_exact(c, a, b);
    CHECK((out.dense_plan().col(0) - a).cwiseAbs().maxCoeff() <= 1e-15);
    check_certificates(c, a, b, out);
  }
  SUBCASE("all-equal costs: every feasible plan is optimal") {
    const RowMatrix<double> c = RowMatrix<double>::Constant(7, 4, 0.3);
    const Eigen::VectorXd a = random_weights(rng, 7, 1.0), b = random_weights(rng, 4, 1.0);
    const ExactOutput out = solve_exact(c, a, b);
    CHECK(out.cost == doctest::Approx(0.3));
    check_certificates(c, a, b, out);
  }
  SUBCASE("ties: two equally good assignments") {
    RowMatrix<double> c(2, 2);
    c << 0.0, 1.0, 1.0, 0.0;
    c.array() += 1.0;
    RowMatrix<double> t = RowMatrix<double>::Ones(2, 2);
    const Eigen::VectorXd w = Eigen::VectorXd::Constant(2, 0.5);
    check_certificates(t, w, w, solve_exact(t, w, w));
    const ExactOutput out = solve_exact(c, w, w);
    CHECK(out.cost == doctest::Approx(1.0));
    check_certificates(c, w, w, out);
  }
  SUBCASE("integer costs with many ties, rectangular") {
    const RowMatrix<double> c = integer_cost(rng, 30, 20, 3);
    const Eigen::VectorXd a = Eigen::VectorXd::Constant(30, 1.0 / 30), b = Eigen::VectorXd::Constant(20, 1.0 / 20);
    check_certificates(c, a, b, solve_exact(c, a, b));
  }
}

TEST_CASE("plan accessors") {
  otdf::Rng rng(13);
  const RowMatrix<double> c = random_cost(rng, 8, 5);
  const Eigen::VectorXd a = random_weights(rng, 8, 1.0), b = random_weights(rng, 5, 1.0);
  const ExactOutput out = solve_exact(c, a, b);
  const RowMatrix<double> p = out.dense_plan();
  CHECK((p.rowwise().sum() - out.row_marginal()).cwiseAbs().maxCoeff() <= 1e-15);
  CHECK((p.colwise().sum().transpose() - out.col_marginal()).cwiseAbs().maxCoeff() <= 1e-15);
  CHECK((p.array() * c.array()).sum() == doctest::Approx(out.cost).epsilon(1e-14));
  const RowMatrix<double> d = random_cost(rng, 8, 5);
  const Eigen::VectorXd expected = (p.array() * d.array()).rowwise().sum();
  CHECK((out.row_costs(d) - expected).cwiseAbs().maxCoeff() <= 1e-15);
  CHECK_THROWS_AS((void)out.row_costs(random_cost(rng, 5, 8)), otdf::InvalidArgument);
  for (std::size_t k = 1; k < out.plan.size(); ++k) {  // sorted by (i, j)
    const auto& x = out.plan[k - 1];
    const auto& y = out.plan[k];
    CHECK((x.i < y.i || (x.i == y.i && x.j < y.j)));
  }
}

TEST_CASE("duals are centred unless asked otherwise") {
  otdf::Rng rng(17);
  const RowMatrix<double> c = random_cost(rng, 9, 6);
  const Eigen::VectorXd a = random_weights(rng, 9, 1.0), b = random_weights(rng, 6, 1.0);
  const ExactOutput centred = solve_exact(c, a, b);
  CHECK(a.dot(centred.u) == doctest::Approx(b.dot(centred.v)));
  otdf::ot::ExactOptions raw;
  raw.center_duals = false;
  const ExactOutput plain = solve_exact(c, a, b, raw);
  check_certificates(c, a, b, plain);
  CHECK(plain.cost == centred.cost);
}

TEST_CASE("an iteration cap is reported as max_iterations") {
  otdf::Rng rng(19);
  const RowMatrix<double> c = random_cost(rng, 40, 30);
  const Eigen::VectorXd a = random_weights(rng, 40, 1.0), b = random_weights(rng, 30, 1.0);
  otdf::ot::ExactOptions capped;
  capped.max_iterations = 3;
  const ExactOutput out = solve_exact(c, a, b, capped);
  CHECK(out.status == ExactStatus::max_iterations);
  CHECK_FALSE(out.converged());
  CHECK(out.iterations == 3);
  CHECK(solve_exact(c, a, b).converged());
}

TEST_CASE("masses equal up to 1e-9 are accepted and b is rescaled to sum(a)") {
  otdf::Rng rng(23);
  const RowMatrix<double> c = random_cost(rng, 6, 7);
  const Eigen::VectorXd a = random_weights(rng, 6, 1.0);
  const Eigen::VectorXd b = random_weights(rng, 7, 1.0 + 5e-10);
  const ExactOutput out = solve_exact(c, a, b);
  CHECK(out.converged());
  CHECK((out.row_marginal() - a).cwiseAbs().maxCoeff() <= 1e-12);
  CHECK((out.col_marginal() - b).cwiseAbs().maxCoeff() <= 1e-9);
}

TEST_CASE("bad input is rejected with a message naming the culprit") {
  otdf::Rng rng(29);
  const RowMatrix<double> c = random_cost(rng, 4, 3);
  const Eigen::VectorXd a = Eigen::VectorXd::Constant(4, 0.25), b = Eigen::VectorXd::Constant(3, 1.0 / 3);
  auto message = [&](const RowMatrix<double>& cc, const Eigen::VectorXd& aa, const Eigen::VectorXd& bb) {
    try {
      (void)solve_exact(cc, aa, bb);
    } catch (const otdf::InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto contains = [](const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; };

  CHECK(contains(message(c, a * 1.01, b), "sum(a)"));
  CHECK(contains(message(c, a, b * 1.01), "sum(b)"));
  Eigen::VectorXd bad = a;
  bad[2] = -0.1;
  bad[3] = 0.45;
  CHECK(contains(message(c, bad, b), "a[2]"));
  bad = a;
  bad[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK(contains(message(c, bad, b), "a[1] is NaN"));
  Eigen::VectorXd badb = b;
  badb[0] = std::numeric_limits<double>::infinity();
  CHECK(contains(message(c, a, badb), "b[0]"));
  badb = b;
  badb[2] = -1e-3;
  CHECK(contains(message(c, a, badb), "b[2]"));
  CHECK(contains(message(c, Eigen::VectorXd::Constant(3, 1.0 / 3), b), "a has 3 entries"));
  CHECK(contains(message(c, a, Eigen::VectorXd::Constant(4, 0.25)), "b has 4 entries"));
  CHECK(contains(message(RowMatrix<double>(0, 3), Eigen::VectorXd(0), b), "empty"));
  RowMatrix<double> nan_cost = c;
  nan_cost(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(contains(message(nan_cost, a, b), "cost(2, 1)"));
  RowMatrix<double> inf_cost = c;
  inf_cost(0, 2) = -std::numeric_limits<double>::infinity();
  CHECK(contains(message(inf_cost, a, b), "cost(0, 2)"));
  CHECK(message(c, a, b) == "no error");
  otdf::ot::ExactOptions negative_cap;
  negative_cap.max_iterations = -1;
  CHECK_THROWS_WITH_AS((void)solve_exact(c, a, b, negative_cap), doctest::Contains("max_iterations"),
                       otdf::InvalidArgument);
}

TEST_CASE("solves are deterministic") {
  otdf::Rng rng(31);
  const RowMatrix<double> c = random_cost(rng, 50, 35);
  const Eigen::VectorXd a = random_weights(rng, 50, 1.0), b = random_weights(rng, 35, 1.0);
  const ExactOutput x = solve_exact(c, a, b), y = solve_exact(c, a, b);
  CHECK(x.cost == y.cost);
  CHECK(x.iterations == y.iterations);
  CHECK(x.u == y.u);
  CHECK(x.v == y.v);
}

}  // namespace ot_test_network_simplex
