#include <doctest/doctest.h>

#include <limits>

#include <algorithm>
#include <cmath>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/filtering.hpp"

namespace ot_test_filtering {

using namespace otdf::ot;

TEST_CASE("normalize_batch maps to [-1, 0] with the best sample at 0") {
  const std::vector<double> c = {-0.3, -0.1, -0.5, -0.2};
  std::vector<double> out(4);
  normalize_batch(c, out);
  CHECK(out[1] == doctest::Approx(0.0));
  CHECK(out[2] == doctest::Approx(-1.0));
  CHECK(out[0] == doctest::Approx(-0.5));
  CHECK(out[3] == doctest::Approx(-0.25));
  std::vector<double> flat = {2, 2, 2}, o3(3);
  normalize_batch(flat, o3);
  for (double v : o3) CHECK(v == 0.0);
  // finite scores whose spread overflows a double: still in [-1, 0], not NaN (-inf / inf)
  const std::vector<double> wide = {1e308, -1e308, 0.0};
  std::vector<double> ow(3);
  normalize_batch(wide, ow);
  CHECK(ow[0] == 0.0);
  CHECK(ow[1] == -1.0);
  CHECK(ow[2] == doctest::Approx(-0.5));
}

TEST_CASE("TopFractionFilter keeps exactly floor(B * xi), the highest-scored ones, weighted exp(c')") {
  otdf::Rng rng(3);
  std::vector<double> scores(128);
  for (auto& s : scores) s = -rng.uniform();
  TopFractionFilter f;  // 0.8, weighted
  BatchSelection sel;
  f.select(scores, sel);
  REQUIRE(sel.kept.size() == 102);  // int(128 * 0.8) as in the official code
  REQUIRE(sel.weights.size() == 102);
  std::vector<double> sorted = scores;
  std::sort(sorted.begin(), sorted.end(), std::greater<>());
  const double kth = sorted[101];
  const double hi = sorted.front(), lo = sorted.back();
  for (std::size_t k = 0; k < sel.kept.size(); ++k) {
    const double s = scores[sel.kept[k]];
    CHECK(s >= kth);
    CHECK(sel.weights[k] == doctest::Approx(std::exp((s - hi) / (hi - lo))));
    CHECK(sel.weights[k] <= 1.0);
    CHECK(sel.weights[k] >= std::exp(-1.0) - 1e-12);
  }
  CHECK(std::is_sorted(sel.kept.begin(), sel.kept.end()));
  TopFractionFilter unweighted{0.8, false};
  unweighted.select(scores, sel);
  for (double w : sel.weights) CHECK(w == 1.0);
  CHECK(TopFractionFilter{1.0, true}.kept_count(128) == 128);
  const TopFractionFilter zero{0.0, true}, above{1.5, true};
  CHECK_THROWS_AS((void)zero.kept_count(128), otdf::InvalidArgument);
  CHECK_THROWS_AS((void)above.kept_count(128), otdf::InvalidArgument);
}

TEST_CASE("top_k breaks ties by position") {
  const std::vector<double> v = {1, 3, 3, 2, 3};
  CHECK(top_k(v, 2) == std::vector<int>{1, 2});
  CHECK(top_k(v, 0).empty());
  CHECK_THROWS_AS(top_k(v, 6), otdf::InvalidArgument);
}

TEST_CASE("ThresholdClampFilter: UOTDF mask (> 1) and clamp at 5") {
  const std::vector<double> s = {0.5, 1.0, 1.5, 7.0, 4.0};
  BatchSelection sel;
  ThresholdClampFilter{}.select(s, sel);  // as UOTDF: every row stays, (score * mask).clamp(max = 5)
  CHECK(sel.kept == std::vector<int>{0, 1, 2, 3, 4});
  CHECK(sel.weights == std::vector<double>{0.0, 0.0, 1.5, 5.0, 4.0});
  CHECK(ThresholdClampFilter{}.uses_batch_mean_weight());  // and its Q loss takes the mean weight
  ThresholdClampFilter drop;
  drop.keep_rejected = false;
  drop.select(s, sel);
  CHECK(sel.kept == std::vector<int>{2, 3, 4});
  CHECK(sel.weights == std::vector<double>{1.5, 5.0, 4.0});
  drop.threshold = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(drop.validate(), otdf::InvalidArgument);
}

TEST_CASE("percentile_filter") {
  std::vector<double> s(101);
  for (int i = 0; i <= 100; ++i) s[i] = i;
  CHECK(percentile_filter(s, 90).size() == 11);
  CHECK(percentile_filter(s, 0).size() == 101);
  CHECK(percentile_filter(s, 100).size() == 1);
  CHECK_THROWS_AS(percentile_filter(s, 101), otdf::InvalidArgument);
}

}  // namespace ot_test_filtering
