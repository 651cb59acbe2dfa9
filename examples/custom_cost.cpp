// Composition example: plug your own ground cost, with its own settings, into the OT scorer.
// A cost is a policy OBJECT: any copyable type callable as c(x, y) on two feature rows
// satisfies otdf::ot::CostFunction; it is passed to otdf::ot::deviation_scores by value, so
// it can carry state (here: a metric chosen at construction). A cost that can also fill whole
// blocks of the cost matrix with one GEMM adds row_stats/block (BlockCostFunction) and is then
// evaluated blockwise, as fast as the built-in costs.
//
// Here: a squared Mahalanobis-type cost c(x, y) = ||L (x - y)||^2 on the [s, a, s'] features of
// the toy problem ([x, y, a, x', y']), with the rows of L given at construction (in practice a
// learned metric; here written down from the target dynamics x' = x + 0.1 a: one row measures
// the residual x' - x - 0.1 a, two rows the state x and the action). The transitions made with
// a reversed actuator must get the lower (worse) scores, clearly more often than with a plain
// squared Euclidean cost. Exit status 0 only if they do and the block form equals the per-pair form.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "otdf/data/features.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "metric_cost.hpp"
#include "toy_domains.hpp"

// The cost, MetricSqEuclidean (c(x, y) = ||L (x - y)||^2 with L fixed at construction), is in
// metric_cost.hpp: examples/user_data.cpp scores with it too.

// Share of reversed-actuator rows (the second half) among the lowest-scored half (0.5 = chance).
double reversed_share_of_low_half(const Eigen::VectorXd& s) {
  const Eigen::Index n = s.size(), half = n / 2;
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s[a] < s[b]; });
  const auto k = std::count_if(order.begin(), order.begin() + half, [&](auto i) { return i >= half; });
  return static_cast<double>(k) / static_cast<double>(half);
}

int main() {
  otdf::Rng rng(7);
  const auto source = toy::make_dataset(rng, 1200, 0.5);  // rows 600.. use the reversed actuator
  const auto target = toy::make_dataset(rng, 400, 1.0);
  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);

  const MetricSqEuclidean cost(toy::dynamics_metric());

  // 1. the block form agrees with the per-pair form
  const otdf::ot::PointCloud<MetricSqEuclidean> geom(xs, xt, {.scale = otdf::ot::CostScale::none()}, cost);
  const auto blocks = otdf::ot::cost_matrix(geom, otdf::ot::CostView::unscaled);
  double worst = 0;
  for (Eigen::Index i = 0; i < xs.rows(); i += 37)
    for (Eigen::Index j = 0; j < xt.rows(); ++j)
      worst = std::max(worst, std::abs(blocks(i, j) - cost(otdf::ConstRowRef<double>(xs.row(i)),
                                                             otdf::ConstRowRef<double>(xt.row(j)))));
  std::printf("custom cost: block form vs per-pair form, max abs difference %.3g\n", worst);

  // 2. the scores: the cost object goes to deviation_scores with the default solver (Sinkhorn)
  otdf::ot::ScoreOptions opt;  // the official settings: max-cost scaling, default epsilon
  opt.chunk = 0;               // one global solve (the data are small)
  const auto result = otdf::ot::deviation_scores(xs, xt, cost, otdf::ot::Sinkhorn{}, opt);
  const auto plain = otdf::ot::deviation_scores(xs, xt, otdf::ot::SqEuclidean{}, otdf::ot::Sinkhorn{}, opt);

  const double matching = result.score.head(600).mean(), reversed = result.score.tail(600).mean();
  const double share = reversed_share_of_low_half(result.score), share_plain = reversed_share_of_low_half(plain.score);
  std::printf("custom cost: mean OT score of matching transitions %.6g, of reversed-actuator transitions %.6g\n",
              matching, reversed);
  std::printf("custom cost: reversed-actuator share of the lowest-scored half %.3f (plain sqeuclidean %.3f)\n", share,
              share_plain);
  const bool ok = worst < 1e-9 && matching > reversed && share > 0.8 && share > share_plain + 0.2;
  std::printf("%s\n", ok ? "ok: the mismatched transitions score lower"
                         : "unexpected: the mismatched transitions do not score lower");
  return ok ? 0 : 1;
}
