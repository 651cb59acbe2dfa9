// The OTDF agent: batch assembly through the filter rules (OTDF top fraction + exp weights,
// UOTDF threshold + clamp, IQL target-only, IQL* keep-all), the dataset constraint's
// gradient, score files from other data rejected, determinism and bit-identical resume.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <filesystem>
#include <numeric>
#include <span>
#include <string>
#include <type_traits>
#include <vector>
#include <unistd.h>

#include "../behavior/user_model_skeleton.hpp"
#include "user_backbone_skeleton.hpp"
#include "algo_test_util.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/algo/checked_scores.hpp"
#include "otdf/rl/cql.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/td3bc.hpp"

namespace algo_test_otdf {

using namespace otdf;
using namespace otdf::algo;
using otdf::algo::testing::random_dataset;

namespace {
// The preset rule variant: one agent type for otdf / uotdf / iql / iql-star.
using SmallAgent = OTDF<rl::IQL<float>, behavior::GaussianBehavior<float>, PresetRule>;

template <class Agent>
typename Agent::Config small_config(typename Agent::FilterRule rule = {}) {
  typename Agent::Config c;
  c.rule = rule;
  c.agent.behavior_fit.steps = 50;
  c.backbone.hidden = {16, 2};
  if constexpr (std::is_same_v<typename Agent::Behavior, behavior::CVAE<float>>) c.behavior.hidden = 16;
  else c.behavior.hidden = nn::HiddenLayers{16, 2};
  return c;
}

std::vector<double> random_scores(std::size_t n, std::uint64_t seed, double lo = -1, double hi = 0) {
  Rng r(seed);
  std::vector<double> s(n);
  for (auto& x : s) x = r.uniform(lo, hi);
  return s;
}

bool same_params(const nn::ParameterList<float>& a, const nn::ParameterList<float>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].size() != b[i].size() || !(a[i].values() == b[i].values()).all()) return false;
  return true;
}

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("otdf_algo_" + std::to_string(::getpid()) + "_" + name);
}
}  // namespace

TEST_CASE("OTDF batch: keeps exactly floor(128 * 0.8) = 102 highest-scored source rows, exp weights, target weight 1") {
  const auto src = random_dataset(500, 3, 2, 1), tar = random_dataset(200, 3, 2, 2);
  const auto scores = random_scores(500, 3);
  SmallAgent agent(src, tar, scores, small_config<SmallAgent>(), 7);
  for (int step = 0; step < 3; ++step) {
    const auto st = agent.train_step();
    CHECK(st.source_kept == 102);
    CHECK(st.batch_rows == 230);
    const auto sampled = agent.last_source_rows();
    const auto kept = agent.last_kept_rows();
    REQUIRE(sampled.size() == 128);
    REQUIRE(kept.size() == 102);
    // independent: normalize the sampled scores, the 102nd largest is the cut
    std::vector<double> c(128);
    for (std::size_t i = 0; i < 128; ++i) c[i] = scores[static_cast<std::size_t>(sampled[i])];
    const double mx = *std::max_element(c.begin(), c.end()), mn = *std::min_element(c.begin(), c.end());
    std::vector<double> sorted = c;
    std::sort(sorted.begin(), sorted.end(), std::greater<>());
    const double cut = sorted[101];
    const auto& b = agent.last_batch();
    for (std::size_t j = 0; j < kept.size(); ++j) {
      const double sc = scores[static_cast<std::size_t>(kept[j])];
      CHECK(sc >= cut);
      CHECK(b.weights[static_cast<Index>(j)] == doctest::Approx(std::exp((sc - mx) / (mx - mn))).epsilon(1e-6));
      // the batch row is the kept source transition
      CHECK(b.states.row(static_cast<Index>(j)) == agent.source().states().row(kept[j]));
      CHECK(b.rewards[static_cast<Index>(j)] == agent.source().rewards()[kept[j]]);
    }
    for (Index r = 102; r < 230; ++r) CHECK(b.weights[r] == 1.0f);
    const auto tr = agent.last_target_rows();
    CHECK(b.actions.row(102) == agent.target().actions().row(tr[0]));
    CHECK(std::isfinite(st.losses.q));
    CHECK(std::isfinite(st.losses.actor_extra));
  }
}

