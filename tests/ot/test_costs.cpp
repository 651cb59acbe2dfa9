#include <doctest/doctest.h>

#include "../error_of.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/geometry.hpp"
#include "sinkhorn_test_util.hpp"

namespace ot_test_costs {

using namespace otdf;
using namespace otdf::ot;
using Mat = RowMatrix<double>;
using sinkhorn_test::gaussian;

namespace {

// Independent per-pair formulas, written out with plain loops.
double cosine_ref(const Mat& x, Index i, const Mat& y, Index j) {
  double dot = 0, nx = 0, ny = 0;
  for (Index k = 0; k < x.cols(); ++k) {
    dot += x(i, k) * y(j, k);
    nx += x(i, k) * x(i, k);
    ny += y(j, k) * y(j, k);
  }
  return 1.0 - dot / (std::sqrt(nx) * std::sqrt(ny) + 1e-8);
}
double sqeuclid_ref(const Mat& x, Index i, const Mat& y, Index j) {
  double s = 0;
  for (Index k = 0; k < x.cols(); ++k) s += (x(i, k) - y(j, k)) * (x(i, k) - y(j, k));
  return s;
}

// A user-defined cost with only the per-pair form (L1 distance).
struct Manhattan {
  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return (x - y).cwiseAbs().sum();
  }
};

// A user-defined cost with the block form too (a shifted squared Euclidean).
struct ShiftedSq {
  double shift = 0.5;
  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return (x - y).squaredNorm() + static_cast<S>(shift);
  }
  template <class S>
  Vector<S> row_stats(const ConstRowMap<S>& x, std::string_view c, Index o) const {
    return SqEuclidean{}.row_stats<S>(x, c, o);
  }
  template <class S>
  void block(const ConstRowMap<S>& xb, const Vector<S>& sx, const ConstRowMap<S>& y, const Vector<S>& sy,
             RowMap<S> out) const {
    SqEuclidean{}.block<S>(xb, sx, y, sy, out);
    out.array() += static_cast<S>(shift);
  }
};

using otdf::test::error_of;

}  // namespace

static_assert(BlockCostFunction<Cosine, double> && BlockCostFunction<Cosine, float>);
static_assert(BlockCostFunction<SqEuclidean, double> && BlockCostFunction<Euclidean, double>);
static_assert(CostFunction<Manhattan, double> && !BlockCostFunction<Manhattan, double>);
static_assert(BlockCostFunction<ShiftedSq, double>);
static_assert(InnerProductCost<Cosine, double> && InnerProductCost<SqEuclidean, float> && InnerProductCost<Euclidean, double>);
static_assert(!InnerProductCost<ShiftedSq, double> && !InnerProductCost<Manhattan, double>);
static_assert(!CostFunction<int, double>);

TEST_CASE("costs: GEMM block forms equal the per-pair formulas") {
  otdf::Rng rng(3);
  const Mat x = gaussian(150, 7, rng), y = gaussian(90, 7, rng);
  GeometryOptions none{.scale = CostScale::none()};
  const PointCloud<Cosine> gc(x, y, none);
  const PointCloud<SqEuclidean> gs(x, y, none);
  const PointCloud<Euclidean> ge(x, y, none);
  const Mat cc = cost_matrix(gc), cs = cost_matrix(gs), ce = cost_matrix(ge);
  double worst_c = 0, worst_s = 0, worst_e = 0;
  for (Index i = 0; i < x.rows(); ++i)
    for (Index j = 0; j < y.rows(); ++j) {
      worst_c = std::max(worst_c, std::abs(cc(i, j) - cosine_ref(x, i, y, j)));
      worst_s = std::max(worst_s, std::abs(cs(i, j) - sqeuclid_ref(x, i, y, j)));
      worst_e = std::max(worst_e, std::abs(ce(i, j) - std::sqrt(sqeuclid_ref(x, i, y, j))));
    }
  CHECK(worst_c < 1e-14);
  CHECK(worst_s < 1e-12);
  CHECK(worst_e < 1e-12);
  // Per-pair operator of the policies agrees too.
  CHECK(Cosine{}(ConstRowRef<double>(x.row(4)), ConstRowRef<double>(y.row(9))) ==
        doctest::Approx(cosine_ref(x, 4, y, 9)).epsilon(1e-14));
}

