// TD3+BC and CQL backbones: finite-difference checks of every loss (double), unit weights =
// the unweighted loss, the Backbone concept, determinism and bit-identical resume.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <unistd.h>

#include "otdf/rl/cql.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/td3bc.hpp"
#include "rl_test_util.hpp"

namespace rl_test_td3bc_cql {

using namespace otdf;
using namespace otdf::rl;
using namespace otdf::rl::testing;

static_assert(Backbone<IQL<float>> && Backbone<TD3BC<float>> && Backbone<CQL<float>> && Backbone<CQL<double>>);

namespace {
// A backbone whose train_step takes NoActorTerm only: it would fail inside OTDF (which passes
// its dataset constraint), so the concept refuses it.
struct OnlyWithoutActorTerm {
  using Scalar = float;
  struct Config {};
  OnlyWithoutActorTerm(Index, Index, float, const Config&, Rng&) {}
  [[nodiscard]] const Config& config() const { return cfg; }
  StepLosses train_step(const MixedBatch<float>&, Rng&, NoActorTerm&) { return {}; }
  const RowMatrix<float>& act(const ConstMatrixRef<float>&) { return out; }
  [[nodiscard]] long long steps() const { return 0; }
  void save(nn::Checkpoint&, const std::string&) {}
  void load(const nn::Checkpoint&, const std::string&) {}
  Config cfg;
  RowMatrix<float> out;
};
// The same with every actor-loss term accepted: a backbone.
struct AnyActorTerm : OnlyWithoutActorTerm {
  using OnlyWithoutActorTerm::OnlyWithoutActorTerm;
  template <class Term>
  StepLosses train_step(const MixedBatch<float>&, Rng&, Term&) {
    return {};
  }
};
}  // namespace
static_assert(!Backbone<OnlyWithoutActorTerm>);
static_assert(Backbone<AnyActorTerm>);

namespace {
Td3bcConfig small_td3() {
  Td3bcConfig c;
  c.hidden = {12, 2};
  return c;
}
CqlConfig small_cql() {
  CqlConfig c;
  c.hidden = {12, 2};
  c.n_actions = 3;
  return c;
}
}  // namespace

TEST_CASE("TD3+BC losses: gradients match finite differences (double)") {
  Rng rng(31);
  TD3BC<double> agent(4, 2, 1.0, small_td3(), rng);
  const auto b = random_batch<double>(8, 4, 2, rng);
  agent.draw_target_noise(8, 2, rng);
  const RowMatrix<double> noise = agent.target_noise();
  SUBCASE("weighted twin critic loss") {
    nn::ParameterList<double> ps = nn::concat(agent.q1().parameters(), agent.q2().parameters());
    nn::zero_grad(ps);
    agent.critic_loss(b, noise);
    const auto g = flat_grads(ps);
    CHECK(max_param_grad_error(ps, g, [&] { return agent.critic_loss(b, noise); }) < 1e-6);
  }
  SUBCASE("actor loss (lambda held fixed, as it is detached) with an extra term") {
    auto ps = agent.actor().parameters();
    QuadraticTerm extra;
    nn::zero_grad(ps);
    agent.actor_loss(b, extra, nullptr, 0.8);
    const auto g = flat_grads(ps);
    CHECK(max_param_grad_error(ps, g, [&] { return agent.actor_loss(b, extra, nullptr, 0.8); }) < 1e-6);
    // the critic receives no gradient from the actor loss
    auto qs = agent.q1().parameters();
    nn::zero_grad(qs);
    agent.actor_loss(b, extra);
    CHECK(flat_grads(qs).norm() == 0.0);
  }
}

TEST_CASE("CQL losses: gradients match finite differences (double)") {
  Rng rng(32);
  CQL<double> agent(3, 2, 1.0, small_cql(), rng);
  for (auto& p : agent.q_target().parameters()) p.values() += 0.03;
  const auto b = random_batch<double>(6, 3, 2, rng);
  SUBCASE("weighted Bellman loss + CQL(H) penalty w.r.t. both Qs") {
    agent.draw_critic_samples(b, rng);
    auto ps = agent.q().parameters();
    nn::zero_grad(ps);
    double pen = 0;
    agent.critic_loss(b, &pen);
    CHECK(pen != 0.0);
    const auto g = flat_grads(ps);
    CHECK(max_param_grad_error(ps, g, [&] { return agent.critic_loss(b); }) < 1e-6);
  }
  SUBCASE("policy loss alpha log pi - min Q + extra w.r.t. the actor") {
    auto ps = agent.actor().parameters();
    QuadraticTerm extra;
    nn::zero_grad(ps);
    Rng r0(9);
    agent.actor_loss(b, 0.3, r0, extra);
    const auto g = flat_grads(ps);
    CHECK(max_param_grad_error(ps, g, [&] {
            Rng r(9);
            return agent.actor_loss(b, 0.3, r, extra);
          }) < 1e-6);
  }
  SUBCASE("alpha loss w.r.t. log alpha") {
    Vector<double> logp = Vector<double>::LinSpaced(5, -3, 1);
    agent.log_alpha() = 0.4;
    const double l0 = agent.alpha_loss(logp);
    const double g = agent.log_alpha_grad();
    agent.log_alpha() = 0.4 + 1e-6;
    const double lp = agent.alpha_loss(logp);
    CHECK(g == doctest::Approx((lp - l0) / 1e-6).epsilon(1e-6));
    CHECK(l0 == doctest::Approx(-0.4 * ((logp.array() - 2.0).mean())));  // H_target = -action_dim = -2
  }
}

TEST_CASE("TD3+BC and CQL: unit weights give exactly the unweighted critic loss") {
  Rng rng(33);
  auto b = random_batch<double>(7, 3, 2, rng, false);
  auto unweighted = b;
  unweighted.weights.resize(0);  // empty weights: the plain mean
  TD3BC<double> td3(3, 2, 1.0, small_td3(), rng);
  td3.draw_target_noise(7, 2, rng);
  const RowMatrix<double> noise = td3.target_noise();
  // equal up to the compiler's FMA contraction choices (-O3 may fuse the two paths differently)
  CHECK(td3.critic_loss(b, noise) == doctest::Approx(td3.critic_loss(unweighted, noise)).epsilon(1e-14));
  CQL<double> cql(3, 2, 1.0, small_cql(), rng);
  cql.draw_critic_samples(b, rng);
  CHECK(cql.critic_loss(b) == doctest::Approx(cql.critic_loss(unweighted)).epsilon(1e-14));
  // and a non-trivial weight changes it
  b.weights[2] = 0.25;
  CHECK(std::abs(cql.critic_loss(b) - cql.critic_loss(unweighted)) > 1e-6);
}

TEST_CASE("TD3+BC actor loss: lambda = alpha / mean |Q1(s, pi(s))| as in Fujimoto & Gu, recomputed here") {
  Rng rng(35);
  TD3BC<double> agent(4, 2, 1.0, small_td3(), rng);
  const auto b = random_batch<double>(9, 4, 2, rng);
  NoActorTerm none;
  const double loss = agent.actor_loss(b, none);
  // independent evaluation from the networks' forward passes
  const RowMatrix<double> pi = agent.actor().forward(b.states);
  const RowMatrix<double> q = agent.q1().forward(b.states, pi);
  const double lambda = 2.5 / q.cwiseAbs().mean();
  const double expected = -lambda * q.mean() + (pi - b.actions).squaredNorm() / (9.0 * 2.0);
  CHECK(loss == doctest::Approx(expected).epsilon(1e-12));
  CHECK(std::abs(loss - (-q.mean() + (pi - b.actions).squaredNorm() / 18.0)) > 1e-6);  // lambda matters here
}

TEST_CASE("TD3+BC updates its actor every 2nd step; the target noise is clipped and 0.2 max_action wide") {
  Rng rng(36), data(37);
  TD3BC<float> agent(4, 2, 2.0f, small_td3(), rng);
  const auto before = flat_values(agent.actor().parameters());
  const auto q_before = flat_values(agent.q1().parameters());
  const StepLosses s1 = agent.train_step(random_batch<float>(10, 4, 2, data), rng);
  CHECK(flat_values(agent.actor().parameters()) == before);  // step 1: critic only
  CHECK(flat_values(agent.q1().parameters()) != q_before);
  CHECK(std::isnan(s1.actor));
  const StepLosses s2 = agent.train_step(random_batch<float>(10, 4, 2, data), rng);
  CHECK(flat_values(agent.actor().parameters()) != before);  // step 2: the actor too
  CHECK(std::isfinite(s2.actor));
  agent.draw_target_noise(4000, 2, rng);
  const RowMatrix<float>& n = agent.target_noise();
  CHECK(n.cwiseAbs().maxCoeff() <= 0.5f * 2.0f);  // noise_clip x max_action
  CHECK(n.cwiseAbs().maxCoeff() > 0.9f);          // and the clip is reached (0.4 std: 2.5 sigma)
  const double sd = std::sqrt(n.cast<double>().array().square().mean());
  CHECK(sd == doctest::Approx(0.2 * 2.0).epsilon(0.05));  // slightly below 0.4: the clipped tails
}

TEST_CASE("CQL: the critic's samples come from the actor before its step (CORL's order)") {
  // Two agents alike but for the actor's learning rate: the first step's critic loss must not
  // depend on it, since every loss is computed before any optimizer steps.
  auto first_critic_loss = [](double policy_lr) {
    Rng rng(38), data(39);
    CqlConfig c = small_cql();
    c.policy_lr = policy_lr;
    CQL<double> agent(3, 2, 1.0, c, rng);
    const StepLosses s = agent.train_step(random_batch<double>(8, 3, 2, data), rng);
    return std::pair{s.q, s.cql_penalty};
  };
  const auto slow = first_critic_loss(3e-5), fast = first_critic_loss(0.5);
  CHECK(slow.first == fast.first);
  CHECK(slow.second == fast.second);
}

TEST_CASE("CQL: the entropy temperature learns at the policy's rate unless alpha_lr is given (CORL)") {
  // Adam's first step moves log_alpha by lr (|m_hat / sqrt(v_hat)| = 1), so |log alpha| after
  // one step is the temperature's learning rate.
  auto log_alpha_after_one_step = [](double policy_lr, std::optional<double> alpha_lr) {
    Rng rng(41), data(42);
    CqlConfig c = small_cql();
    c.policy_lr = policy_lr;
    c.alpha_lr = alpha_lr;
    CQL<double> agent(3, 2, 1.0, c, rng);
    agent.train_step(random_batch<double>(8, 3, 2, data), rng);
    return std::abs(std::log(agent.alpha()));
  };
  CHECK(log_alpha_after_one_step(1e-2, std::nullopt) == doctest::Approx(1e-2).epsilon(1e-3));
  CHECK(log_alpha_after_one_step(2e-3, std::nullopt) == doctest::Approx(2e-3).epsilon(1e-3));
  CHECK(log_alpha_after_one_step(1e-2, 1e-3) == doctest::Approx(1e-3).epsilon(1e-3));
  Rng rng(43);
  CqlConfig bad = small_cql();
  bad.alpha_lr = 0.0;
  CHECK_THROWS_WITH_AS(CQL<double>(3, 2, 1.0, bad, rng), doctest::Contains("alpha_lr"), InvalidArgument);
}

TEST_CASE("backbones refuse batches whose members do not fit") {
  Rng rng(40);
  IQL<float> iql(3, 2, 1.0f, IqlConfig{}, rng);
  TD3BC<float> td3(3, 2, 1.0f, small_td3(), rng);
  CQL<float> cql(3, 2, 1.0f, small_cql(), rng);
  const auto good = random_batch<float>(6, 3, 2, rng);
  const auto refused = [&](const MixedBatch<float>& b, const std::string& member) {
    for (const std::string who : {"IQL", "TD3BC", "CQL"}) {
      CAPTURE(who);
      try {
        if (who == "IQL") iql.train_step(b, rng);
        if (who == "TD3BC") td3.train_step(b, rng);
        if (who == "CQL") cql.train_step(b, rng);
        FAIL("accepted");
      } catch (const InvalidArgument& e) {
        CHECK(std::string(e.what()).find("'" + member + "'") != std::string::npos);
      }
    }
  };
  auto b = good;
  b.weights.resize(3);  // fewer weights than rows: read past the end before
  refused(b, "weights");
  b = good;
  b.rewards.resize(5);
  refused(b, "rewards");
  b = good;
  b.not_done.resize(7);
  refused(b, "not_done");
  b = good;
  b.actions.resize(6, 3);
  refused(b, "actions");
  b = good;
  b.weights.resize(0);  // no weights: unweighted, accepted
  CHECK_NOTHROW(td3.train_step(b, rng));
}

TEST_CASE_TEMPLATE("backbone determinism (100 steps) and bit-identical resume", B, TD3BC<float>, CQL<float>,
                   IQL<float>) {
  typename B::Config c;
  c.hidden = {12, 2};
  if constexpr (std::is_same_v<B, CQL<float>>) c.n_actions = 2;
  auto run = [](B& agent, Rng& rng, Rng& data, int n) {
    for (int t = 0; t < n; ++t) agent.train_step(random_batch<float>(10, 4, 2, data), rng, QuadraticTerm{});
  };
  Rng ra(3), rb(3), da(4), db(4);
  B a(4, 2, 1.0f, c, ra), b(4, 2, 1.0f, c, rb);
  run(a, ra, da, 100);
  run(b, rb, db, 100);
  CHECK(same_values(a.parameters(), b.parameters()));
  const auto path = std::filesystem::temp_directory_path() / ("otdf_backbone_" + std::to_string(::getpid()) + ".ckpt");
  nn::Checkpoint ck;
  a.save(ck, "b");
  ck.save(path);
  Rng rc(77);
  B resumed(4, 2, 1.0f, c, rc);
  resumed.load(nn::Checkpoint::load(path), "b");
  std::filesystem::remove(path);
  CHECK(resumed.steps() == 100);
  Rng rr = ra, d1(5), d2(5);
  run(a, ra, d1, 21);
  run(resumed, rr, d2, 21);
  CHECK(same_values(a.parameters(), resumed.parameters()));
  RowMatrix<float> obs = RowMatrix<float>::Ones(3, 4);
  CHECK(a.act(obs) == resumed.act(obs));
}

}  // namespace rl_test_td3bc_cql