TEST_CASE("OTDF configurations: unweighted, xi = 1, IQL (target only), IQL* (no filter, no weights, no constraint)") {
  const auto src = random_dataset(300, 3, 2, 4), tar = random_dataset(100, 3, 2, 5);
  const auto scores = random_scores(300, 6);
  SUBCASE("unweighted: weights 1") {
    auto c = small_config<SmallAgent>(ot::TopFractionFilter{0.8, false});
    SmallAgent agent(src, tar, scores, c, 1);
    agent.train_step();
    CHECK((agent.last_batch().weights.array() == 1.0f).all());
    CHECK(agent.last_batch().rows() == 230);
  }
  SUBCASE("xi = 1 keeps every source row") {
    auto c = small_config<SmallAgent>(ot::TopFractionFilter{1.0, true});
    SmallAgent agent(src, tar, scores, c, 1);
    CHECK(agent.train_step().source_kept == 128);
  }
  SUBCASE("IQL: target data only, no constraint, scores not needed") {
    SmallAgent agent(src, tar, {}, small_config<SmallAgent>(preset_rule(Algo::iql)), 1);
    CHECK_FALSE(agent.uses_source());
    CHECK(agent.source().size() == 0);  // the source data is not even read
    const auto st = agent.train_step();
    CHECK(agent.last_source_rows().empty());
    CHECK(st.source_kept == 0);
    CHECK(st.batch_rows == 128);
    CHECK(std::isnan(st.losses.actor_extra));
    CHECK(agent.pretrain_behavior().steps == 0);  // nothing to pre-train
  }
  SUBCASE("IQL*: all 128 source rows, weight 1, no constraint") {
    auto c = small_config<SmallAgent>(preset_rule(Algo::iql_star));
    c.agent.reg_weight = 0.5;  // no effect: a rule without scores is a baseline, never constrained
    SmallAgent agent(src, tar, {}, c, 1);
    CHECK_FALSE(agent.constrained());
    CHECK(agent.pretrain_behavior().steps == 0);
    const auto st = agent.train_step();
    CHECK(st.source_kept == 128);
    CHECK((agent.last_batch().weights.array() == 1.0f).all());
    CHECK(std::isnan(st.losses.actor_extra));
    // the batch is the sampled source rows in sampling order, then the target rows
    const auto sampled = agent.last_source_rows();
    REQUIRE(sampled.size() == 128);
    for (std::size_t j = 0; j < 128; ++j) {
      CHECK(agent.last_kept_rows()[j] == sampled[j]);
      CHECK(agent.last_batch().states.row(static_cast<Index>(j)) == agent.source().states().row(sampled[j]));
    }
  }
  SUBCASE("reg_weight = 0: no constraint term") {
    auto c = small_config<SmallAgent>();
    c.agent.reg_weight = 0;
    SmallAgent agent(src, tar, scores, c, 1);
    CHECK(std::isnan(agent.train_step().losses.actor_extra));
  }
  SUBCASE("bad input") {
    CHECK_THROWS_AS(SmallAgent(src, tar, random_scores(299, 1), small_config<SmallAgent>(), 1), DataError);
    CHECK_THROWS_AS(SmallAgent(src, tar, {}, small_config<SmallAgent>(), 1), DataError);  // otdf needs scores
    CHECK_THROWS_AS(SmallAgent(src, tar, scores, small_config<SmallAgent>(ot::TopFractionFilter{1.5, true}), 1),
                    InvalidArgument);
    auto wrong = random_dataset(100, 4, 2, 5);
    CHECK_THROWS_AS(SmallAgent(src, wrong, scores, small_config<SmallAgent>(), 1), DataError);
  }
}

