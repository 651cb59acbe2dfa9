#include <doctest/doctest.h>

#include "../error_of.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "sinkhorn_test_util.hpp"

namespace ot_test_sinkhorn {

using namespace sinkhorn_test;

namespace {

const SinkhornOptions exact100{.threshold = 0.0};  // exactly 100 iterations (OTDF's count)

SinkhornOptions with_path(SinkhornOptions o, SinkhornPath p) {
  o.path = p;
  return o;
}

using otdf::test::error_of;

}  // namespace

TEST_CASE("sinkhorn: analytic 2x2 symmetric plan (exact after one iteration)") {
  Mat c(2, 2);
  c << 0.0, 1.0, 1.0, 0.0;
  const double eps = 0.3;
  TableGeometry t(c, eps);
  const LinearProblem prob(t.geom);
  const double p = 0.5 / (1.0 + std::exp(-1.0 / eps));
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    const auto out = sinkhorn(prob, {.max_iterations = 1, .inner_iterations = 1, .path = path});
    const Mat plan = out.plan();
    CHECK(plan(0, 0) == doctest::Approx(p).epsilon(1e-14));
    CHECK(plan(1, 1) == doctest::Approx(p).epsilon(1e-14));
    CHECK(plan(0, 1) == doctest::Approx(0.5 - p).epsilon(1e-14));
    CHECK(out.iterations == 1);
  }
}

TEST_CASE("sinkhorn: analytic 2x2 plan with unequal marginals (closed form of the converged plan)") {
  Mat c(2, 2);
  c << 0.2, 1.0, 0.7, 0.1;
  Vec a(2), b(2);
  a << 0.3, 0.7;
  b << 0.6, 0.4;
  const double eps = 0.5;
  // P = [[x, a1−x], [b1−x, a2−b1+x]] and P11·P22/(P12·P21) = exp(−(C11+C22−C12−C21)/ε) = κ.
  const double kappa = std::exp(-(c(0, 0) + c(1, 1) - c(0, 1) - c(1, 0)) / eps);
  const double qa = 1 - kappa, qb = a[1] - b[0] + kappa * (a[0] + b[0]), qc = -kappa * a[0] * b[0];
  const double x = (-qb + std::sqrt(qb * qb - 4 * qa * qc)) / (2 * qa);
  REQUIRE(x > 0);
  REQUIRE(x < std::min(a[0], b[0]));
  TableGeometry t(c, eps);
  const LinearProblem prob(t.geom, a, b);
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    const auto out = sinkhorn(prob, {.threshold = 1e-15, .max_iterations = 5000, .path = path});
    CHECK(out.converged());
    const Mat plan = out.plan();
    CHECK(plan(0, 0) == doctest::Approx(x).epsilon(1e-12));
    CHECK(plan(0, 1) == doctest::Approx(a[0] - x).epsilon(1e-12));
    CHECK(plan(1, 0) == doctest::Approx(b[0] - x).epsilon(1e-12));
    CHECK(plan(1, 1) == doctest::Approx(a[1] - b[0] + x).epsilon(1e-12));
  }
}

TEST_CASE("sinkhorn: analytic 3x3 plan for identical orthogonal points under the cosine cost") {
  const Mat x = Mat::Identity(3, 3);
  const double eps = 0.2;
  const PointCloud<> geom(x, x, {.epsilon = Epsilon::absolute(eps)});
  // C_ii = 1 − 1/(1 + 1e−8) (ott's ridge), C_ij = 1; max C = 1 so C̃ = C.
  const double cd = 1.0 - 1.0 / (1.0 + 1e-8), co = 1.0;
  CHECK(geom.inv_scale() == doctest::Approx(1.0));
  const double ratio = std::exp((co - cd) / eps);  // P_ii / P_ij
  const double q = (1.0 / 3.0) / (ratio + 2.0), p = ratio * q;
  const auto plan = sinkhorn(LinearProblem(geom), {.max_iterations = 3}).plan();
  for (Index i = 0; i < 3; ++i)
    for (Index j = 0; j < 3; ++j) CHECK(plan(i, j) == doctest::Approx(i == j ? p : q).epsilon(1e-13));
}

