// Composition example: plug your own ground cost into the OT scorer.
// A cost is a policy type: anything callable as c(x, y) on two feature rows satisfies
// otdf::ot::CostFunction and can be given to otdf::ot::deviation_scores<Cost>. (Costs that
// can also fill whole blocks with one GEMM add row_stats/block, see BlockCostFunction.)
//
// Here: a weighted L1 cost on [s, a, s'] features that counts the next-state part four times,
// because dynamics mismatch shows up in s'. On the toy problem the transitions made with a
// reversed actuator must get the lower (worse) scores.
#include <cmath>
#include <cstdio>

#include "otdf/data/features.hpp"
#include "otdf/ot/scores.hpp"
#include "toy_domains.hpp"

// deviation_scores default-constructs the cost policy, so its defaults fit the data: the toy
// features are [x, y, a, x', y'], s' starts at column 3.
struct NextStateWeightedL1 {
  Eigen::Index next_state_begin = 3;  // first column of s' in the feature rows
  double next_state_weight = 4.0;

  double operator()(const otdf::ot::ConstRowRef<double>& x, const otdf::ot::ConstRowRef<double>& y) const {
    double c = 0;
    for (Eigen::Index k = 0; k < x.size(); ++k)
      c += (k >= next_state_begin ? next_state_weight : 1.0) * std::fabs(x[k] - y[k]);
    return c;
  }
};
static_assert(otdf::ot::CostFunction<NextStateWeightedL1, double>);

int main() {
  otdf::Rng rng(7);
  const auto source = toy::make_dataset(rng, 1200, 0.5);  // rows 600.. use the reversed actuator
  const auto target = toy::make_dataset(rng, 400, 1.0);
  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);

  otdf::ot::ScoreOptions opt;  // the official settings: max-cost scaling, default epsilon, 100 iterations
  opt.chunk = 0;               // one global solve (the data are small)
  const auto result = otdf::ot::deviation_scores<NextStateWeightedL1>(xs, xt, opt);

  double matching = 0, reversed = 0;
  for (Eigen::Index i = 0; i < 600; ++i) matching += result.score[i] / 600;
  for (Eigen::Index i = 600; i < 1200; ++i) reversed += result.score[i] / 600;
  std::printf("custom cost: mean OT score of matching transitions %.6g, of reversed-actuator transitions %.6g\n",
              matching, reversed);
  std::printf("%s\n", matching > reversed ? "ok: the mismatched transitions score lower"
                                          : "unexpected: the mismatched transitions do not score lower");
  return matching > reversed ? 0 : 1;
}