TEST_CASE("UOTDF batch as UOTDF's code: every sampled row stays, weight mask * min(score, 5), the Q loss on the mean weight") {
  using U = UOTDF<rl::IQL<float>, behavior::GaussianBehavior<float>>;
  const auto src = random_dataset(400, 3, 2, 7), tar = random_dataset(100, 3, 2, 8);
  const auto scores = random_scores(400, 9, 0.0, 8.0);  // mean-normalized marginals in [0, 8)
  // UOTDF's per-row weights of a batch: source rows first (batch order), then the target's 1s
  const auto official_weights = [&](const std::vector<Index>& sampled, Index target_rows) {
    std::vector<double> w;
    for (auto r : sampled) {
      const double sc = scores[static_cast<std::size_t>(r)];
      w.push_back(sc > 1.0 ? std::min(sc, 5.0) : 0.0);  // (src_weight * mask).clamp(max = 5)
    }
    w.insert(w.end(), static_cast<std::size_t>(target_rows), 1.0);
    return w;
  };
  SUBCASE("default: the official loss, mean(w) * mean(err^2) over all 2B rows") {
    U agent(src, tar, scores, small_config<U>(), 3);
    for (int step = 0; step < 3; ++step) {
      const auto st = agent.train_step();
      const auto sampled = agent.last_source_rows();
      const auto& b = agent.last_batch();
      const Index B = static_cast<Index>(sampled.size());
      CHECK(b.rows() == 2 * B);  // rejected rows are not dropped
      CHECK(st.batch_rows == 2 * B);
      const auto w = official_weights({sampled.begin(), sampled.end()}, B);
      double mean = 0;
      Index positive = 0;
      for (std::size_t r = 0; r < w.size(); ++r) {
        mean += w[r];
        positive += r < static_cast<std::size_t>(B) && w[r] > 0;
      }
      mean /= static_cast<double>(w.size());  // the zeros of rejected rows included (9/8, not 9/6, in [0.5,2,3,0.8])
      CHECK(st.source_kept == positive);
      for (Index r = 0; r < b.rows(); ++r) CHECK(b.weights[r] == doctest::Approx(mean).epsilon(1e-6));
    }
  }
  SUBCASE("per-sample weighting (the evident intent), rejected rows still in the batch with weight 0") {
    auto c = small_config<U>();
    c.rule.batch_mean_weight = false;
    U agent(src, tar, scores, c, 3);
    agent.train_step();
    const auto sampled = agent.last_source_rows();
    const auto& b = agent.last_batch();
    const auto w = official_weights({sampled.begin(), sampled.end()}, static_cast<Index>(sampled.size()));
    REQUIRE(b.rows() == static_cast<Index>(w.size()));
    for (Index r = 0; r < b.rows(); ++r) CHECK(b.weights[r] == static_cast<float>(w[static_cast<std::size_t>(r)]));
  }
  SUBCASE("keep_rejected = false: only the rows above the threshold, per sample") {
    auto c = small_config<U>();
    c.rule.batch_mean_weight = false;
    c.rule.keep_rejected = false;
    U agent(src, tar, scores, c, 3);
    const auto st = agent.train_step();
    const auto sampled = agent.last_source_rows();
    std::size_t expect_kept = 0;
    for (auto r : sampled) expect_kept += scores[static_cast<std::size_t>(r)] > 1.0;
    CHECK(st.source_kept == static_cast<Index>(expect_kept));
    const auto kept = agent.last_kept_rows();
    const auto& b = agent.last_batch();
    CHECK(b.rows() == static_cast<Index>(expect_kept + sampled.size()));
    for (std::size_t j = 0; j < kept.size(); ++j) {
      const double sc = scores[static_cast<std::size_t>(kept[j])];
      CHECK(sc > 1.0);
      CHECK(b.weights[static_cast<Index>(j)] == static_cast<float>(std::min(sc, 5.0)));
    }
    for (Index r = st.source_kept; r < b.rows(); ++r) CHECK(b.weights[r] == 1.0f);
  }
  SUBCASE("bad input: non-finite scores and rule settings are refused") {
    auto bad = scores;
    bad[17] = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH_AS(U(src, tar, bad, small_config<U>(), 3), doctest::Contains("score 17 is NaN"), DataError);
    auto c = small_config<U>();
    c.rule.clamp = 0;
    CHECK_THROWS_WITH_AS(U(src, tar, scores, c, 3), doctest::Contains("clamp"), InvalidArgument);
  }
}