TEST_CASE("sinkhorn: 100 iterations equal an independent log-domain reference (both paths)") {
  otdf::Rng rng(21);
  const Mat x = gaussian(90, 5, rng), y = gaussian(70, 5, rng);
  const Vec a = random_weights(90, rng), b = random_weights(70, rng);
  const PointCloud<> geom(x, y);  // cosine, max_cost, ε = 0.05·mean(C̃)
  const LinearProblem prob(geom, a, b);
  const Mat c = cost_matrix(geom);
  const double eps = geom.epsilon();
  const auto ref = reference_sinkhorn(c, a, b, eps, 100);
  const Mat ref_plan = reference_plan(c, ref, eps);
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    CAPTURE(to_string(path));
    const auto out = sinkhorn(prob, with_path(exact100, path));
    CHECK(out.iterations == 100);
    CHECK(out.path == path);
    CHECK(rel_diff(out.plan(), ref_plan) < 1e-12);
    CHECK(rel_diff(out.f, ref.f) < 1e-11);
    CHECK(rel_diff(out.g, ref.g) < 1e-11);
  }
}

TEST_CASE("sinkhorn: the update order matters (g first, then f), so the reference checks are meaningful") {
  otdf::Rng rng(5);
  const Mat x = gaussian(12, 3, rng), y = gaussian(9, 3, rng);
  const Vec a = random_weights(12, rng), b = random_weights(9, rng);
  const PointCloud<> geom(x, y);
  const Mat c = cost_matrix(geom);
  const double eps = geom.epsilon();
  const Mat g_first = reference_plan(c, reference_sinkhorn(c, a, b, eps, 3, 1, 1, true), eps);
  const Mat f_first = reference_plan(c, reference_sinkhorn(c, a, b, eps, 3, 1, 1, false), eps);
  CHECK(rel_diff(f_first, g_first) > 1e-4);
  const Mat ours = sinkhorn(LinearProblem(geom, a, b), {.max_iterations = 3, .inner_iterations = 1}).plan();
  CHECK(rel_diff(ours, g_first) < 1e-12);
  CHECK(rel_diff(ours, f_first) > 1e-4);
}

TEST_CASE("sinkhorn: row sums equal a after every iteration and the column error decreases") {
  otdf::Rng rng(9);
  const Mat x = gaussian(60, 4, rng), y = gaussian(45, 4, rng);
  const Vec a = random_weights(60, rng), b = random_weights(45, rng);
  const PointCloud<> geom(x, y, {.epsilon = Epsilon::relative(0.02)});
  const LinearProblem prob(geom, a, b);
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    CAPTURE(to_string(path));
    const auto out = sinkhorn(prob, {.threshold = 0.0, .max_iterations = 30, .inner_iterations = 1, .path = path});
    REQUIRE(out.errors.size() == 30);
    for (std::size_t k = 1; k < out.errors.size(); ++k) CHECK(out.errors[k] <= out.errors[k - 1] * (1 + 1e-12));
    CHECK(out.errors.back() < 0.5 * out.errors.front());
    for (int k : {1, 2, 5, 17}) {
      const auto o = sinkhorn(prob, {.threshold = 0.0, .max_iterations = k, .inner_iterations = 1, .path = path});
      CHECK((o.row_marginal() - a).cwiseAbs().maxCoeff() < 1e-15);
      // The recorded error is ‖colsum(P) − b‖₁ of the returned plan.
      CHECK(o.error == doctest::Approx((o.col_marginal() - b).cwiseAbs().sum()).epsilon(1e-10));
      CHECK(o.error == doctest::Approx(out.errors[static_cast<std::size_t>(k - 1)]).epsilon(1e-12));
    }
  }
}

