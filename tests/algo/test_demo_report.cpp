// The analysis of `otdf demo` (examples/otdf/demo_report.hpp): the exact ROC AUC on analytic
// cases and against a brute-force pair count, and the per-batch filter simulation (counts,
// a perfectly separating score, no ordering, keep-all, determinism); and the histogram SVG.
#include <doctest/doctest.h>

#include <vector>

#include "../../examples/otdf/demo_report.hpp"
#include "otdf/io/svg.hpp"

namespace algo_test_demo_report {

using otdf::Rng;
using otdf::cli::demo::roc_auc;
using otdf::cli::demo::simulate_batch_filter;

TEST_CASE("roc_auc: separated = 1, reversed = 0, all ties = 0.5, ties count half") {
  const std::vector<int> lab = {1, 1, 1, 0, 0};
  CHECK(roc_auc(std::vector<double>{5, 4, 3, 2, 1}, lab) == 1.0);
  CHECK(roc_auc(std::vector<double>{1, 2, 3, 4, 5}, lab) == 0.0);
  CHECK(roc_auc(std::vector<double>{7, 7, 7, 7, 7}, lab) == 0.5);
  // positives {1, 2}, negatives {2, 0}: pairs 0 + 1 + 0.5 + 1 = 2.5 of 4
  CHECK(roc_auc(std::vector<double>{1, 2, 2, 0}, std::vector<int>{1, 1, 0, 0}) == 0.625);
  // label -1 rows are left out
  CHECK(roc_auc(std::vector<double>{3, 9, 1}, std::vector<int>{1, -1, 0}) == 1.0);
  CHECK_THROWS_AS((void)roc_auc(std::vector<double>{1, 2}, std::vector<int>{0, 0}), otdf::InvalidArgument);
  CHECK_THROWS_AS((void)roc_auc(std::vector<double>{1, 2}, std::vector<int>{0}), otdf::InvalidArgument);
}

TEST_CASE("roc_auc equals the brute-force pair count with many ties") {
  Rng rng(3);
  std::vector<double> s(701);
  std::vector<int> lab(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    lab[i] = rng.uniform() < 0.3 ? 1 : 0;
    s[i] = static_cast<double>(rng.below(20)) + (lab[i] ? 2.0 : 0.0);
  }
  double pairs = 0, wins = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < s.size(); ++j)
      if (lab[i] == 1 && lab[j] == 0) {
        pairs += 1;
        wins += s[i] > s[j] ? 1.0 : s[i] == s[j] ? 0.5 : 0.0;
      }
  CHECK(roc_auc(s, lab) == doctest::Approx(wins / pairs).epsilon(1e-15));
}

TEST_CASE("simulate_batch_filter: per-group counts of the training rule") {
  // 20 % of the rows (group 1) score above every row of group 0.
  std::vector<double> s(1000);
  std::vector<int> g(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    g[i] = i % 5 == 0 ? 1 : 0;
    s[i] = (g[i] ? 10.0 : 0.0) + 1e-3 * static_cast<double>(i % 7);
  }
  const otdf::ot::TopFractionFilter rule{0.8, true};
  Rng rng(11);
  const auto st = simulate_batch_filter(s, g, 2, rule, 128, 500, rng);
  CHECK(st.sampled[0] + st.sampled[1] == 128 * 500);
  CHECK(st.kept[0] + st.kept[1] == 102 * 500);  // floor(128 * 0.8) per batch
  CHECK(st.kept_fraction(1) == 1.0);            // never more than 102 of group 1 in a batch
  CHECK(st.kept_fraction(0) == doctest::Approx((102.0 * 500 - static_cast<double>(st.kept[1])) / static_cast<double>(st.sampled[0])));
  CHECK(st.kept_fraction(0) < 0.8);
  CHECK(st.mean_weight(1) > st.mean_weight(0));
  CHECK(st.mean_weight(1) <= 1.0);
  // same seed, same draws
  Rng again(11);
  const auto st2 = simulate_batch_filter(s, g, 2, rule, 128, 500, again);
  CHECK(st2.kept == st.kept);
  CHECK(st2.sampled == st.sampled);
  // no ordering (all scores equal): the first floor(B xi) positions of each batch are kept,
  // so both groups keep about xi of their rows
  const std::vector<double> flat(s.size(), 1.0);
  Rng r3(5);
  const auto f = simulate_batch_filter(flat, g, 2, rule, 128, 2000, r3);
  CHECK(f.kept_fraction(0) == doctest::Approx(0.797).epsilon(0.01));
  CHECK(f.kept_fraction(1) == doctest::Approx(0.797).epsilon(0.02));
  Rng r4(5);
  const auto k = simulate_batch_filter(s, g, 2, otdf::ot::KeepAll{}, 64, 10, r4);
  CHECK(k.kept_fraction(0) == 1.0);
  CHECK(k.kept_fraction(1) == 1.0);
  Rng r5(1);
  CHECK_THROWS_AS((void)simulate_batch_filter(s, std::vector<int>(s.size(), 2), 2, rule, 128, 1, r5),
                  otdf::InvalidArgument);
}

TEST_CASE("histogram svg: bars per group, escaped legend, bad bins refused") {
  using namespace otdf::io;
  const std::vector<HistogramGroup> groups = {{"target <dyn> & co", {0.0, 0.1, 0.1, 0.9}}, {"other", {0.5, 1.0}}};
  const auto svg = render_histogram_svg(groups, HistogramOptions{});
  CHECK(svg.find("target &lt;dyn&gt; &amp; co") != std::string::npos);
  CHECK(svg.find("<rect") != std::string::npos);
  CHECK(svg.rfind("</svg>") != std::string::npos);
  HistogramOptions bad;
  bad.bins = 0;
  CHECK_THROWS_AS((void)render_histogram_svg(groups, bad), otdf::InvalidArgument);
  CHECK(render_histogram_svg({{"one value", {2.0, 2.0}}}, HistogramOptions{}).find("</svg>") != std::string::npos);
}

}  // namespace algo_test_demo_report