namespace {
// <x_i, y_j> as one std::fma chain over the features, in order (what the packed GEMM of the
// ISA paths computes for every entry).
template <class S>
RowMatrix<S> fma_products(const RowMatrix<S>& x, const RowMatrix<S>& y) {
  RowMatrix<S> p(x.rows(), y.rows());
  for (Index i = 0; i < x.rows(); ++i)
    for (Index j = 0; j < y.rows(); ++j) {
      S acc = 0;
      for (Index k = 0; k < x.cols(); ++k) acc = std::fma(x(i, k), y(j, k), acc);
      p(i, j) = acc;
    }
  return p;
}
// The geometry's cost matrix (products with the packed Yᵀ, then finish) against the cost's
// own block() (Eigen's product): equal to rounding, and on the ISA paths equal bit for bit to
// the fma chain followed by finish().
template <class S, class Cost>
void check_packed_products(const RowMatrix<S>& x, const RowMatrix<S>& y, double tol) {
  const PointCloud<Cost, S> g(x, y, {.scale = CostScale::none(), .threads = 2});
  const RowMatrix<S> c = cost_matrix(g);
  const Cost cost;
  const Vector<S> sx = cost.template row_stats<S>(as_map(x), "source", 0);
  const Vector<S> sy = cost.template row_stats<S>(as_map(y), "target", 0);
  RowMatrix<S> blk(x.rows(), y.rows());
  cost.template block<S>(as_map(x), sx, as_map(y), sy, as_map(blk));
  const double scale = std::max(1.0, static_cast<double>(blk.cwiseAbs().maxCoeff()));
  CHECK(static_cast<double>((c - blk).cwiseAbs().maxCoeff()) <= tol * scale);
#ifdef OTDF_SIMD_KERNELS
  RowMatrix<S> chain = fma_products(x, y);
  cost.template finish<S>(sx, sy, as_map(chain));
  CHECK(c == chain);
#endif
}
}  // namespace

TEST_CASE("geometry: block costs use the packed GEMM with Yᵀ packed once (any shape, both scalars)") {
  otdf::Rng rng(11);
  // Rows and columns that are not whole register tiles (12 x 16 doubles, 12 x 32 floats on
  // AVX-512), one feature, and more features than one k-block of the kernel (256).
  for (const auto& [n, m, d] : {std::tuple<Index, Index, Index>{1, 1, 1}, {13, 17, 7}, {150, 90, 40},
                               {70, 33, 300}, {64, 5, 3}}) {
    CAPTURE(n);
    CAPTURE(m);
    CAPTURE(d);
    const Mat x = gaussian(n, d, rng), y = gaussian(m, d, rng);
    check_packed_products<double, Cosine>(x, y, 1e-13);
    check_packed_products<double, SqEuclidean>(x, y, 1e-12);
    check_packed_products<double, Euclidean>(x, y, 1e-7);  // sqrt of a near-zero squared distance
    const RowMatrix<float> xf = x.cast<float>(), yf = y.cast<float>();
    check_packed_products<float, Cosine>(xf, yf, 1e-5);
    check_packed_products<float, SqEuclidean>(xf, yf, 1e-4);
  }
}

TEST_CASE("costs: cosine has ott's ridge and range [0, 2]") {
  Mat x(2, 2), y(2, 2);
  x << 1, 0, 0, 1;
  y << 1, 0, -1, 0;
  const PointCloud<Cosine> g(x, y, {.scale = CostScale::none()});
  const Mat c = cost_matrix(g);
  CHECK(c(0, 0) == doctest::Approx(1.0 - 1.0 / (1.0 + 1e-8)).epsilon(1e-15));
  CHECK(c(0, 0) > 0.0);  // the ridge makes identical directions cost ≈ 1e-8, not 0
  CHECK(c(0, 1) == doctest::Approx(1.0 + 1.0 / (1.0 + 1e-8)));
  CHECK(c(1, 0) == doctest::Approx(1.0));
}

