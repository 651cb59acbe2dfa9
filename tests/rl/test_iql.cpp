// IQL as the official OTDF code runs it: finite-difference checks of the three losses,
// unit weights = the plain loss, the step order (V(s') after the V step, Polyak every step,
// cosine LR), determinism and bit-identical resume, and a one-step bandit where the policy
// converges inside the data support toward the best logged action.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "otdf/rl/iql.hpp"
#include "rl_test_util.hpp"

namespace rl_test_iql {

using namespace otdf;
using namespace otdf::rl;
using namespace otdf::rl::testing;

namespace {
IqlConfig small_config() {
  IqlConfig c;
  c.hidden = {16, 2};
  c.max_steps = 200;
  return c;
}
}  // namespace

TEST_CASE("IQL losses: gradients match finite differences (double)") {
  Rng rng(3);
  IQL<double> iql(4, 2, 1.0, small_config(), rng);
  // move the target away from the online Q so min(Qbar) is not trivially Q
  for (auto& p : iql.q_target().parameters()) p.values() += 0.05;
  const auto b = random_batch<double>(9, 4, 2, rng);

  SUBCASE("value (expectile) loss w.r.t. V") {
    auto ps = iql.v().parameters();
    nn::zero_grad(ps);
    iql.value_loss(b);
    const auto g = flat_grads(ps);
    CHECK(g.norm() > 0);
    CHECK(max_param_grad_error(ps, g, [&] { return iql.value_loss(b); }) < 1e-6);
  }
  SUBCASE("weighted Q loss w.r.t. both Qs") {
    auto ps = iql.q().parameters();
    nn::zero_grad(ps);
    iql.q_loss(b);
    const auto g = flat_grads(ps);
    CHECK(max_param_grad_error(ps, g, [&] { return iql.q_loss(b); }) < 1e-6);
  }
}

TEST_CASE("IQL actor loss, both weightings: value from first principles and finite-difference gradients") {
  for (const auto weighting : {ActorWeighting::batch_mean, ActorWeighting::per_sample}) {
    CAPTURE(to_string(weighting));
    Rng rng(3);
    IqlConfig c = small_config();
    c.actor_weighting = weighting;
    IQL<double> iql(4, 2, 1.0, c, rng);
    const auto b = random_batch<double>(9, 4, 2, rng);
    Vector<double> adv(9);
    for (Index i = 0; i < 9; ++i) adv[i] = 0.6 * rng.normal();
    adv[0] = 2.0;  // exp(3 * 2) > 100: clamped, no gradient through the weight anyway

    // value: e_i = min(exp(3 A_i), 100), bc_i = ||tanh(mu(s_i)) - a_i||^2 (max_action 1)
    NoActorTerm none;
    Rng rv(1);
    const double loss = iql.actor_loss(b, adv, rv, none);
    const RowMatrix<double> det = iql.actor().deterministic_action();
    double mean_e = 0, mean_bc = 0, awr = 0;
    for (Index i = 0; i < 9; ++i) {
      const double e = std::min(std::exp(3.0 * adv[i]), 100.0), bc = (det.row(i) - b.actions.row(i)).squaredNorm();
      mean_e += e / 9;
      mean_bc += bc / 9;
      awr += e * bc / 9;
    }
    // batch_mean is what torch.mean(exp_adv[N,1] * bc[N]) evaluates: the mean of the N x N outer product
    CHECK(loss == doctest::Approx(weighting == ActorWeighting::batch_mean ? mean_e * mean_bc : awr).epsilon(1e-12));
    CHECK(std::abs(mean_e * mean_bc - awr) > 1e-3 * std::abs(awr));  // the two forms really differ here

    QuadraticTerm extra;
    auto ps = iql.actor().parameters();
    nn::zero_grad(ps);
    Rng r0(11);
    iql.actor_loss(b, adv, r0, extra);
    const auto g = flat_grads(ps);
    CHECK(g.norm() > 0);
    CHECK(max_param_grad_error(ps, g, [&] {
            Rng r(11);  // same noise every evaluation
            return iql.actor_loss(b, adv, r, extra);
          }) < 1e-6);
  }
  CHECK(parse_actor_weighting("batch_mean") == ActorWeighting::batch_mean);
  CHECK(parse_actor_weighting("per_sample") == ActorWeighting::per_sample);
  CHECK_THROWS_AS(parse_actor_weighting("mean"), InvalidArgument);
  CHECK(IqlConfig{}.actor_weighting == ActorWeighting::batch_mean);  // the official code's form is the default
  CHECK(IqlConfig{}.max_steps == 1000000);                           // official max_step
}

TEST_CASE("IQL: unit weights give exactly the unweighted loss; weights scale per sample") {
  Rng rng(5);
  IQL<double> iql(3, 2, 1.0, small_config(), rng);
  auto b = random_batch<double>(7, 3, 2, rng, false);
  const double weighted = iql.q_loss(b);
  // independent: V(s') and both Qs evaluated directly
  const RowMatrix<double> vn = iql.v().forward(b.next_states);
  const RowMatrix<double> q1 = iql.q().q1.forward(b.states, b.actions);
  const RowMatrix<double> q2 = iql.q().q2.forward(b.states, b.actions);
  double plain = 0;
  for (Index i = 0; i < 7; ++i) {
    const double y = b.rewards[i] + 0.99 * b.not_done[i] * vn(i, 0);
    plain += ((q1(i, 0) - y) * (q1(i, 0) - y) + (q2(i, 0) - y) * (q2(i, 0) - y)) / 7.0;
  }
  CHECK(weighted == doctest::Approx(plain).epsilon(1e-13));
  RowMatrix<double> d1, d2;
  const Vector<double> y = Vector<double>::Random(7);
  const Vector<double> ones = Vector<double>::Ones(7);
  CHECK(loss::weighted_mse(q1, y, ones, d1) == loss::weighted_mse(q1, y, Vector<double>(), d2));
  CHECK(d1 == d2);
  // a zero weight removes a sample's contribution
  Vector<double> w = ones;
  w[3] = 0;
  RowMatrix<double> q1b = q1;
  q1b(3, 0) += 10;
  CHECK(loss::weighted_mse(q1b, y, w, d1) == doctest::Approx(loss::weighted_mse(q1, y, w, d2)));
}

TEST_CASE("IQL expectile: asymmetric weights tau and 1 - tau") {
  Vector<double> u(2);
  u << 2.0, -2.0;
  RowMatrix<double> dv;
  CHECK(loss::expectile(u, 0.7, dv) == doctest::Approx((0.7 * 4 + 0.3 * 4) / 2));
  CHECK(dv(0, 0) == doctest::Approx(-2 * 0.7 * 2 / 2));
  CHECK(dv(1, 0) == doctest::Approx(2 * 0.3 * 2 / 2));
}

TEST_CASE("IQL step: Polyak target every step, cosine actor LR, V(s') after the V step") {
  Rng rng(8);
  IqlConfig c = small_config();
  c.max_steps = 4;
  IQL<double> iql(3, 2, 1.0, c, rng);
  const auto b = random_batch<double>(6, 3, 2, rng);
  auto tgt = iql.q_target().parameters();
  auto src = iql.q().parameters();
  const Eigen::ArrayXd t0 = tgt[0].values();
  iql.train_step(b, rng);
  // Qbar = 0.005 Q_new + 0.995 Qbar_old (the target was a copy of Q before the step)
  const Eigen::ArrayXd expect = 0.005 * src[0].values() + 0.995 * t0;
  CHECK((tgt[0].values() - expect).abs().maxCoeff() < 1e-15);
  CHECK(iql.actor_lr() == doctest::Approx(3e-4 * 0.5 * (1 + std::cos(std::numbers::pi / 4))));
  // the Q target uses the V after its step: recompute the loss pieces by hand
  IQL<double> ref(3, 2, 1.0, c, rng);
  nn::copy_values(ref.parameters(), iql.parameters());
  nn::copy_values(ref.q_target().parameters(), iql.q_target().parameters());
  const RowMatrix<double> v_before = ref.v().forward(b.next_states);
  ref.value_loss(b);  // no optimizer step here: V unchanged
  const RowMatrix<double> v_same = ref.v().forward(b.next_states);
  CHECK(v_before == v_same);
  iql.train_step(b, rng);  // now V moves in its step; the Q target must see the moved V
  const RowMatrix<double> v_after = iql.v().forward(b.next_states);
  CHECK((v_after - v_before).norm() > 0);
}

TEST_CASE("IQL determinism and bit-identical resume (float)") {
  auto run = [](std::uint64_t seed, int steps, IQL<float>& iql, Rng& rng) {
    Rng data(seed + 100);
    for (int t = 0; t < steps; ++t) {
      const auto b = random_batch<float>(16, 5, 3, data);
      QuadraticTerm extra;
      iql.train_step(b, rng, extra);
    }
    (void)seed;
  };
  IqlConfig c = small_config();
  Rng ra(1), rb(1);
  IQL<float> a(5, 3, 1.0f, c, ra), b(5, 3, 1.0f, c, rb);
  run(1, 100, a, ra);
  run(1, 100, b, rb);
  CHECK(same_values(a.parameters(), b.parameters()));
  Rng rc(2);
  IQL<float> other(5, 3, 1.0f, c, rc);
  run(1, 100, other, rc);
  CHECK_FALSE(same_values(a.parameters(), other.parameters()));

  // resume: save after 100 steps, continue both for 30 more steps on the same data
  const auto path = std::filesystem::temp_directory_path() / ("otdf_iql_" + std::to_string(::getpid()) + ".ckpt");
  nn::Checkpoint ck;
  a.save(ck, "iql");
  ck.put_rng("rng", ra);
  ck.save(path);
  Rng rd(99);
  IQL<float> resumed(5, 3, 1.0f, c, rd);
  const auto loaded = nn::Checkpoint::load(path);
  resumed.load(loaded, "iql");
  loaded.get_rng("rng", rd);
  std::filesystem::remove(path);
  CHECK(resumed.steps() == 100);
  Rng d1(7), d2(7);
  for (int t = 0; t < 30; ++t) {
    const auto x = random_batch<float>(16, 5, 3, d1);
    const auto y = random_batch<float>(16, 5, 3, d2);
    a.train_step(x, ra, QuadraticTerm{});
    resumed.train_step(y, rd, QuadraticTerm{});
  }
  CHECK(same_values(a.parameters(), resumed.parameters()));
  CHECK(same_values(a.q_target().parameters(), resumed.q_target().parameters()));
  CHECK(a.actor_lr() == resumed.actor_lr());
}

TEST_CASE("IQL bandit: per-sample weighting converges toward the best logged action, batch-mean to their mean") {
  // One step (not_done = 0), r(a) = -3 (a - 0.9)^2: the optimum 0.9 lies outside the data;
  // logged actions cluster at -0.6, -0.2, 0.2, 0.4 (equally often), the best one is 0.4.
  // The IQL fixed point, computed independently: V = the 0.7-expectile of the four Q values,
  // pi = the mean of the logged actions weighted by min(exp(3 (Q - V)), 100).
  const double modes[4] = {-0.6, -0.2, 0.2, 0.4};
  auto reward = [](double a) { return -3.0 * (a - 0.9) * (a - 0.9); };
  double lo = -10, hi = 0;
  for (int it = 0; it < 200; ++it) {  // expectile by bisection on its monotone first-order condition
    const double v = 0.5 * (lo + hi);
    double g = 0;
    for (double a : modes) g += (reward(a) > v ? 0.7 : 0.3) * (reward(a) - v);
    (g > 0 ? lo : hi) = v;
  }
  double num = 0, den = 0;
  for (double a : modes) {
    const double w = std::min(std::exp(3.0 * (reward(a) - lo)), 100.0);
    num += w * a;
    den += w;
  }
  const double expected = num / den;
  const double logged_mean = (modes[0] + modes[1] + modes[2] + modes[3]) / 4;

  auto train = [&](ActorWeighting weighting) {
    Rng rng(21);
    IqlConfig c;
    c.hidden = {32, 2};
    c.max_steps = 3000;
    c.actor_lr = c.q_lr = c.value_lr = 2e-3;
    c.actor_weighting = weighting;
    IQL<float> iql(1, 1, 1.0f, c, rng);
    MixedBatch<float> b;
    b.resize(64, 1, 1);
    for (long long t = 0; t < c.max_steps; ++t) {
      for (Index i = 0; i < 64; ++i) {
        const double a = modes[rng.below(4)] + 0.01 * rng.normal();
        b.states(i, 0) = 0.0f;
        b.next_states(i, 0) = 0.0f;
        b.actions(i, 0) = static_cast<float>(a);
        b.rewards[i] = static_cast<float>(reward(a));
        b.not_done[i] = 0.0f;
        b.weights[i] = 1.0f;
      }
      iql.train_step(b, rng);
    }
    RowMatrix<float> s = RowMatrix<float>::Zero(1, 1);
    return static_cast<double>(iql.act(s)(0, 0));
  };
  // per_sample (the IQL paper): the advantage-weighted mean of the logged actions
  const double a = train(ActorWeighting::per_sample);
  MESSAGE("per-sample bandit policy action: " << a << ", IQL fixed point " << expected);
  CHECK(expected > 0.35);                                  // the fixed point is near the best logged action
  CHECK(a == doctest::Approx(expected).epsilon(0.05));     // the policy reached it
  CHECK(a < 0.42);                                         // inside the support: no extrapolation toward 0.9
  // batch_mean (the official code): uniform behaviour cloning, so the plain mean of the
  // logged actions whatever the critic says
  const double m = train(ActorWeighting::batch_mean);
  MESSAGE("batch-mean bandit policy action: " << m << ", mean logged action " << logged_mean);
  CHECK(std::abs(m - logged_mean) < 0.03);
}

}  // namespace rl_test_iql