TEST_CASE("dataset constraint: -reg * mean log beta(a|s) and its action gradient (CVAE, double)") {
  Rng rng(4);
  behavior::CvaeConfig cc;
  cc.hidden = 12;
  cc.threads = 1;
  behavior::CVAE<double> model(3, 2, 1.0, cc, rng);
  DatasetConstraint<behavior::CVAE<double>> term;
  Rng noise(5);
  term.model = &model;
  term.rng = &noise;
  term.reg_weight = 0.5;
  RowMatrix<double> s(4, 3), a(4, 2), g;
  for (Index i = 0; i < s.size(); ++i) s.data()[i] = rng.normal();
  for (Index i = 0; i < a.size(); ++i) a.data()[i] = rng.uniform(-0.8, 0.8);
  auto value = [&](const RowMatrix<double>& act) {
    Rng r(5);  // the same latent noise at every evaluation
    term.rng = &r;
    RowMatrix<double> scratch;
    const double v = term(s, act, scratch);
    term.rng = &noise;
    return v;
  };
  Rng r0(5);
  term.rng = &r0;
  const double v0 = term(s, a, g);
  CHECK(v0 == doctest::Approx(-0.5 * term.mean_log_prob));
  for (Index i = 0; i < a.size(); ++i) {
    RowMatrix<double> ap = a, am = a;
    ap.data()[i] += 1e-6;
    am.data()[i] -= 1e-6;
    const double num = (value(ap) - value(am)) / 2e-6;
    CHECK(g.data()[i] == doctest::Approx(num).epsilon(1e-5));
  }
}

TEST_CASE("score files: scores of other source data are rejected") {
  const auto src = random_dataset(60, 3, 2, 11), other = random_dataset(60, 3, 2, 12);
  const auto fx = data::transition_features(src);
  data::ScoreFile sf;
  sf.cost = Eigen::VectorXd::LinSpaced(60, -1, 0);
  sf.source_rows = 60;
  sf.source_hash = data::feature_hash(fx);
  const auto path = temp_path("scores.h5");
  data::write_score_file(sf, path);
  const auto ok = load_checked_scores(path, src);
  CHECK(ok.size() == 60);
  CHECK(ok[59] == 0.0);
  CHECK_THROWS_AS(load_checked_scores(path, other), DataError);                       // same size, other content
  CHECK_THROWS_AS(load_checked_scores(path, random_dataset(61, 3, 2, 11)), DataError);  // other size
  CHECK_THROWS_AS(load_checked_scores(path, src, data::NextObs::shifted), DataError); // other transitions
  std::filesystem::remove(path);
}

TEST_CASE("OTDF agent determinism (100 steps) and bit-identical resume, CVAE constraint") {
  using Agent = OTDF<rl::IQL<float>, behavior::CVAE<float>>;
  const auto src = random_dataset(300, 4, 2, 13), tar = random_dataset(120, 4, 2, 14);
  const auto scores = random_scores(300, 15);
  auto c = small_config<Agent>();
  c.agent.batch = 32;
  c.agent.normalize_states = true;
  auto run = [&](Agent& a, int n) {
    for (int t = 0; t < n; ++t) a.train_step();
  };
  Agent a(src, tar, scores, c, 42), b(src, tar, scores, c, 42);
  a.pretrain_behavior();
  long long calls = 0;
  b.pretrain_behavior([&](long long done, long long total) {
    ++calls;
    CHECK(done <= total);
  });
  CHECK(calls == 1);
  run(a, 100);
  run(b, 100);
  CHECK(same_params(a.backbone().parameters(), b.backbone().parameters()));

  const auto path = temp_path("agent.ckpt");
  a.save(path);
  Agent resumed(src, tar, scores, c, 999);  // other seed: everything must come from the file
  resumed.load(path);
  std::filesystem::remove(path);
  CHECK(resumed.steps() == 100);
  CHECK(resumed.behavior_pretrained());
  run(a, 20);
  run(resumed, 20);
  CHECK(same_params(a.backbone().parameters(), resumed.backbone().parameters()));
  RowMatrix<float> obs = tar.obs().topRows(5);
  CHECK(a.policy_action(obs) == resumed.policy_action(obs));

  Agent other(src, tar, scores, c, 43);
  other.pretrain_behavior();
  run(other, 100);
  CHECK_FALSE(same_params(a.backbone().parameters(), other.backbone().parameters()));
}