TEST_CASE("costs: a user-defined per-pair cost plugs in; a user block cost uses its block form") {
  otdf::Rng rng(5);
  const Mat x = gaussian(70, 3, rng), y = gaussian(40, 3, rng);
  const PointCloud<Manhattan> g(x, y, {.scale = CostScale::none()});
  const Mat c = cost_matrix(g);
  for (Index i = 0; i < x.rows(); i += 7)
    for (Index j = 0; j < y.rows(); j += 5) {
      double s = 0;
      for (Index k = 0; k < 3; ++k) s += std::abs(x(i, k) - y(j, k));
      CHECK(c(i, j) == doctest::Approx(s).epsilon(1e-14));
    }
  const PointCloud<ShiftedSq> h(x, y, {.scale = CostScale::none()}, ShiftedSq{2.0});
  CHECK(cost_matrix(h)(3, 4) == doctest::Approx(sqeuclid_ref(x, 3, y, 4) + 2.0).epsilon(1e-12));
}

TEST_CASE("geometry: scalings and epsilon follow ott (scaled C̃ = C·inv_scale, ε = 0.05·mean C̃)") {
  otdf::Rng rng(11);
  const Mat x = gaussian(100, 4, rng), y = gaussian(67, 4, rng);
  const Mat c = cost_matrix(PointCloud<SqEuclidean>(x, y, {.scale = CostScale::none()}));
  std::vector<double> all(c.data(), c.data() + c.size());
  std::sort(all.begin(), all.end());
  const double median = 0.5 * (all[all.size() / 2 - 1] + all[all.size() / 2]);  // even count
  REQUIRE(all.size() % 2 == 0);
  const double mx = c.maxCoeff(), mean = c.mean();

  struct Case {
    CostScale scale;
    double expected_inv;
  };
  for (const Case& k : {Case{CostScale::max_cost(), 1 / mx}, Case{CostScale::mean(), 1 / mean},
                        Case{CostScale::median(), 1 / median}, Case{CostScale::constant(4.0), 0.25},
                        Case{CostScale::none(), 1.0}}) {
    const PointCloud<SqEuclidean> g(x, y, {.scale = k.scale, .storage = Storage::dense});
    CHECK(g.inv_scale() == doctest::Approx(k.expected_inv).epsilon(1e-13));
    const Mat cs = cost_matrix(g);
    CHECK((cs - c * k.expected_inv).cwiseAbs().maxCoeff() < 1e-12 * std::max(1.0, mx * k.expected_inv));
    CHECK(g.epsilon() == doctest::Approx(0.05 * cs.mean()).epsilon(1e-12));
    CHECK(g.max_scaled_cost() == doctest::Approx(cs.maxCoeff()).epsilon(1e-14));
    // Unscaled view gives C back.
    CHECK((cost_matrix(g, CostView::unscaled) - c).cwiseAbs().maxCoeff() < 1e-11 * mx);
  }
  const PointCloud<SqEuclidean> rel(x, y, {.epsilon = Epsilon::relative(0.2)});
  CHECK(rel.epsilon() == doctest::Approx(0.2 * (c / mx).mean()).epsilon(1e-12));
  const PointCloud<SqEuclidean> abs(x, y, {.epsilon = Epsilon::absolute(0.01)});
  CHECK(abs.epsilon() == 0.01);
}

TEST_CASE("geometry: online mode gives the same statistics and blocks as dense mode") {
  otdf::Rng rng(2);
  const Mat x = gaussian(200, 6, rng), y = gaussian(130, 6, rng);
  for (const auto scale : {CostScale::max_cost(), CostScale::mean(), CostScale::none()}) {
    const PointCloud<> d(x, y, {.scale = scale, .storage = Storage::dense});
    const PointCloud<> o(x, y, {.scale = scale, .storage = Storage::online});
    CHECK(!d.online());
    CHECK(o.online());
    CHECK(o.stored_cost() == nullptr);
    CHECK(d.epsilon() == o.epsilon());
    CHECK(d.inv_scale() == o.inv_scale());
    CHECK((cost_matrix(d) - cost_matrix(o)).cwiseAbs().maxCoeff() == 0.0);
  }
  // automatic storage falls back to online when the matrix does not fit the budget
  const PointCloud<> tight(x, y, {.memory_budget_bytes = 1000});
  CHECK(tight.online());
  CHECK(!PointCloud<>(x, y).online());
  CHECK_THROWS_AS(PointCloud<>(x, y, {.scale = CostScale::median(), .storage = Storage::online}),
                  otdf::InvalidArgument);
}

