// Composition example: the exact OT solver (network simplex) in place of Sinkhorn.
// A solver is a policy OBJECT satisfying otdf::ot::LinearSolver (ot/solver.hpp); the scorer
// takes it next to the cost, so swapping solvers is one line (the alias below). The example
// cross-checks the exact scores against Sinkhorn with decreasing epsilon, whose entropic plan
// approaches the exact one as epsilon -> 0, and prints both. Exit status 0 only if
//   - the exact transport cost is below every entropic one (it is the optimum),
//   - the entropic cost gap shrinks as epsilon decreases, to below 5% at the smallest, and
//   - the per-row scores correlate better with the exact ones as epsilon decreases (> 0.85 at
//     the smallest).
#include <cmath>
#include <cstdio>
#include <vector>

#include "otdf/data/features.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/ot/network_simplex.hpp"
#include "toy_domains.hpp"

// The whole composition: cost x solver. Replace NetworkSimplex by otdf::ot::Sinkhorn to get
// the official OTDF scores.
using Cost = otdf::ot::SqEuclidean;
using Solver = otdf::ot::NetworkSimplex;
static_assert(otdf::ot::LinearSolver<Solver, otdf::ot::PointCloud<Cost>>);

namespace {

double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::ArrayXd da = a.array() - a.mean(), db = b.array() - b.mean();
  return (da * db).sum() / std::sqrt(da.square().sum() * db.square().sum());
}

}  // namespace

int main() {
  otdf::Rng rng(3);
  const auto source = toy::make_dataset(rng, 80, 0.5);
  const auto target = toy::make_dataset(rng, 80, 1.0);
  const auto xs = otdf::data::transition_features(source), xt = otdf::data::transition_features(target);

  otdf::ot::ScoreOptions opt;
  opt.chunk = 0;  // one solve
  const auto exact = otdf::ot::deviation_scores(xs, xt, Cost{}, Solver{}, opt);
  const double cost_exact = -exact.score.sum();
  std::printf("exact solver: network simplex, %lld pivots, transport cost %.8g\n",
              static_cast<long long>(exact.chunks[0].iterations), cost_exact);

  // Sinkhorn on the same problem, epsilon absolute on the max-scaled cost. At eps = 1e-3 it
  // stops at the iteration cap short of the 1e-9 threshold (converged 0, marginal error ~1e-6;
  // Sinkhorn converges slowly at small eps): its plan is still close enough for the check.
  const otdf::ot::Sinkhorn sinkhorn({.threshold = 1e-9, .max_iterations = 10000});
  bool ok = true;
  double last_gap = INFINITY, corr = -1;
  Eigen::VectorXd entropic_scores;
  for (const double eps : {1e-2, 3e-3, 1e-3}) {
    otdf::ot::ScoreOptions small_eps = opt;
    small_eps.epsilon = eps;
    const auto entropic = otdf::ot::deviation_scores(xs, xt, Cost{}, sinkhorn, small_eps);
    const double cost_entropic = -entropic.score.sum(), gap = (cost_entropic - cost_exact) / cost_exact;
    const double last_corr = corr;
    corr = correlation(exact.score, entropic.score);
    std::printf("exact solver: sinkhorn eps=%.0e: %lld iterations (converged %d), transport cost %.8g, "
                "relative gap %.3g, row-score correlation %.4f\n",
                eps, static_cast<long long>(entropic.chunks[0].iterations),
                static_cast<int>(entropic.chunks[0].converged), cost_entropic, gap, corr);
    ok = ok && gap > -1e-9 && gap < last_gap && corr > last_corr;
    last_gap = gap;
    entropic_scores = entropic.score;
  }
  std::printf("exact solver: first rows, exact vs sinkhorn eps=1e-3:");
  for (Eigen::Index i = 0; i < 4; ++i) std::printf("  %.5g / %.5g", exact.score[i], entropic_scores[i]);
  std::printf("\n");
  ok = ok && last_gap < 0.05 && corr > 0.85;
  std::printf("%s\n", ok ? "ok: the exact and entropic scores agree" : "unexpected: the exact and entropic scores disagree");
  return ok ? 0 : 1;
}