TEST_CASE("sinkhorn: error bookkeeping and stopping follow ott's fixed-point loop") {
  otdf::Rng rng(13);
  const Mat x = gaussian(40, 3, rng), y = gaussian(30, 3, rng);
  const PointCloud<> geom(x, y);
  const LinearProblem prob(geom);
  const auto full = sinkhorn(prob, exact100);
  CHECK(full.iterations == 100);
  CHECK(full.error_iterations == std::vector<int>{9, 19, 29, 39, 49, 59, 69, 79, 89, 99});
  // max_iterations not a multiple of inner_iterations: the error is also taken at
  // max_iterations − 1, and the last block still runs to its end (as ott's while loop does).
  const auto odd = sinkhorn(prob, {.threshold = 0.0, .max_iterations = 25});
  CHECK(odd.error_iterations == std::vector<int>{9, 19, 24, 29});
  CHECK(odd.iterations == 30);
  // Likewise max_iterations = 1 runs one block of inner_iterations.
  CHECK(sinkhorn(prob, {.max_iterations = 1}).iterations == 10);
  // Early stop after the first block whose error is below the threshold.
  const double thr = full.errors[3] * 1.0001;
  const auto stop = sinkhorn(prob, {.threshold = thr});
  CHECK(stop.iterations == 40);
  CHECK(stop.converged());
  CHECK(stop.error < thr);
  CHECK(stop.errors[2] >= thr);
  CHECK(!full.converged());  // threshold 0 is never reached: every iteration runs
  CHECK(std::isfinite(full.error));
  CHECK(full.error > 0.0);
  CHECK(full.error == full.errors.back());
}

TEST_CASE("sinkhorn: the entropic cost converges to the exact OT cost as epsilon shrinks") {
  otdf::Rng rng(17);
  const int n = 6;
  const Mat x = gaussian(n, 2, rng), y = gaussian(n, 2, rng);
  const PointCloud<SqEuclidean> base(x, y, {.scale = CostScale::none()});
  const Mat c = cost_matrix(base);
  // Exact cost by enumerating all permutations (uniform weights ⇒ a permutation is optimal).
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  double exact = std::numeric_limits<double>::infinity();
  do {
    double s = 0;
    for (int i = 0; i < n; ++i) s += c(i, perm[static_cast<std::size_t>(i)]) / n;
    exact = std::min(exact, s);
  } while (std::next_permutation(perm.begin(), perm.end()));
  double previous_gap = std::numeric_limits<double>::infinity();
  double first_gap = 0;
  for (double rel : {0.5, 0.2, 0.1, 0.05, 0.03}) {
    const PointCloud<SqEuclidean> g(x, y, {.scale = CostScale::none(), .epsilon = Epsilon::relative(rel)});
    const auto out = sinkhorn(LinearProblem(g), {.threshold = 1e-12, .max_iterations = 20000});
    CHECK(out.converged());
    const double gap = out.transport_cost() - exact;
    CAPTURE(rel);
    CHECK(gap > -1e-9);
    CHECK(gap < previous_gap);
    // ⟨P_ε, C⟩ − OT ≤ ε·(log n + log m) for the converged entropic plan.
    CHECK(gap <= out.epsilon * 2 * std::log(double(n)) + 1e-9);
    if (first_gap == 0) first_gap = gap;
    previous_gap = gap;
  }
  CHECK(previous_gap < 0.2 * first_gap);
}

TEST_CASE("sinkhorn: a forced kernel path where exp(-C/eps) underflows is refused, not wrong scores") {
  Rng rng(8);
  const Mat x = gaussian(20, 3, rng), y = gaussian(30, 3, rng);
  const PointCloud<> geom(x, y, {.epsilon = Epsilon::absolute(1e-4)});  // max C~/eps = 1e4
  SinkhornOptions o;
  o.path = SinkhornPath::kernel;
  CHECK_THROWS_AS((void)sinkhorn(LinearProblem(geom), o), InvalidArgument);
  o.path = SinkhornPath::automatic;
  const auto out = sinkhorn(LinearProblem(geom), o);
  CHECK(out.path == SinkhornPath::log);
  CHECK(out.f.allFinite());
}

