// The solver policy (ot/solver.hpp) and the scorer's cost/solver objects:
//   - LinearSolver holds for Sinkhorn (balanced and unbalanced problems are one problem type),
//     NetworkSimplex and a user skeleton solver, and fails for types that are not solvers;
//   - deviation_scores with a cost that has state equals a hand computation;
//   - deviation_scores with the network simplex gives -sum_j P_ij C_ij of the brute-force optimum.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/ot/network_simplex.hpp"
#include "otdf/ot/sinkhorn.hpp"
#include "otdf/ot/solver.hpp"
#include "sinkhorn_test_util.hpp"
#include "../error_of.hpp"

namespace ot_test_solver_concept {

using namespace otdf;
using namespace otdf::ot;
using Mat = RowMatrix<double>;
using sinkhorn_test::gaussian;
using otdf::test::error_of;

namespace {

// ---- a user skeleton solver: the independent coupling P = a b^T (no optimisation) ----------
struct ProductCoupling {
  struct Output {
    Eigen::VectorXd a, b, row_cost;  // row_cost: sum_j a_i b_j C_ij (unscaled C)
    double inv_scale = 1.0;
    int iterations = 0;
    std::vector<double> errors{0.0};
    [[nodiscard]] Eigen::VectorXd row_marginal() const { return a * b.sum(); }
    [[nodiscard]] Eigen::VectorXd col_marginal() const { return b * a.sum(); }
    [[nodiscard]] Eigen::VectorXd row_transport_cost(CostView view) const {
      return view == CostView::unscaled ? row_cost : Eigen::VectorXd(row_cost * inv_scale);
    }
    [[nodiscard]] bool converged() const { return true; }
  };
  template <Geometry G>
    requires std::same_as<typename G::scalar_type, double>
  Output solve(const LinearProblem<G>& p) {
    const Mat c = cost_matrix(p.geometry(), CostView::unscaled);
    return {p.a(), p.b(), p.a().cwiseProduct(c * p.b()), p.geometry().inv_scale()};
  }
};

// The same coupling with float outputs: the concept asks for any Eigen vector, so the scorer
// must take float vectors as well as double ones.
struct ProductCouplingFloat {
  struct Output {
    Eigen::VectorXf a, b, row_cost;
    int iterations = 0;
    std::vector<double> errors{0.0};
    [[nodiscard]] Eigen::VectorXf row_marginal() const { return a * b.sum(); }
    [[nodiscard]] Eigen::VectorXf col_marginal() const { return b * a.sum(); }
    [[nodiscard]] Eigen::VectorXf row_transport_cost(CostView) const { return row_cost; }
    [[nodiscard]] bool converged() const { return true; }
  };
  template <Geometry G>
  Output solve(const LinearProblem<G>& p) {
    const auto o = ProductCoupling{}.solve(p);
    Output out;
    out.a = o.a.template cast<float>();
    out.b = o.b.template cast<float>();
    out.row_cost = o.row_cost.template cast<float>();
    return out;
  }
};

// A per-pair cost that is NaN at one pair (a user's bug): refused, naming the entry.
struct NanAtOnePair {
  double operator()(const ConstRowRef<double>& x, const ConstRowRef<double>& y) const {
    if (x[0] == 2.0 && y[0] == 7.0) return std::nan("");
    return (x - y).squaredNorm();
  }
};

// ---- types that are not solvers ----------------------------------------------------------
struct NoSolve {};
struct CallOnly {  // ott's call syntax only: the concept asks for solve()
  template <Geometry G>
  SinkhornOutput<G> operator()(const LinearProblem<G>& p) const {
    return sinkhorn(p);
  }
};
struct WrongOutput {  // solve() returns something that is not a solver output
  template <Geometry G>
  double solve(const LinearProblem<G>&) {
    return 0.0;
  }
};
struct OutputWithoutConverged {
  struct Output {
    Eigen::VectorXd r;
    int iterations = 0;
    std::vector<double> errors;
    [[nodiscard]] Eigen::VectorXd row_marginal() const { return r; }
    [[nodiscard]] Eigen::VectorXd col_marginal() const { return r; }
    [[nodiscard]] Eigen::VectorXd row_transport_cost(CostView) const { return r; }
    bool converged = true;  // a data member, not converged()
  };
  template <Geometry G>
  Output solve(const LinearProblem<G>&) {
    return {};
  }
};

using Cloud = PointCloud<Cosine, double>;

static_assert(LinearSolver<Sinkhorn, Cloud>);                        // balanced and unbalanced problems
static_assert(LinearSolver<Sinkhorn, PointCloud<Euclidean, float>>);  // any geometry
static_assert(LinearSolver<NetworkSimplex, Cloud>);
static_assert(LinearSolver<NetworkSimplex, PointCloud<SqEuclidean, float>>);
static_assert(LinearSolver<ProductCoupling, Cloud>);
static_assert(LinearSolverOutput<SinkhornOutput<Cloud>> && LinearSolverOutput<ExactOutput>);
// the optional members
static_assert(AcceptsOutputNeeds<Sinkhorn, Cloud> && !AcceptsOutputNeeds<NetworkSimplex, Cloud>);
static_assert(ChoosesGeometryStorage<Sinkhorn, Cloud> && !ChoosesGeometryStorage<NetworkSimplex, Cloud>);
static_assert(ReportsFailure<ExactOutput> && !ReportsFailure<SinkhornOutput<Cloud>>);
// negative cases
static_assert(!LinearSolver<NoSolve, Cloud>);
static_assert(!LinearSolver<CallOnly, Cloud>);
static_assert(!LinearSolver<WrongOutput, Cloud>);
static_assert(!LinearSolver<OutputWithoutConverged, Cloud>);
static_assert(!LinearSolver<ProductCoupling, PointCloud<Cosine, float>>);  // its solve is double only
static_assert(!LinearSolverOutput<double>);

// deviation_scores accepts exactly the solvers (and costs) the concepts accept.
template <class Cost, class Solver>
constexpr bool scores_accept = requires(const Mat& x, const Cost& c, Solver s, const ScoreOptions& o) {
  deviation_scores(x, x, c, s, o);
};
static_assert(scores_accept<Cosine, Sinkhorn> && scores_accept<SqEuclidean, NetworkSimplex>);
static_assert(scores_accept<Euclidean, ProductCoupling>);
static_assert(!scores_accept<Cosine, NoSolve> && !scores_accept<Cosine, CallOnly>);
static_assert(!scores_accept<NoSolve, Sinkhorn>);  // not a cost

// ---- the geometry skeleton of docs/concepts.md: a problem posed by its cost matrix ---------
struct MatrixGeometry {
  using scalar_type = double;
  const RowMatrix<double>* c;  // C~ = C (inv_scale 1)
  double eps;
  Index n() const { return c->rows(); }
  Index m() const { return c->cols(); }
  double epsilon() const { return eps; }
  double inv_scale() const { return 1.0; }
  double max_scaled_cost() const { return c->maxCoeff(); }
  double min_scaled_cost() const { return c->minCoeff(); }
  int threads() const { return 0; }
  const RowMatrix<double>* stored_cost() const { return c; }
  void cost_rows(Index r0, RowMap<double> out, CostView) const { out = c->middleRows(r0, out.rows()); }
};
static_assert(Geometry<MatrixGeometry>);
static_assert(LinearSolver<Sinkhorn, MatrixGeometry> && LinearSolver<NetworkSimplex, MatrixGeometry> &&
              LinearSolver<ProductCoupling, MatrixGeometry>);
static_assert(!Geometry<NoSolve>);

// ---- a cost with state: squared Euclidean with per-feature weights ------------------------
struct WeightedSqEuclidean {
  std::vector<double> w;
  double operator()(const ConstRowRef<double>& x, const ConstRowRef<double>& y) const {
    double c = 0;
    for (Index k = 0; k < x.size(); ++k) c += w[static_cast<std::size_t>(k)] * (x[k] - y[k]) * (x[k] - y[k]);
    return c;
  }
};
static_assert(CostFunction<WeightedSqEuclidean, double> && !BlockCostFunction<WeightedSqEuclidean, double>);

Mat rows(std::initializer_list<std::initializer_list<double>> r) {
  Mat m(static_cast<Index>(r.size()), static_cast<Index>(r.begin()->size()));
  Index i = 0;
  for (const auto& row : r) {
    Index k = 0;
    for (double v : row) m(i, k++) = v;
    ++i;
  }
  return m;
}

}  // namespace

TEST_CASE("a user solver with float outputs scores through deviation_scores (cast, not a compile error)") {
  static_assert(LinearSolver<ProductCouplingFloat, Cloud>);
  Rng rng(4);
  const Mat xs = gaussian(12, 3, rng), xt = gaussian(9, 3, rng);
  ProductCoupling d;
  ProductCouplingFloat f;
  for (auto rule : {ScoreRule::otdf, ScoreRule::uotdf}) {
    ScoreOptions o;
    o.rule = rule;
    if (rule == ScoreRule::uotdf) o.tau_a = 0.5;  // reads the row marginal (relaxed problem)
    const auto sd = deviation_scores(xs, xt, SqEuclidean{}, d, o).score;
    const auto sf = deviation_scores(xs, xt, SqEuclidean{}, f, o).score;
    REQUIRE(sf.size() == 12);
    CHECK((sf - sd).cwiseAbs().maxCoeff() <= 1e-6 * std::max(1.0, sd.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("a NaN cost entry is refused, naming the entry (max and min skip NaN; every score would be NaN)") {
  Mat xs(5, 1), xt(9, 1);
  xs << 0.0, 1.0, 3.0, 5.0, 2.0;  // only source row 4 meets target row 7 (x = 2, y = 7)
  for (Index j = 0; j < 9; ++j) xt(j, 0) = static_cast<double>(j);
  ScoreOptions o;
  o.chunk = 3;  // row 4 is local row 1 of the second chunk: both are in the message
  for (bool relative : {true, false}) {
    o.epsilon = relative ? 0.05 : 0.1;
    o.relative_epsilon = relative;
    const std::string want = "cost(1, 7) is NaN (source row 4, target row 7)";
    CHECK(error_of([&] { (void)deviation_scores(xs, xt, NanAtOnePair{}, Sinkhorn{}, o); }).find(want) != std::string::npos);
    CHECK(error_of([&] { (void)deviation_scores(xs, xt, NanAtOnePair{}, NetworkSimplex{}, o); }).find(want) !=
          std::string::npos);
  }
  CHECK_THROWS_AS((void)deviation_scores(xs, xt, NanAtOnePair{}, Sinkhorn{}, o), DataError);
}

TEST_CASE("a stateful cost object: one target point forces the plan, so score_i = -(1/n) c_w(x_i, y)") {
  const Mat xs = rows({{0.0, 0.0}, {1.0, 2.0}, {-1.0, 0.5}});
  const Mat xt = rows({{0.5, 1.0}});
  const WeightedSqEuclidean cost{{4.0, 0.25}};
  ScoreOptions opt;
  opt.chunk = 0;
  const auto r = deviation_scores(xs, xt, cost, Sinkhorn{}, opt);
  // by hand: c = 4 dx^2 + dy^2 / 4
  const double expect[3] = {-(4 * 0.25 + 0.25 * 1.0) / 3, -(4 * 0.25 + 0.25 * 1.0) / 3,
                            -(4 * 2.25 + 0.25 * 0.25) / 3};
  for (Index i = 0; i < 3; ++i) CHECK(r.score[i] == doctest::Approx(expect[i]).epsilon(1e-12));
  // the same through the exact solver and through the skeleton solver
  const auto e = deviation_scores(xs, xt, cost, NetworkSimplex{}, opt);
  const auto p = deviation_scores(xs, xt, cost, ProductCoupling{}, opt);
  for (Index i = 0; i < 3; ++i) {
    CHECK(e.score[i] == doctest::Approx(expect[i]).epsilon(1e-12));
    CHECK(p.score[i] == doctest::Approx(expect[i]).epsilon(1e-12));
  }
}

TEST_CASE("a stateful cost object: its weights decide the exact assignment") {
  // x0 = (0,0), x1 = (1,2); y0 = (1,0), y1 = (0,1); c = w1 dx^2 + w2 dy^2:
  // C00 = w1, C01 = w2, C10 = 4 w2, C11 = w1 + w2.
  //   w = (4, 1): identity 9 > swap 5  -> P = swap / 2: scores (-C01/2, -C10/2) = (-0.5, -2)
  //   w = (1, 4): identity 6 < swap 20 -> P = id / 2:   scores (-C00/2, -C11/2) = (-0.5, -2.5)
  const Mat xs = rows({{0.0, 0.0}, {1.0, 2.0}}), xt = rows({{1.0, 0.0}, {0.0, 1.0}});
  ScoreOptions opt;
  opt.scale = CostScale::none();
  const auto a = deviation_scores(xs, xt, WeightedSqEuclidean{{4.0, 1.0}}, NetworkSimplex{}, opt);
  CHECK(a.score[0] == doctest::Approx(-0.5).epsilon(1e-14));
  CHECK(a.score[1] == doctest::Approx(-2.0).epsilon(1e-14));
  const auto b = deviation_scores(xs, xt, WeightedSqEuclidean{{1.0, 4.0}}, NetworkSimplex{}, opt);
  CHECK(b.score[0] == doctest::Approx(-0.5).epsilon(1e-14));
  CHECK(b.score[1] == doctest::Approx(-2.5).epsilon(1e-14));
  // the scores use the unscaled cost: max-cost scaling changes nothing for the exact plan
  const auto c = deviation_scores(xs, xt, WeightedSqEuclidean{{1.0, 4.0}}, NetworkSimplex{}, ScoreOptions{});
  CHECK((c.score - b.score).cwiseAbs().maxCoeff() < 1e-15);
}

TEST_CASE("the network simplex through deviation_scores: -sum_j P_ij C_ij of the brute-force optimum") {
  const Index n = 5;
  const Mat xs = gaussian(n, 3, 41), xt = gaussian(n, 3, 42);
  Mat c(n, n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) c(i, j) = (xs.row(i) - xt.row(j)).squaredNorm();
  // uniform weights, n = m: an optimal plan is a permutation with mass 1/n (Birkhoff)
  std::vector<Index> perm(static_cast<std::size_t>(n)), best;
  std::iota(perm.begin(), perm.end(), Index(0));
  double best_cost = std::numeric_limits<double>::infinity();
  do {
    double t = 0;
    for (Index i = 0; i < n; ++i) t += c(i, perm[static_cast<std::size_t>(i)]);
    if (t < best_cost) best_cost = t, best = perm;
  } while (std::next_permutation(perm.begin(), perm.end()));
  for (const auto scale : {CostScale::none(), CostScale::max_cost()}) {
    ScoreOptions opt;
    opt.scale = scale;
    const auto r = deviation_scores(xs, xt, SqEuclidean{}, NetworkSimplex{}, opt);
    REQUIRE(r.chunks.size() == 1);
    CHECK(r.chunks[0].converged);
    CHECK(r.chunks[0].error < 1e-14);
    for (Index i = 0; i < n; ++i)
      CHECK(r.score[i] == doctest::Approx(-c(i, best[static_cast<std::size_t>(i)]) / n).epsilon(1e-12));
  }
  // and it matches the POT-style matrix entry point on the same matrix
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(n, 1.0 / n);
  CHECK(solve_exact(c, w, w).cost == doctest::Approx(best_cost / n).epsilon(1e-12));
}

TEST_CASE("NetworkSimplex on a LinearProblem: the output's LinearSolver members") {
  const Mat x = gaussian(7, 2, 43), y = gaussian(4, 2, 44);
  const PointCloud<SqEuclidean> geom(x, y);  // max-cost scaling: inv_scale != 1
  const LinearProblem prob(geom);
  NetworkSimplex solver;
  const ExactOutput out = solver.solve(prob);
  REQUIRE(out.converged());
  CHECK(out.failure().empty());
  CHECK(out.errors.size() == 1);
  CHECK((out.row_marginal() - prob.a()).cwiseAbs().maxCoeff() < 1e-15);
  CHECK((out.col_marginal() - prob.b()).cwiseAbs().maxCoeff() < 1e-15);
  const Mat cs = cost_matrix(geom, CostView::scaled), cu = cost_matrix(geom, CostView::unscaled);
  CHECK((out.row_transport_cost(CostView::scaled) - out.row_costs(cs)).cwiseAbs().maxCoeff() < 1e-15);
  CHECK((out.row_transport_cost(CostView::unscaled) - out.row_costs(cu)).cwiseAbs().maxCoeff() < 1e-14);
  CHECK(out.transport_cost() == doctest::Approx(out.cost).epsilon(1e-14));
  // the same plan as the matrix form on the scaled cost
  const ExactOutput dense = solve_exact(cs, prob.a(), prob.b());
  CHECK(dense.cost == out.cost);
  CHECK(dense.plan.size() == out.plan.size());
  // an online geometry gives the same result (the cost is materialised once)
  const PointCloud<SqEuclidean> online(x, y, {.storage = Storage::online});
  CHECK(solver.solve(LinearProblem(online)).cost == doctest::Approx(out.cost).epsilon(1e-14));
  // unbalanced problems are Sinkhorn's
  const LinearProblem unbalanced(geom, {}, {}, 0.5, 1.0);
  CHECK_THROWS_WITH_AS((void)solver.solve(unbalanced), doctest::Contains("tau_a"), otdf::InvalidArgument);
}

TEST_CASE("Sinkhorn solver object: same result as sinkhorn(), one kernel buffer across solves") {
  const Mat x = gaussian(90, 4, 45), y = gaussian(60, 4, 46);
  const PointCloud<> geom(x, y, {.storage = Storage::online});
  const LinearProblem prob(geom);
  const SinkhornOptions so{.threshold = 0.0, .max_iterations = 30};
  Sinkhorn solver(so);
  const auto a = solver.solve(prob);
  const auto ref = sinkhorn(prob, so);
  CHECK(a.f == ref.f);
  CHECK(a.g == ref.g);
  CHECK(a.iterations == ref.iterations);
  CHECK(!a.converged());
  const std::size_t cap = solver.workspace().kernel_double.capacity();
  CHECK(cap >= std::size_t(90 * 60));
  const double* buffer = solver.workspace().kernel_double.data();
  const auto b = solver.solve(prob, OutputNeeds{.row_transport_cost = true});
  CHECK(solver.workspace().kernel_double.data() == buffer);  // reused, not reallocated
  CHECK(b.row_costs.size() == 90);                            // computed inside the solve
  CHECK((b.row_transport_cost() - a.row_transport_cost()).cwiseAbs().maxCoeff() <=
        1e-12 * a.row_transport_cost().cwiseAbs().maxCoeff());
  // the unbalanced problem, same solver type
  const auto u = solver.solve(LinearProblem(geom, {}, {}, 0.9, 0.8));
  CHECK(u.row_marginal().size() == 90);
  CHECK(!u.errors.empty());
  // a copy has the options, not the buffer
  const Sinkhorn copy = solver;
  CHECK(copy.options().max_iterations == 30);
  CHECK(const_cast<Sinkhorn&>(copy).workspace().kernel_double.capacity() == 0);
  solver.release();
  CHECK(solver.workspace().kernel_double.capacity() == 0);
  // the storage choice the scorer asks for
  CHECK(Sinkhorn().prefers_online(geom));
  CHECK(!Sinkhorn({.path = SinkhornPath::log}).prefers_online(geom));
  // the threads default to the geometry's
  const PointCloud<> one(x, y, {.threads = 1});
  CHECK(Sinkhorn(so).solve(LinearProblem(one)).threads == 1);
}

TEST_CASE("every solver on a user geometry (the cost-matrix skeleton)") {
  const Mat c = rows({{0.0, 1.0}, {1.0, 0.0}});
  const MatrixGeometry geom{&c, 0.05};
  const LinearProblem prob(geom);
  const ExactOutput e = NetworkSimplex{}.solve(prob);
  CHECK(e.cost == 0.0);  // the diagonal
  CHECK((e.row_transport_cost(CostView::unscaled).array() == 0.0).all());
  const auto s = Sinkhorn({.threshold = 1e-12, .max_iterations = 1000}).solve(prob);
  CHECK(s.converged());
  // 2x2 with uniform marginals: P = [[p, 1/2 - p], [1/2 - p, p]], p = 1 / (2 (1 + e^{-1/eps}))
  const double p = 0.5 / (1.0 + std::exp(-1.0 / 0.05));
  CHECK(s.plan()(0, 0) == doctest::Approx(p).epsilon(1e-9));
  CHECK(ProductCoupling{}.solve(prob).row_transport_cost(CostView::unscaled)[0] == doctest::Approx(0.25));
}

TEST_CASE("enum name tables: to_string / parse_enum for the OT enums") {
  CHECK(std::string(to_string(SinkhornPath::log)) == "log");
  CHECK(parse_enum<SinkhornPath>("kernel") == SinkhornPath::kernel);
  CHECK(std::string(to_string(KernelPrecision::single)) == "float");
  CHECK(parse_enum<KernelPrecision>("single") == KernelPrecision::single);
  CHECK(std::string(to_string(ExactStatus::max_iterations)) == "max_iterations");
  CHECK(std::string(to_string(ScoreRule::uotdf)) == "uotdf");
  CHECK_THROWS_WITH_AS(parse_enum<ScoreRule>("x"), doctest::Contains("otdf or uotdf"),
                       otdf::InvalidArgument);
}

}  // namespace ot_test_solver_concept
