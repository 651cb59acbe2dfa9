// A two-domain toy problem where the right answer is known. Horizon-1 MDP (every transition
// terminal): s in [-1, 1], a in [-0.9, 0.9], reward r = s'. Target dynamics s' = s + a, so
// the target-domain truth is Q(s, a) = s + a. The source data mixes 60% matching transitions
// with 40% mismatched ones (s' = s - a). OT scores (deviation_scores on [s, a, s']) must rank
// the mismatched transitions last, and OTDF's Q must be closer to the truth than IQL*'s.
#include <doctest/doctest.h>

#include <algorithm>
#include <numeric>

#include "algo_test_util.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/iql.hpp"

namespace algo_test_toy_mdp {

using namespace otdf;
using namespace otdf::algo;

namespace {
using Agent = OTDF<rl::IQL<float>, behavior::GaussianBehavior<float>, PresetRule>;

// Mean |Q1(s, a) - (s + a)| over a grid inside the data.
double q_error(Agent& agent) {
  RowMatrix<float> s(81, 1), a(81, 1);
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      s(i * 9 + j, 0) = -0.8f + 0.2f * static_cast<float>(i);
      a(i * 9 + j, 0) = -0.8f + 0.2f * static_cast<float>(j);
    }
  const RowMatrix<float> q = agent.backbone().q().q1.forward(s, a);
  return (q - (s + a)).cwiseAbs().mean();
}
}  // namespace

TEST_CASE("toy two-domain MDP: OT ranks mismatched source transitions last; OTDF's Q beats IQL*'s") {
  Rng rng(2024);
  std::vector<bool> mismatched;
  auto target_step = [](const float* s, const float* a, float* sn) { return sn[0] = s[0] + a[0]; };
  auto source_step = [&](const float* s, const float* a, float* sn) {
    const bool bad = rng.uniform() < 0.4;
    mismatched.push_back(bad);
    return sn[0] = bad ? s[0] - a[0] : s[0] + a[0];
  };
  auto src = testing::make_dataset(1000, 1, 1, rng, source_step, 1);
  auto tar = testing::make_dataset(300, 1, 1, rng, target_step, 1);

  const auto xs = data::transition_features(src), xt = data::transition_features(tar);
  const auto res = ot::deviation_scores(xs, xt, ot::ScoreOptions{});
  std::vector<double> scores(res.score.data(), res.score.data() + res.score.size());
  const std::size_t n_bad = static_cast<std::size_t>(std::count(mismatched.begin(), mismatched.end(), true));
  std::vector<int> order(1000);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int i, int j) { return scores[i] < scores[j]; });
  std::size_t bad_in_bottom = 0;
  for (std::size_t k = 0; k < n_bad; ++k) bad_in_bottom += mismatched[static_cast<std::size_t>(order[k])];
  const double recall = static_cast<double>(bad_in_bottom) / static_cast<double>(n_bad);
  MESSAGE("mismatched: " << n_bad << ", share of them among the lowest-scored " << n_bad << ": " << recall);
  CHECK(recall > 0.85);

  Agent::Config c;
  c.agent.batch = 64;
  constexpr long long steps = 600;
  c.backbone.max_steps = steps;  // the cosine LR decays to 0 over this short run
  c.agent.behavior_fit.steps = 200;
  c.backbone.hidden = {32, 2};
  c.backbone.q_lr = c.backbone.value_lr = c.backbone.actor_lr = 1e-3;
  c.behavior.hidden = nn::HiddenLayers{16, 2};
  auto train = [&](Algo algo) {
    c.rule = preset_rule(algo, ot::TopFractionFilter{0.5, true});  // 40% mismatched: keep the best half
    auto agent = std::make_unique<Agent>(src, tar, scores, c, 5);
    agent->pretrain_behavior();
    for (long long t = 0; t < steps; ++t) agent->train_step();
    return agent;
  };
  const auto otdf_agent = train(Algo::otdf);
  const auto star = train(Algo::iql_star);
  const double e_otdf = q_error(*otdf_agent), e_star = q_error(*star);
  MESSAGE("mean |Q - Q_target|: OTDF " << e_otdf << ", IQL* " << e_star);
  CHECK(e_otdf < 0.6 * e_star);
}

}  // namespace algo_test_toy_mdp
