#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "sinkhorn_test_util.hpp"

namespace ot_test_scores {

using namespace otdf;
using namespace otdf::ot;
using Mat = RowMatrix<double>;
using sinkhorn_test::gaussian;

namespace {

// Independent reference: dense double loops, log-domain Sinkhorn with g first.
Eigen::VectorXd reference_otdf_scores(const Mat& xs, const Mat& xt, int iterations) {
  const Index n = xs.rows(), m = xt.rows();
  Mat c(n, m);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < m; ++j)
      c(i, j) = 1.0 - xs.row(i).dot(xt.row(j)) / (xs.row(i).norm() * xt.row(j).norm() + 1e-8);
  const double cmax = c.maxCoeff();
  const Mat ct = c / cmax;
  const double eps = 0.05 * ct.mean();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(n), g = Eigen::VectorXd::Zero(m);
  auto lse = [](const Eigen::VectorXd& v) {
    const double mx = v.maxCoeff();
    return mx + std::log((v.array() - mx).exp().sum());
  };
  for (int it = 0; it < iterations; ++it) {
    for (Index j = 0; j < m; ++j) g[j] = eps * std::log(1.0 / m) - eps * lse((f - ct.col(j)) / eps);
    for (Index i = 0; i < n; ++i)
      f[i] = eps * std::log(1.0 / n) - eps * lse((g - ct.row(i).transpose()) / eps);
  }
  Eigen::VectorXd s(n);
  for (Index i = 0; i < n; ++i) {
    double acc = 0;
    for (Index j = 0; j < m; ++j) acc += std::exp((f[i] + g[j] - ct(i, j)) / eps) * c(i, j);
    s[i] = -acc;
  }
  return s;
}

}  // namespace

TEST_CASE("official-default scores equal an independent dense log-domain reference") {
  const Mat xs = gaussian(60, 5, 1), xt = gaussian(25, 5, 2, 0.3);
  ScoreOptions opt;
  opt.chunk = 0;
  const auto r = deviation_scores(xs, xt, opt);
  const auto ref = reference_otdf_scores(xs, xt, 100);
  REQUIRE(r.chunks.size() == 1);
  CHECK(r.chunks[0].iterations == 100);
  CHECK((r.score - ref).cwiseAbs().maxCoeff() < 1e-12 * ref.cwiseAbs().maxCoeff());
  // Higher = closer: scores are negative expected costs, and rows sum P to 1/n.
  CHECK(r.score.maxCoeff() < 0);
}

TEST_CASE("chunked scores equal per-chunk direct solves; ceil(N / chunk) chunks, never empty") {
  const Mat xs = gaussian(250, 6, 3), xt = gaussian(40, 6, 4);
  ScoreOptions opt;
  opt.chunk = 100;
  const auto r = deviation_scores(xs, xt, opt);
  REQUIRE(r.chunks.size() == 3);
  CHECK(r.chunks[2].rows == 50);
  for (const auto& ch : r.chunks) {
    const Mat part = xs.middleRows(ch.begin, ch.rows);
    ScoreOptions one = opt;
    one.chunk = 0;
    const auto direct = deviation_scores(part, xt, one);
    CHECK((r.score.segment(ch.begin, ch.rows) - direct.score).cwiseAbs().maxCoeff() == 0.0);
    CHECK(ch.epsilon == doctest::Approx(direct.chunks[0].epsilon));
  }
  // An exact multiple gives no empty trailing chunk.
  opt.chunk = 125;
  CHECK(deviation_scores(xs, xt, opt).chunks.size() == 2);
  // The scale differs per chunk size (score = -(1/n_chunk) E[C]): the global solve is not the
  // concatenation of chunk solves.
  opt.chunk = 0;
  CHECK((deviation_scores(xs, xt, opt).score - r.score).cwiseAbs().maxCoeff() > 1e-6);
}

TEST_CASE("scores rank transitions from the target distribution above shifted ones") {
  // Half of the source matches the target's distribution, half is shifted away.
  Mat xs(200, 4);
  xs.topRows(100) = gaussian(100, 4, 5, 2.0);
  xs.bottomRows(100) = gaussian(100, 4, 6, -2.0);
  const Mat xt = gaussian(80, 4, 7, 2.0);
  const ScoreOptions opt;
  for (const auto& r : {deviation_scores(xs, xt, SqEuclidean{}, Sinkhorn{}, opt),
                        deviation_scores(xs, xt, SqEuclidean{}, NetworkSimplex{}, opt)})
    CHECK(r.score.head(100).minCoeff() > r.score.tail(100).maxCoeff());
}