TEST_CASE("sinkhorn: relative epsilon 1e-4 picks the log path and stays finite") {
  otdf::Rng rng(23);
  const Mat x = gaussian(80, 6, rng), y = gaussian(50, 6, rng);
  const PointCloud<> geom(x, y, {.epsilon = Epsilon::relative(1e-4)});
  const LinearProblem prob(geom);
  const auto out = sinkhorn(prob, exact100);
  CHECK(out.path == SinkhornPath::log);
  CHECK(out.f.allFinite());
  CHECK(out.g.allFinite());
  const Mat plan = out.plan();
  CHECK(plan.allFinite());
  CHECK((plan.rowwise().sum() - prob.a()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(std::isfinite(out.error));
  // ... while the default ε picks the kernel path.
  const PointCloud<> normal(x, y);
  CHECK(sinkhorn(LinearProblem(normal), exact100).path == SinkhornPath::kernel);
}

TEST_CASE("sinkhorn: kernel path == log path, online == dense, float kernel storage is close") {
  otdf::Rng rng(29);
  const Mat x = gaussian(150, 5, rng), y = gaussian(110, 5, rng);
  const Vec a = random_weights(150, rng), b = random_weights(110, rng);
  const PointCloud<> dense(x, y, {.storage = Storage::dense});
  const PointCloud<> online(x, y, {.storage = Storage::online});
  const LinearProblem pd(dense, a, b), po(online, a, b);
  const auto kd = sinkhorn(pd, with_path(exact100, SinkhornPath::kernel));
  const auto ld = sinkhorn(pd, with_path(exact100, SinkhornPath::log));
  const Mat plan = kd.plan();
  CHECK(rel_diff(ld.plan(), plan) < 1e-12);
  CHECK(rel_diff(ld.f, kd.f) < 1e-12);
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    const auto o = sinkhorn(po, with_path(exact100, path));
    CHECK(rel_diff(o.plan(), plan) < 1e-12);
    CHECK(rel_diff(o.row_transport_cost(), kd.row_transport_cost()) < 1e-12);
  }
  // Kernel recomputed per block (budget too small to store it) gives the same iterates.
  auto small = with_path(exact100, SinkhornPath::kernel);
  small.kernel_memory_budget_bytes = 1;
  CHECK(rel_diff(sinkhorn(pd, small).plan(), plan) < 1e-14);
  auto single = with_path(exact100, SinkhornPath::kernel);
  single.kernel_precision = KernelPrecision::single;
  const auto in_float = sinkhorn(pd, single);
  CHECK(in_float.float_kernel);
  CHECK(rel_diff(in_float.plan(), plan) < 1e-5);
}

TEST_CASE("sinkhorn: a float kernel is used only where float holds every entry (no silent subnormals)") {
  // UOTDF's settings: absolute epsilon 0.01 on max-scaled costs, so max C~/eps = 100 and
  // K entries down to exp(-100) = 3.7e-44, a subnormal float with 1-2 % relative error.
  otdf::Rng rng(34);
  const Mat x = gaussian(60, 3, rng), y = gaussian(50, 3, rng);
  GeometryOptions go;
  go.epsilon = Epsilon::absolute(0.01);
  const PointCloud<> geom(x, y, go);
  REQUIRE(geom.max_scaled_cost() / geom.epsilon() > 90);
  const LinearProblem prob(geom, Vec(), Vec(), tau_from_kl_weight(0.05, 0.01), tau_from_kl_weight(0.5, 0.01));
  SinkhornOptions dbl = with_path(exact100, SinkhornPath::automatic), sgl = dbl;
  sgl.kernel_precision = KernelPrecision::single;
  const auto d = sinkhorn(prob, dbl), s = sinkhorn(prob, sgl);
  REQUIRE(d.path == SinkhornPath::kernel);
  CHECK(s.path == SinkhornPath::kernel);
  CHECK_FALSE(s.float_kernel);  // K stays double: the same solve, bit for bit
  CHECK(s.plan() == d.plan());
  // with OTDF's (relative) epsilon every entry is a normal float: the float kernel is taken
  const PointCloud<> otdf_geom(x, y);
  REQUIRE(otdf_geom.max_scaled_cost() / otdf_geom.epsilon() < 71);
  const auto f = sinkhorn(LinearProblem(otdf_geom), sgl);
  CHECK(f.float_kernel);
  CHECK(rel_diff(f.plan(), sinkhorn(LinearProblem(otdf_geom), dbl).plan()) < 1e-5);
}

TEST_CASE("sinkhorn: a reused workspace changes nothing") {
  otdf::Rng rng(33);
  const Mat x = gaussian(140, 4, rng), y = gaussian(90, 4, rng), x2 = gaussian(70, 4, rng);
  const PointCloud<> big(x, y, {.storage = Storage::online}), small(x2, y, {.storage = Storage::online});
  SinkhornWorkspace ws;
  for (auto precision : {KernelPrecision::scalar, KernelPrecision::single}) {
    SinkhornOptions o{.threshold = 0.0, .path = SinkhornPath::kernel, .kernel_precision = precision};
    const auto fresh = sinkhorn(LinearProblem(big), o);
    const auto first = sinkhorn(LinearProblem(big), o, &ws);
    const auto other = sinkhorn(LinearProblem(small), o, &ws);
    const auto again = sinkhorn(LinearProblem(big), o, &ws);
    CHECK((first.f - fresh.f).cwiseAbs().maxCoeff() == 0.0);
    CHECK((again.g - fresh.g).cwiseAbs().maxCoeff() == 0.0);
    CHECK(rel_diff(other.f, sinkhorn(LinearProblem(small), o).f) == 0.0);
  }
  CHECK(ws.kernel_double.capacity() >= 140 * 90);
  ws.release();
  CHECK(ws.kernel_double.capacity() == 0);
}

TEST_CASE("sinkhorn: 1 and 2 threads give the same result (to 1e-12 relative)") {
  otdf::Rng rng(31);
  const Mat x = gaussian(333, 4, rng), y = gaussian(210, 4, rng);
  const Vec a = random_weights(333, rng), b = random_weights(210, rng);
  for (auto storage : {Storage::dense, Storage::online}) {
    const PointCloud<> g1(x, y, {.storage = storage, .threads = 1});
    const PointCloud<> g2(x, y, {.storage = storage, .threads = 2});
    for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
      CAPTURE(to_string(path));
      auto o1 = with_path(exact100, path), o2 = o1;
      o1.threads = 1;
      o2.threads = 2;
      o2.min_entries_per_thread = 0;  // 333 x 210 is below the default; split it anyway
      const auto r1 = sinkhorn(LinearProblem(g1, a, b), o1);
      const auto r2 = sinkhorn(LinearProblem(g2, a, b), o2);
      CHECK(rel_diff(r1.f, r2.f) <= 1e-12);
      CHECK(rel_diff(r1.g, r2.g) <= 1e-12);
      CHECK(rel_diff(r1.row_transport_cost(), r2.row_transport_cost()) <= 1e-12);
      CHECK(rel_diff(r1.col_marginal(), r2.col_marginal()) <= 1e-12);
      CHECK(r1.error == doctest::Approx(r2.error).epsilon(1e-12));
    }
  }
}