TEST_CASE("presets: default_reg_weight, the Algo name table, preset rules") {
  CHECK(default_reg_weight("halfcheetah", "kinematic") == 0.1);
  CHECK(default_reg_weight("halfcheetah", "morph") == 0.5);
  CHECK(default_reg_weight("hopper", "kinematic") == 0.5);
  CHECK(parse_enum<Algo>("iql-star") == Algo::iql_star);
  CHECK(parse_enum<Algo>("iql_star") == Algo::iql_star);
  CHECK(std::string(to_string(Algo::iql_star)) == "iql-star");
  CHECK(enum_choices<Algo>() == std::vector<std::string>{"otdf", "uotdf", "iql", "iql-star"});
  CHECK_THROWS_WITH_AS(parse_enum<Algo>("sac"), doctest::Contains("algo 'sac' (expected otdf, uotdf, iql or iql-star)"), InvalidArgument);
  CHECK(preset_rule(Algo::otdf).get_if<ot::TopFractionFilter>() != nullptr);
  CHECK(preset_rule(Algo::uotdf).get_if<ot::ThresholdClampFilter>() != nullptr);
  CHECK(preset_rule(Algo::iql).get_if<ot::TargetOnly>() != nullptr);
  CHECK(preset_rule(Algo::iql_star).get_if<ot::KeepAll>() != nullptr);
  CHECK(preset_rule(Algo::otdf, {0.5, false}).get_if<ot::TopFractionFilter>()->proportion == 0.5);
  // which data each preset uses
  CHECK((preset_rule(Algo::otdf).uses_source() && preset_rule(Algo::otdf).needs_scores()));
  CHECK((preset_rule(Algo::uotdf).uses_source() && preset_rule(Algo::uotdf).needs_scores()));
  CHECK((!preset_rule(Algo::iql).uses_source() && !preset_rule(Algo::iql).needs_scores()));
  CHECK((preset_rule(Algo::iql_star).uses_source() && !preset_rule(Algo::iql_star).needs_scores()));
}

TEST_CASE("a rule in the variant and the same rule as the agent's type give bit-identical runs") {
  const auto src = random_dataset(300, 3, 2, 31), tar = random_dataset(100, 3, 2, 32);
  const auto scores = random_scores(300, 33);
  auto run = [&](auto type, auto rule, const std::vector<double>& sc) {
    using A = typename decltype(type)::type;
    auto c = small_config<A>(rule);
    c.agent.batch = 32;
    A a(src, tar, sc, c, 9);
    a.pretrain_behavior();
    for (int t = 0; t < 20; ++t) a.train_step();
    RowMatrix<float> obs = tar.obs().topRows(4);
    return RowMatrix<float>(a.policy_action(obs));
  };
  using G = behavior::GaussianBehavior<float>;
  CHECK(run(std::type_identity<SmallAgent>{}, preset_rule(Algo::otdf), scores) ==
        run(std::type_identity<OTDF<rl::IQL<float>, G>>{}, ot::TopFractionFilter{}, scores));
  CHECK(run(std::type_identity<SmallAgent>{}, preset_rule(Algo::uotdf), scores) ==
        run(std::type_identity<UOTDF<rl::IQL<float>, G>>{}, ot::ThresholdClampFilter{}, scores));
  CHECK(run(std::type_identity<SmallAgent>{}, preset_rule(Algo::iql_star), {}) ==
        run(std::type_identity<OTDF<rl::IQL<float>, G, ot::KeepAll>>{}, ot::KeepAll{}, {}));
  CHECK(run(std::type_identity<SmallAgent>{}, preset_rule(Algo::iql), {}) ==
        run(std::type_identity<OTDF<rl::IQL<float>, G, ot::TargetOnly>>{}, ot::TargetOnly{}, {}));
}

TEST_CASE_TEMPLATE("OTDF wraps every backbone: constraint term, resume", B, rl::TD3BC<float>, rl::CQL<float>) {
  using Agent = OTDF<B, behavior::GaussianBehavior<float>>;
  const auto src = random_dataset(200, 3, 2, 21), tar = random_dataset(80, 3, 2, 22);
  const auto scores = random_scores(200, 23);
  typename Agent::Config c;
  c.agent.batch = 16;
  c.agent.behavior_fit.steps = 20;
  c.backbone.hidden = {12, 2};
  c.behavior.hidden = nn::HiddenLayers{8, 2};
  Agent a(src, tar, scores, c, 5);
  a.pretrain_behavior();
  bool saw_extra = false;
  for (int t = 0; t < 4; ++t) {
    const auto st = a.train_step();
    CHECK(st.source_kept == 12);  // floor(16 * 0.8)
    CHECK(std::isfinite(st.losses.q));
    saw_extra = saw_extra || std::isfinite(st.losses.actor_extra);
  }
  CHECK(saw_extra);  // the dataset constraint reached the actor loss
  nn::Checkpoint ck;
  a.save(ck);
  Agent b(src, tar, scores, c, 6);
  b.load(ck);
  for (int t = 0; t < 3; ++t) {
    a.train_step();
    b.train_step();
  }
  CHECK(same_params(a.backbone().parameters(), b.backbone().parameters()));
}