TEST_CASE("exact solver scores: -sum_j P_ij C_ij with the exact plan") {
  const Mat xs = gaussian(12, 3, 8), xt = gaussian(12, 3, 9);
  ScoreOptions opt;
  opt.scale = CostScale::none();
  const auto r = deviation_scores(xs, xt, SqEuclidean{}, NetworkSimplex{}, opt);
  // Uniform equal-size problem: the plan is a permutation with mass 1/n; the total equals
  // minus the optimal assignment cost / n found by the solver independently of scoring.
  Mat c(12, 12);
  for (Index i = 0; i < 12; ++i)
    for (Index j = 0; j < 12; ++j) c(i, j) = (xs.row(i) - xt.row(j)).squaredNorm();
  const auto out = solve_exact(c, Eigen::VectorXd::Constant(12, 1.0 / 12), Eigen::VectorXd::Constant(12, 1.0 / 12));
  CHECK(-r.score.sum() == doctest::Approx(out.cost).epsilon(1e-12));
}

TEST_CASE("UOTDF rule: z-scored masked features, row marginal normalized to mean 1") {
  const Mat xs = gaussian(90, 8, 10), xt = gaussian(30, 8, 11, 0.5);
  auto opt = ScoreOptions::uotdf_defaults();
  opt.chunk = 0;
  const auto r = deviation_scores(xs, xt, uotdf_cost(), uotdf_solver(), opt);
  // uotdf_scores: the same composition with UOTDF's defaults.
  CHECK((uotdf_scores(xs, xt, Euclidean{}, uotdf_solver(), opt).score - r.score).cwiseAbs().maxCoeff() == 0.0);
  CHECK(r.score.mean() == doctest::Approx(1.0));
  // Independent recomputation of the preprocessing, then the same solve on it.
  Mat all(120, 8);
  all << xs, xt;
  const Eigen::RowVectorXd mean = all.colwise().mean();
  const Eigen::RowVectorXd sd = ((all.rowwise() - mean).array().square().colwise().mean()).sqrt();
  Mat zs = ((xs.rowwise() - mean).array().rowwise() / (sd.array() + 1e-6)).leftCols(4);
  Mat zt = ((xt.rowwise() - mean).array().rowwise() / (sd.array() + 1e-6)).leftCols(4);
  GeometryOptions g;
  g.epsilon = Epsilon::absolute(0.01);
  const PointCloud<Euclidean> geom(zs, zt, g);
  const LinearProblem<PointCloud<Euclidean>> prob(geom, {}, {}, 0.05 / 0.06, 0.5 / 0.51);
  SinkhornOptions so;
  so.threshold = 1e-5;
  const auto out = sinkhorn(prob, so);
  Eigen::VectorXd marg = out.row_marginal();
  marg /= marg.mean();
  CHECK((marg - r.score).cwiseAbs().maxCoeff() < 1e-12);
  // Explicit mask width
  opt.mask_dims = 13;  // wider than the features: all 8 kept
  CHECK(uotdf_scores(xs, xt, uotdf_cost(), uotdf_solver(), opt).score.size() == 90);
}