TEST_CASE("sinkhorn: unbalanced with tau = 1 is balanced; tau → 1 approaches it") {
  otdf::Rng rng(37);
  const Mat x = gaussian(50, 3, rng), y = gaussian(40, 3, rng);
  const PointCloud<> geom(x, y);
  const auto bal = sinkhorn(LinearProblem(geom), exact100);
  const LinearProblem explicit_one(geom, Vec(), Vec(), 1.0, 1.0);
  CHECK(explicit_one.is_balanced());
  CHECK(rel_diff(sinkhorn(explicit_one, exact100).plan(), bal.plan()) == 0.0);
  const LinearProblem near_one(geom, Vec(), Vec(), 1.0 - 1e-10, 1.0 - 1e-10);
  CHECK(!near_one.is_balanced());
  CHECK(rel_diff(sinkhorn(near_one, exact100).plan(), bal.plan()) < 1e-6);
}

TEST_CASE("sinkhorn: unbalanced plan and error match an independent reference of ott's formulas") {
  otdf::Rng rng(41);
  const Mat x = gaussian(70, 4, rng), y = gaussian(55, 4, rng);
  const Vec a = random_weights(70, rng, 1.0), b = random_weights(55, rng, 1.7);  // unequal masses
  // UOTDF-like: Euclidean cost, ε = 0.01 absolute on the max-scaled cost, λ_src = 0.05, λ_tar = 0.5.
  const PointCloud<Euclidean> geom(x, y, {.epsilon = Epsilon::absolute(0.01)});
  const double ta = tau_from_kl_weight(0.05, 0.01), tb = tau_from_kl_weight(0.5, 0.01);
  CHECK(ta == doctest::Approx(0.05 / 0.06));
  const LinearProblem prob(geom, a, b, ta, tb);
  const Mat c = cost_matrix(geom);
  const double eps = geom.epsilon();
  const auto ref = reference_sinkhorn(c, a, b, eps, 100, ta, tb);
  const Mat ref_plan = reference_plan(c, ref, eps);
  // ott's unbalanced error: ‖P1 − a·e^{−f/ρa}‖₁ + ‖Pᵀ1 − b·e^{−g/ρb}‖₁, ρ = ε·tau/(1 − tau).
  const double rho_a = eps * ta / (1 - ta), rho_b = eps * tb / (1 - tb);
  double ref_err = 0;
  for (Index i = 0; i < c.rows(); ++i) ref_err += std::abs(ref_plan.row(i).sum() - a[i] * std::exp(-ref.f[i] / rho_a));
  for (Index j = 0; j < c.cols(); ++j) ref_err += std::abs(ref_plan.col(j).sum() - b[j] * std::exp(-ref.g[j] / rho_b));
  for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
    CAPTURE(to_string(path));
    const auto out = sinkhorn(prob, with_path(exact100, path));
    CHECK(rel_diff(out.plan(), ref_plan) < 1e-11);
    CHECK(out.error == doctest::Approx(ref_err).epsilon(1e-8));
  }
  // POT's ot.unbalanced.sinkhorn_unbalanced is NOT compared: it updates u (rows) before v,
  // starts from u = 1/n, v = 1/m (which matters without the balanced normalisation) and
  // parameterises the KL weight as reg_m, so its iterates after 100 steps differ from ott's.
}