TEST_CASE("geometry: a chunk of rows is a view, and error messages use the chunk offset") {
  otdf::Rng rng(12);
  Mat x = gaussian(50, 3, rng);
  const Mat y = gaussian(20, 3, rng);
  const auto chunk = row_block(x, 20, 15);
  CHECK(chunk.data() == x.data() + 20 * 3);
  const PointCloud<> whole(x, y, {.scale = CostScale::none()});
  const PointCloud<> part(chunk, as_map(y), {.scale = CostScale::none()});
  CHECK((cost_matrix(part) - cost_matrix(whole).middleRows(20, 15)).cwiseAbs().maxCoeff() < 1e-15);
  x.row(27).setZero();
  const auto msg = [&] {
    try {
      PointCloud<> g(row_block(x, 20, 15), as_map(y), {.source_row_offset = 20});
    } catch (const otdf::DataError& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  CHECK(msg.find("source row 27 has zero norm") != std::string::npos);
  CHECK_THROWS_AS(row_block(x, 40, 11), otdf::InvalidArgument);
}

TEST_CASE("geometry: statistics do not depend on the thread count") {
  otdf::Rng rng(8);
  const Mat x = gaussian(700, 5, rng), y = gaussian(90, 5, rng);
  const PointCloud<> one(x, y, {.storage = Storage::online, .threads = 1});
  const PointCloud<> two(x, y, {.storage = Storage::online, .threads = 2});
  CHECK(one.epsilon() == two.epsilon());
  CHECK(one.inv_scale() == two.inv_scale());
}

TEST_CASE("geometry: bad input is rejected with a precise message") {
  otdf::Rng rng(4);
  Mat x = gaussian(30, 3, rng), y = gaussian(20, 3, rng);
  x.row(17).setZero();
  auto msg = error_of([&] { PointCloud<> g(x, y); });
  CHECK(msg.find("source row 17 has zero norm") != std::string::npos);
  CHECK_THROWS_AS(PointCloud<>(x, y), otdf::DataError);
  x.row(17).setOnes();
  y.row(4).setZero();
  msg = error_of([&] { PointCloud<> g(x, y, {.target_row_offset = 100}); });
  CHECK(msg.find("target row 104 has zero norm") != std::string::npos);
  // Zero rows are fine for Euclidean costs.
  CHECK_NOTHROW(PointCloud<SqEuclidean>(x, y));
  y.row(4).setOnes();

  x(1, 2) = std::nan("");
  msg = error_of([&] { PointCloud<> g(x, y); });
  CHECK(msg.find("source row 1, column 2 is not finite") != std::string::npos);
  CHECK_THROWS_AS(PointCloud<>(x, y), otdf::DataError);
  x(1, 2) = 0.5;

  const Mat wrong = gaussian(20, 4, rng);
  CHECK_THROWS_AS(PointCloud<>(x, wrong), otdf::InvalidArgument);
  CHECK_THROWS_AS(PointCloud<>(x, y, {.epsilon = Epsilon::absolute(0.0)}), otdf::InvalidArgument);
  CHECK_THROWS_AS(PointCloud<>(x, y, {.epsilon = Epsilon::absolute(-1.0)}), otdf::InvalidArgument);
  CHECK_THROWS_AS(PointCloud<>(x, y, {.epsilon = Epsilon::relative(std::nan(""))}), otdf::InvalidArgument);
  CHECK_THROWS_AS(PointCloud<>(x, y, {.scale = CostScale::constant(0.0)}), otdf::InvalidArgument);
  // All-zero cost cannot be scaled by its maximum.
  const Mat same_x = Mat::Ones(5, 3), same_y = Mat::Ones(4, 3);
  CHECK_THROWS_AS(PointCloud<SqEuclidean>(same_x, same_y), otdf::DataError);
}

TEST_CASE("geometry: float scalar works and is close to double") {
  otdf::Rng rng(6);
  const Mat x = gaussian(80, 5, rng), y = gaussian(50, 5, rng);
  const RowMatrix<float> xf = x.cast<float>(), yf = y.cast<float>();
  const PointCloud<Cosine, float> gf(xf, yf);
  const PointCloud<Cosine, double> gd(x, y);
  CHECK(gf.epsilon() == doctest::Approx(gd.epsilon()).epsilon(1e-5));
  CHECK((cost_matrix(gf).cast<double>() - cost_matrix(gd)).cwiseAbs().maxCoeff() < 1e-5);
}

}  // namespace ot_test_costs