TEST_CASE("a user's own behavior model (the minimal skeleton) compiles and trains inside OTDF") {
  using Agent = OTDF<rl::TD3BC<float>, user::UniformBehavior>;
  static_assert(behavior::BehaviorModel<Agent::Behavior>);
  const auto src = random_dataset(200, 3, 2, 41), tar = random_dataset(80, 3, 2, 42);
  const auto scores = random_scores(200, 43);
  Agent::Config c;
  c.agent.batch = 16;
  c.agent.behavior_fit.steps = 250;  // fit in chunks of 100 steps: 3 calls
  c.backbone.hidden = {12, 2};
  Agent a(src, tar, scores, c, 5);
  CHECK(a.behavior_model().max_action == 1.0f);
  a.pretrain_behavior();
  CHECK(a.behavior_model().fits == 3);
  int evaluated = 0;  // TD3+BC updates the actor (and evaluates the constraint) every 2nd step
  for (int t = 1; t <= 4; ++t) {
    const auto st = a.train_step();
    CHECK(st.source_kept == 12);
    if (t % 2 == 0) {
      CHECK(st.mean_log_prob == doctest::Approx(-2 * std::log(2.0)));  // the user model's value
      CHECK(std::isfinite(st.losses.actor));
      ++evaluated;
    } else {  // no actor update: nothing computed, nothing reported (was 0, halving logged means)
      CHECK(std::isnan(st.mean_log_prob));
      CHECK(std::isnan(st.losses.actor));
    }
  }
  CHECK(evaluated == 2);
  nn::Checkpoint ck;
  a.save(ck);
  CHECK(ck.get_scalar<std::int64_t>("behavior.fits") == 3);  // the model's own keys under "behavior"
  Agent b(src, tar, scores, c, 6);
  b.load(ck);
  CHECK(b.behavior_model().fits == 3);
}

TEST_CASE("rule type -> data: a user rule without uses_source/needs_scores is a score-based rule") {
  struct KeepFirstHalf {  // keeps the first half of the batch, weight 0.5: needs scores by default
    void select(std::span<const double> s, ot::BatchSelection& out) const {
      out.clear();
      for (std::size_t i = 0; i < s.size() / 2; ++i) {
        out.kept.push_back(static_cast<int>(i));
        out.weights.push_back(0.5);
      }
    }
  };
  static_assert(ot::BatchFilterRule<KeepFirstHalf>);
  static_assert(ot::rule_uses_source(KeepFirstHalf{}) && ot::rule_needs_scores(KeepFirstHalf{}));
  using Agent = OTDF<rl::IQL<float>, behavior::GaussianBehavior<float>, KeepFirstHalf>;
  const auto src = random_dataset(100, 3, 2, 51), tar = random_dataset(60, 3, 2, 52);
  CHECK_THROWS_AS(Agent(src, tar, {}, small_config<Agent>(), 1), DataError);  // scores required
  Agent a(src, tar, random_scores(100, 53), small_config<Agent>(), 1);
  CHECK(a.constrained());
  const auto st = a.train_step();
  CHECK(st.source_kept == 64);
  CHECK(st.mean_source_weight == 0.5);
  for (std::size_t j = 0; j < 64; ++j) CHECK(a.last_kept_rows()[j] == a.last_source_rows()[j]);
}

TEST_CASE("a user's own backbone and behavior model (the skeletons) compose inside OTDF") {
  static_assert(rl::Backbone<user::LinearBC>);
  using Agent = OTDF<user::LinearBC, user::UniformBehavior, ot::KeepAll>;
  const auto src = random_dataset(100, 3, 2, 61), tar = random_dataset(50, 3, 2, 62);
  Agent::Config c;
  c.agent.batch = 8;
  Agent a(src, tar, {}, c, 1);
  const auto st = a.train_step();
  CHECK(st.batch_rows == 16);
  CHECK(std::isfinite(st.losses.actor));
  CHECK(std::isnan(st.losses.actor_extra));  // KeepAll: a baseline, no constraint
  CHECK(a.backbone().steps() == 1);
  CHECK(a.policy_action(tar.obs().topRows(2)).cols() == 2);
}

}  // namespace algo_test_otdf