TEST_CASE("sinkhorn: score helpers agree with the dense plan and cost matrices") {
  otdf::Rng rng(43);
  const Mat x = gaussian(130, 5, rng), y = gaussian(75, 5, rng);
  const PointCloud<> geom(x, y);
  const auto out = sinkhorn(LinearProblem(geom), exact100);
  const Mat plan = out.plan();
  const Mat cu = cost_matrix(geom, CostView::unscaled), cs = cost_matrix(geom);
  const Vec rows_u = plan.cwiseProduct(cu).rowwise().sum();
  CHECK(rel_diff(out.row_transport_cost(), rows_u) < 1e-13);
  CHECK(rel_diff(out.row_transport_cost(CostView::scaled), Vec(plan.cwiseProduct(cs).rowwise().sum())) < 1e-13);
  CHECK(out.transport_cost() == doctest::Approx(plan.cwiseProduct(cs).sum()).epsilon(1e-13));
  CHECK(out.transport_cost(CostView::unscaled) == doctest::Approx(rows_u.sum()).epsilon(1e-13));
  CHECK(rel_diff(out.row_marginal(), Vec(plan.rowwise().sum())) < 1e-14);
  CHECK(rel_diff(out.col_marginal(), Vec(plan.colwise().sum().transpose())) < 1e-14);
  // Row costs are expectations under P(·|i) scaled by the row mass 1/n: in [min C, max C]/n.
  CHECK(out.row_transport_cost().minCoeff() >= cu.minCoeff() / 130 - 1e-15);
  CHECK(out.row_transport_cost().maxCoeff() <= cu.maxCoeff() / 130 + 1e-15);
}