TEST_CASE("bad options and data are errors naming the parameter") {
  const Mat xs = gaussian(10, 3, 12), xt = gaussian(10, 3, 13);
  ScoreOptions opt;
  opt.tau_a = 0.5;  // an unbalanced problem for a solver of balanced problems
  CHECK_THROWS_WITH_AS(deviation_scores(xs, xt, Cosine{}, NetworkSimplex{}, opt), doctest::Contains("tau_a"),
                       otdf::InvalidArgument);
  opt = ScoreOptions{};
  opt.rule = ScoreRule::uotdf;  // on a balanced problem
  CHECK_THROWS_WITH_AS(deviation_scores(xs, xt, opt), doctest::Contains("tau_a must be < 1"), otdf::InvalidArgument);
  opt = ScoreOptions{};
  // Solver settings are the solver's; messages name parameters, not command-line flags.
  CHECK_THROWS_WITH_AS(Sinkhorn({.max_iterations = 0}), doctest::Contains("max_iterations must be >= 1"),
                       otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(NetworkSimplex({.max_iterations = -1}), doctest::Contains("max_iterations must be >= 0"),
                       otdf::InvalidArgument);
  opt.epsilon = -1.0;
  try {
    (void)deviation_scores(xs, xt, opt);
    FAIL("no error");
  } catch (const otdf::InvalidArgument& e) {
    CHECK(std::string(e.what()).find("--") == std::string::npos);
    CHECK(std::string(e.what()).find("epsilon") != std::string::npos);
  }
  opt = ScoreOptions{};
  opt.chunk = -1;
  CHECK_THROWS_AS(deviation_scores(xs, xt, opt), otdf::InvalidArgument);
  opt = ScoreOptions{};
  const Mat narrow = gaussian(10, 2, 14);
  CHECK_THROWS_AS(deviation_scores(xs, narrow, opt), otdf::DataError);
  Mat zero = xs;
  zero.row(7).setZero();
  CHECK_THROWS_WITH_AS(deviation_scores(zero, xt, opt), doctest::Contains("row 7"), otdf::DataError);
  opt.chunk = 5;  // the row number is the row of the whole source, not of the chunk
  CHECK_THROWS_WITH_AS(deviation_scores(zero, xt, opt), doctest::Contains("row 7"), otdf::DataError);
  CHECK_THROWS_AS(parse_scale("big"), otdf::InvalidArgument);
  CHECK(parse_scale("2.5").kind == CostScale::Kind::constant);
}

TEST_CASE("scores are identical for 1 and 2 threads") {
  const Mat xs = gaussian(300, 10, 15), xt = gaussian(200, 10, 16);
  ScoreOptions opt;
  opt.threads = 1;
  const auto a = deviation_scores(xs, xt, opt);
  opt.threads = 2;
  const auto b = deviation_scores(xs, xt, opt);
  CHECK(((a.score - b.score).cwiseAbs().array() <= 1e-12 * a.score.cwiseAbs().array()).all());
}

TEST_CASE("chunk distribution: consecutive blocks cover every chunk once; per-process parts equal the serial run") {
  for (const Index chunks : {1, 2, 5, 6, 13})
    for (const int size : {1, 2, 3, 7}) {
      Index next = 0, most = 0, least = chunks;
      for (int p = 0; p < size; ++p) {
        const ChunkRange b = block_of(chunks, p, size);
        CHECK(b.first == next);  // consecutive, in rank order
        next = b.last;
        most = std::max(most, b.last - b.first);
        least = std::min(least, b.last - b.first);
      }
      CHECK(next == chunks);
      CHECK(most - least <= 1);  // balanced
      CHECK(block_of(chunks, 0, size).last > 0);  // rank 0 always solves (the global mode's one chunk)
    }
  CHECK(rows_in({1, 3}, 530, 100) == 200);
  CHECK(rows_in({5, 6}, 530, 100) == 30);
  CHECK(rows_in({6, 6}, 530, 100) == 0);

  // One "process" of `size`, without communication: it must solve exactly its own block.
  struct OneOf {
    int rank, size;
    [[nodiscard]] ChunkRange local_chunks(Index k) const { return block_of(k, rank, size); }
    [[nodiscard]] bool is_root() const { return rank == 0; }
    void agree(const std::exception_ptr& e) const { SerialChunks{}.agree(e); }
    void combine(ScoreResult&, Index) const {}
  };
  const Mat xs = gaussian(530, 5, 11), xt = gaussian(90, 5, 12, 0.3);
  ScoreOptions opt;
  opt.chunk = 100;
  const ScoreResult serial = deviation_scores(xs, xt, opt);
  for (const int size : {2, 3, 7}) {
    Eigen::VectorXd merged(xs.rows());
    std::vector<ChunkReport> reports;
    for (int p = 0; p < size; ++p) {
      const ChunkRange b = block_of(6, p, size);
      const ScoreResult part = deviation_scores(xs, xt, Cosine{}, Sinkhorn{}, opt, {}, OneOf{p, size});
      REQUIRE(part.chunks.size() == static_cast<std::size_t>(b.last - b.first));
      for (const ChunkReport& c : part.chunks) {
        merged.segment(c.begin, c.rows) = part.score.segment(c.begin, c.rows);
        reports.push_back(c);
      }
    }
    CHECK(std::memcmp(merged.data(), serial.score.data(), sizeof(double) * 530) == 0);
    REQUIRE(reports.size() == serial.chunks.size());
    for (std::size_t k = 0; k < reports.size(); ++k) {
      CHECK(reports[k].begin == serial.chunks[k].begin);
      CHECK(reports[k].iterations == serial.chunks[k].iterations);
      CHECK(reports[k].error == serial.chunks[k].error);
    }
  }
}

TEST_CASE("chunk sizes past the row count: one chunk, no overflow") {
  constexpr Index huge = std::numeric_limits<Index>::max();
  CHECK(chunk_count(530, huge) == 1);
  CHECK(chunk_count(huge, huge) == 1);
  CHECK(chunk_count(huge, 1) == huge);
  CHECK(chunk_count(huge, 2) == huge / 2 + 1);
  CHECK(chunk_count(0, 100) == 0);
  const Mat xs = gaussian(130, 4, 21), xt = gaussian(40, 4, 22, 0.2);
  ScoreOptions one;
  one.chunk = 0;  // the global mode: one solve over all rows
  ScoreOptions beyond;
  beyond.chunk = std::numeric_limits<long long>::max();
  const ScoreResult a = deviation_scores(xs, xt, one), b = deviation_scores(xs, xt, beyond);
  REQUIRE(b.chunks.size() == 1);
  CHECK(b.chunks[0].rows == 130);
  CHECK(std::memcmp(a.score.data(), b.score.data(), sizeof(double) * 130) == 0);
}

TEST_CASE("agreed(): the serial distribution rethrows the failure itself and passes results through") {
  CHECK(agreed(SerialChunks{}, [] { return 7; }) == 7);
  CHECK_THROWS_AS(agreed(SerialChunks{}, [] { throw DataError("x"); }), DataError);
  ScoreOptions bad;
  bad.threads = -1;
  const Mat x = gaussian(10, 3, 1);
  CHECK_THROWS_WITH_AS(deviation_scores(x, x, bad), doctest::Contains("threads"), InvalidArgument);
}

}  // namespace ot_test_scores