TEST_CASE("sinkhorn: row costs from inside the solve (stored K, C = -eps log K) equal the plan's") {
  otdf::Rng rng(47);
  const Mat x = gaussian(140, 6, rng), y = gaussian(85, 6, rng);
  const Vec a = random_weights(140, rng), b = random_weights(85, rng);
  for (auto storage : {Storage::online, Storage::dense}) {
    const PointCloud<> geom(x, y, {.storage = storage});
    const LinearProblem prob(geom, a, b);
    SinkhornOptions o = with_path(exact100, SinkhornPath::kernel);
    const auto plain = sinkhorn(prob, o);
    REQUIRE(plain.row_costs.size() == 0);
    const Mat plan = plain.plan();
    const Vec direct = plan.cwiseProduct(cost_matrix(geom, CostView::unscaled)).rowwise().sum();
    o.row_costs = true;
    const auto inside = sinkhorn(prob, o);
    REQUIRE(inside.row_costs.size() == 140);
    CHECK(rel_diff(inside.row_costs, direct) < 1e-12);
    CHECK(rel_diff(inside.row_transport_cost(), direct) < 1e-12);
    CHECK(rel_diff(inside.row_transport_cost(CostView::scaled), Vec(direct * geom.inv_scale())) < 1e-12);
    CHECK((inside.f - plain.f).cwiseAbs().maxCoeff() == 0.0);  // the solve itself is unchanged
    // float kernel storage: log of a float K, still close to the double plan's costs
    o.kernel_precision = KernelPrecision::single;
    CHECK(rel_diff(sinkhorn(prob, o).row_costs, direct) < 1e-5);
    // kernel not stored (budget too small) or log path: computed afterwards, same values
    o.kernel_precision = KernelPrecision::scalar;
    o.kernel_memory_budget_bytes = 1;
    const auto recomputed = sinkhorn(prob, o);
    CHECK(recomputed.row_costs.size() == 0);
    CHECK(rel_diff(recomputed.row_transport_cost(), direct) < 1e-12);
    CHECK(sinkhorn(prob, with_path(o, SinkhornPath::log)).row_costs.size() == 0);
  }
}

// K's rows are kernel_row_stride apart (whole cache lines); the fill gives every entry the
// same bits wherever its row starts, so the stored kernel and the per-block recomputed one give
// the same iterates bit for bit, for widths that are not whole lines and for both storages.
// The float kernel's in-solve row costs (K log K in float) stay within float rounding of its plan's.
TEST_CASE("sinkhorn: stored and recomputed kernels agree bit for bit at any width; float row costs") {
  otdf::Rng rng(48);
  for (Index m : {1, 13, 16, 85, 1001}) {
    CAPTURE(m);
    const Mat x = gaussian(140, 5, rng), y = gaussian(m, 5, rng);
    const PointCloud<> geom(x, y, {.storage = Storage::online});
    const LinearProblem prob(geom, random_weights(140, rng), random_weights(m, rng));
    for (auto precision : {KernelPrecision::scalar, KernelPrecision::single}) {
      CAPTURE(precision == KernelPrecision::single);
      SinkhornOptions o = with_path(exact100, SinkhornPath::kernel);
      o.kernel_precision = precision;
      o.row_costs = true;
      const auto stored = sinkhorn(prob, o);
      auto two = o;  // 2 threads: other scratch buffers, the same bits
      two.threads = 2;
      two.min_entries_per_thread = 0;
      CHECK(sinkhorn(prob, two).row_costs == stored.row_costs);
      o.kernel_memory_budget_bytes = 1;
      const auto recomputed = sinkhorn(prob, o);
      REQUIRE(stored.row_costs.size() == 140);
      CHECK(stored.f == recomputed.f);
      CHECK(stored.g == recomputed.g);
      CHECK(stored.float_kernel == (precision == KernelPrecision::single));
      // the plan from the potentials in double, against the in-solve row costs of this K
      const Vec direct = stored.plan().cwiseProduct(cost_matrix(geom, CostView::unscaled)).rowwise().sum();
      CHECK(rel_diff(stored.row_costs, direct) < (precision == KernelPrecision::single ? 1e-6 : 1e-12));
    }
  }
}

TEST_CASE("sinkhorn: float scalar follows double") {
  otdf::Rng rng(47);
  const Mat x = gaussian(90, 6, rng), y = gaussian(60, 6, rng);
  const RowMatrix<float> xf = x.cast<float>(), yf = y.cast<float>();
  const PointCloud<> gd(x, y);
  const PointCloud<Cosine, float> gf(xf, yf);
  const auto od = sinkhorn(LinearProblem(gd), exact100);
  const auto of = sinkhorn(LinearProblem(gf), exact100);
  CHECK(of.path == SinkhornPath::kernel);
  const Mat pf = of.plan().cast<double>();
  CHECK(rel_diff(pf, od.plan()) < 1e-3);
  const auto lf = sinkhorn(LinearProblem(gf), with_path(exact100, SinkhornPath::log));
  CHECK(rel_diff(Mat(lf.plan().cast<double>()), od.plan()) < 1e-3);
}

TEST_CASE("problem and solver: bad input is rejected with the parameter named") {
  otdf::Rng rng(53);
  const Mat x = gaussian(10, 3, rng), y = gaussian(8, 3, rng);
  const PointCloud<> geom(x, y);
  Vec a = Vec::Constant(10, 0.1), b = Vec::Constant(8, 0.125);
  CHECK_NOTHROW(LinearProblem(geom, a, b));
  Vec bad = a;
  bad[2] = -0.1;
  CHECK(error_of([&] { LinearProblem p(geom, bad, b); }).find("a[2]") != std::string::npos);
  bad[2] = std::nan("");
  CHECK_THROWS_AS(LinearProblem(geom, bad, b), otdf::InvalidArgument);
  CHECK(error_of([&] { LinearProblem p(geom, a, Vec::Constant(7, 1.0 / 7)); }).find("b has 7 entries") !=
        std::string::npos);
  CHECK(error_of([&] { LinearProblem p(geom, a, Vec(b * 2.0)); }).find("equal total mass") != std::string::npos);
  CHECK_NOTHROW(LinearProblem(geom, a, Vec(b * 2.0), 0.9, 0.9));  // unbalanced: masses may differ
  CHECK(error_of([&] { LinearProblem p(geom, a, b, 0.0, 1.0); }).find("tau_a") != std::string::npos);
  CHECK(error_of([&] { LinearProblem p(geom, a, b, 1.0, 1.5); }).find("tau_b") != std::string::npos);
  const LinearProblem ok(geom);
  CHECK_THROWS_AS(sinkhorn(ok, {.max_iterations = 0}), otdf::InvalidArgument);
  CHECK_THROWS_AS(sinkhorn(ok, {.inner_iterations = 0}), otdf::InvalidArgument);
  CHECK_THROWS_AS(sinkhorn(ok, {.threshold = std::nan("")}), otdf::InvalidArgument);
}

}  // namespace ot_test_sinkhorn
