// Gym semantics of the four robots on hand-set states, reset noise, time limit, determinism,
// state restore, rollouts, normalized scores and replay of self-generated data.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "otdf/data/dataset.hpp"
#include "otdf/env/env.hpp"

namespace env_test_gym_env {

using namespace otdf::env;
using otdf::RowMatrix;
using otdf::Rng;

namespace {

Eigen::VectorXd qpos_of(const GymEnv& e) { return Eigen::Map<const Eigen::VectorXd>(e.data()->qpos, e.model()->nq); }

Eigen::VectorXd random_action(Rng& rng, int n) {
  Eigen::VectorXd a(n);
  for (int i = 0; i < n; ++i) a[i] = rng.uniform(-1, 1);
  return a;
}

// The env's frame-skip step done by hand on a separate mjData: returns qpos[0] and the torso
// xpos after the step (an independent check of the env's bookkeeping).
struct RawStep {
  double qpos0, xpos_torso;
  Eigen::VectorXd qpos, qvel;
};
RawStep raw_step(const GymEnv& env, const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel, const Eigen::VectorXd& a) {
  const mjModel* m = env.model();
  mjData* d = mj_makeData(m);
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = qpos[i];
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = qvel[i];
  mj_forward(m, d);
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = a[i];
  for (int k = 0; k < env.spec().frame_skip; ++k) mj_step(m, d);
  RawStep r{d->qpos[0], d->xpos[3 * 1], Eigen::Map<Eigen::VectorXd>(d->qpos, m->nq),
            Eigen::Map<Eigen::VectorXd>(d->qvel, m->nv)};
  mj_deleteData(d);
  return r;
}

}  // namespace

TEST_CASE("observation layout and reward on hand-set states") {
  Rng rng(7);
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    GymEnv env(r);
    const auto& spec = env.spec();
    const mjModel* m = env.model();
    Eigen::VectorXd qpos = Eigen::Map<const Eigen::VectorXd>(m->qpos0, m->nq);
    Eigen::VectorXd qvel(m->nv);
    for (int i = 0; i < m->nq; ++i) qpos[i] += rng.uniform(-0.05, 0.05);
    for (int i = 0; i < m->nv; ++i) qvel[i] = rng.uniform(-1, 1);
    qvel[m->nv - 1] = 25.0;  // beyond the Hopper/Walker clip
    env.set_state(qpos, qvel);
    const auto& q = env.data()->qpos;
    const Eigen::VectorXd obs0 = env.observation();
    REQUIRE(obs0.size() == spec.obs_dim);
    for (int i = spec.qpos_skip; i < m->nq; ++i) CHECK(obs0[i - spec.qpos_skip] == q[i]);
    const int nv_off = m->nq - spec.qpos_skip;
    for (int i = 0; i < m->nv - 1; ++i) CHECK(obs0[nv_off + i] == qvel[i]);
    CHECK(obs0[nv_off + m->nv - 1] == (r == Robot::hopper || r == Robot::walker2d ? 10.0 : 25.0));
    for (int i = nv_off + m->nv; i < spec.obs_dim; ++i) CHECK(obs0[i] == 0.0);  // Ant contact dims

    const double x_before = r == Robot::ant ? env.data()->xpos[3] : q[0];
    const Eigen::VectorXd qpos_set = qpos_of(env);  // Ant: quaternion normalised by forward
    const Eigen::VectorXd a = random_action(rng, spec.act_dim);
    const StepResult s = env.step(a);
    const RawStep raw = raw_step(env, qpos_set, qvel, a);
    CHECK(raw.qpos0 == doctest::Approx(q[0]).epsilon(1e-10));  // up to solver warm-start round-off
    const double x_after = r == Robot::ant ? raw.xpos_torso : raw.qpos0;
    const double ctrl_w = r == Robot::halfcheetah ? 0.1 : r == Robot::ant ? 0.5 : 1e-3;
    const double alive = r == Robot::halfcheetah ? 0.0 : 1.0;
    const double dt = r == Robot::halfcheetah || r == Robot::ant ? 0.05 : 0.008;
    CHECK(env.dt() == doctest::Approx(dt).epsilon(1e-15));
    CHECK(s.reward == doctest::Approx((x_after - x_before) / dt + alive - ctrl_w * a.squaredNorm()).epsilon(1e-12));
    if (r == Robot::ant) {
      // the stale xpos (last RK4 stage) differs from the final position
      CHECK(std::abs(raw.xpos_torso - raw.qpos0) > 1e-8);
      CHECK(env.progress_lag() == doctest::Approx(raw.xpos_torso - raw.qpos0).epsilon(1e-12));
    } else {
      CHECK(env.progress_lag() == 0.0);
    }
  }
}

TEST_CASE("termination tests on hand-set states") {
  auto unhealthy = [](Robot r, std::vector<std::pair<int, double>> qpos_edits, int vel_index = -1, double vel = 0) {
    GymEnv env(r);
    const mjModel* m = env.model();
    Eigen::VectorXd qpos = Eigen::Map<const Eigen::VectorXd>(m->qpos0, m->nq);
    Eigen::VectorXd qvel = Eigen::VectorXd::Zero(m->nv);
    for (auto [i, v] : qpos_edits) qpos[i] = v;
    if (vel_index >= 0) qvel[vel_index] = vel;
    env.set_state(qpos, qvel);
    return env.spec().unhealthy(env.data(), m->nq, m->nv);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(unhealthy(Robot::halfcheetah, {{1, -5.0}, {2, 3.0}}));  // never terminates
  // Hopper: z > 0.7, |pitch| < 0.2, |state[2:]| < 100 (unclipped velocities), finite
  CHECK_FALSE(unhealthy(Robot::hopper, {{1, 0.71}, {2, 0.19}}));
  CHECK(unhealthy(Robot::hopper, {{1, 0.7}}));
  CHECK(unhealthy(Robot::hopper, {{2, -0.2}}));
  CHECK(unhealthy(Robot::hopper, {}, 5, 100.0));
  CHECK_FALSE(unhealthy(Robot::hopper, {}, 5, 99.0));
  CHECK(unhealthy(Robot::hopper, {}, 0, 500.0));        // state[2:] holds every velocity, the x one too
  CHECK_FALSE(unhealthy(Robot::hopper, {{0, 500.0}}));  // but not the x position
  CHECK(unhealthy(Robot::hopper, {}, 1, nan));
  // Walker2d: 0.8 < z < 2, -1 < pitch < 1, nothing else
  CHECK_FALSE(unhealthy(Robot::walker2d, {{1, 1.99}, {2, -0.99}}));
  CHECK(unhealthy(Robot::walker2d, {{1, 0.8}}));
  CHECK(unhealthy(Robot::walker2d, {{1, 2.0}}));
  CHECK(unhealthy(Robot::walker2d, {{2, 1.0}}));
  CHECK_FALSE(unhealthy(Robot::walker2d, {}, 4, 1000.0));
  // Ant: 0.2 <= z <= 1 (inclusive), finite
  CHECK_FALSE(unhealthy(Robot::ant, {{2, 0.2}}));
  CHECK_FALSE(unhealthy(Robot::ant, {{2, 1.0}}));
  CHECK(unhealthy(Robot::ant, {{2, 1.0001}}));
  CHECK(unhealthy(Robot::ant, {{2, 0.1999}}));
  CHECK(unhealthy(Robot::ant, {}, 6, nan));
}

TEST_CASE("reset-noise distributions") {
  struct Expect {
    Robot r;
    double qpos_half_width;  // U(-w, w) on qpos
    bool normal_vel;         // 0.1 N(0,1) (else U(-0.005, 0.005))
  };
  for (const Expect e : {Expect{Robot::halfcheetah, 0.1, true}, Expect{Robot::hopper, 0.005, false},
                         Expect{Robot::walker2d, 0.005, false}}) {
    CAPTURE(robot_name(e.r));
    GymEnv env(e.r);
    const mjModel* m = env.model();
    Rng rng(11);
    const int n = 4000;
    double sp = 0, sp2 = 0, sv = 0, sv2 = 0, maxp = 0, maxv = 0;
    for (int k = 0; k < n; ++k) {
      env.reset(rng);
      for (int i = 0; i < m->nq; ++i) {
        const double x = env.data()->qpos[i] - m->qpos0[i];
        sp += x, sp2 += x * x, maxp = std::max(maxp, std::abs(x));
      }
      for (int i = 0; i < m->nv; ++i) {
        const double v = env.data()->qvel[i];
        sv += v, sv2 += v * v, maxv = std::max(maxv, std::abs(v));
      }
    }
    const double np = n * m->nq, nv = n * m->nv, w = e.qpos_half_width;
    CHECK(std::abs(sp / np) < 4 * w / std::sqrt(3 * np));
    CHECK(sp2 / np == doctest::Approx(w * w / 3).epsilon(0.03));
    CHECK(maxp <= w);
    CHECK(maxp > 0.99 * w);
    const double var_v = e.normal_vel ? 0.01 : 0.005 * 0.005 / 3;
    CHECK(std::abs(sv / nv) < 4 * std::sqrt(var_v / nv));
    CHECK(sv2 / nv == doctest::Approx(var_v).epsilon(0.03));
    if (e.normal_vel)
      CHECK(maxv > 0.3);  // a normal, not a uniform
    else
      CHECK(maxv <= 0.005);
  }
  // Ant: the quaternion gets noise and is normalised by forward()
  GymEnv ant(Robot::ant);
  Rng rng(3);
  for (int k = 0; k < 20; ++k) {
    const auto obs = ant.reset(rng);
    CHECK(obs.segment(1, 4).norm() == doctest::Approx(1.0).epsilon(1e-14));
    CHECK(std::abs(obs[1] - 1.0) > 1e-6);
  }
}

TEST_CASE("time limit vs terminal") {
  GymEnv hc(Robot::halfcheetah, EnvOptions{{}, Inertia::legacy, 30});
  Rng rng(1);
  hc.reset(rng);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  for (int t = 1; t <= 30; ++t) {
    const StepResult s = hc.step(zero);
    CHECK_FALSE(s.terminal);
    CHECK(s.timeout == (t == 30));
  }
  hc.reset(rng);
  CHECK(hc.elapsed_steps() == 0);

  // A Hopper driven hard falls: terminal before the limit, and never flagged as a timeout.
  GymEnv hop(Robot::hopper);
  hop.reset(rng);
  Eigen::VectorXd a = Eigen::VectorXd::Constant(3, 1.0);
  int t = 0;
  StepResult s = hop.step(a);
  for (t = 1; !s.done(); ++t) s = hop.step(a);
  CHECK(s.terminal);
  CHECK_FALSE(s.timeout);
  CHECK(t < 1000);
}

TEST_CASE("determinism for a seed; copies are independent and continue identically") {
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    GymEnv a(r), b(r);
    Rng ra(42), rb(42), act_rng(5);
    CHECK(a.reset(ra) == b.reset(rb));
    std::vector<Eigen::VectorXd> actions;
    for (int t = 0; t < 20; ++t) actions.push_back(random_action(act_rng, a.act_dim()));
    for (int t = 0; t < 10; ++t) {
      const StepResult sa = a.step(actions[t]);
      const StepResult sb = b.step(actions[t]);
      CHECK(sa.obs == sb.obs);
      CHECK(sa.reward == sb.reward);
    }
    GymEnv c(a);  // copy mid-episode
    for (int t = 10; t < 20; ++t) {
      const StepResult sa = a.step(actions[t]);
      const StepResult sc = c.step(actions[t]);
      CHECK(sa.obs == sc.obs);
      CHECK(sa.reward == sc.reward);
    }
    CHECK(c.shared_model().get() == a.shared_model().get());  // the compiled model is shared
    Rng other(43);
    CHECK(b.reset(other) != a.reset(ra));
  }
}

TEST_CASE("restore from an observation reproduces the next step (with the Ant's lag)") {
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    GymEnv run(r), probe(r);
    Rng rng(9), act_rng(10);
    run.reset(rng);
    for (int t = 0; t < 5; ++t) run.step(0.2 * random_action(act_rng, run.act_dim()));  // stay below the clip
    const Eigen::VectorXd obs = run.observation();
    const double lag = run.progress_lag();
    CHECK(probe.restore(obs, lag));
    CHECK((probe.observation() - obs).cwiseAbs().maxCoeff() < 1e-12);
    const Eigen::VectorXd a = random_action(act_rng, run.act_dim());
    const StepResult s1 = run.step(a);
    const Eigen::VectorXd next = s1.obs;
    const StepResult s2 = probe.step(a);
    CHECK((s2.obs - next).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(s2.reward == doctest::Approx(s1.reward).epsilon(1e-9));
  }
  // A velocity at the clip means the state is unknown.
  GymEnv hop(Robot::hopper);
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(11);
  obs[0] = 1.25;
  CHECK(hop.restore(obs));
  obs[10] = -10.0;
  CHECK_FALSE(hop.restore(obs));
}

TEST_CASE("bad input: wrong dims are clear errors") {
  GymEnv hc(Robot::halfcheetah);
  CHECK_THROWS_WITH_AS(hc.step(Eigen::VectorXd::Zero(5)), doctest::Contains("action has 5 values, expected 6"),
                       otdf::InvalidArgument);
  CHECK_THROWS_WITH_AS(hc.restore(Eigen::VectorXd::Zero(11)), doctest::Contains("expected 17"), otdf::InvalidArgument);
  CHECK_THROWS_AS(GymEnv(Robot::hopper, hc.shared_model()), otdf::InvalidArgument);
  otdf::data::TransitionDataset ds;
  ds.observations = xt::zeros<float>({4, 11});
  ds.next_observations = xt::zeros<float>({4, 11});
  ds.actions = xt::zeros<float>({4, 3});
  ds.rewards = xt::zeros<float>({4});
  ds.terminals = xt::zeros<float>({4});
  CHECK_THROWS_WITH_AS(replay(hc, ds, 1, "hopper.hdf5"), doctest::Contains("do not match robot 'halfcheetah'"),
                       otdf::DataError);
}

TEST_CASE("normalized scores: D4RL and OTDF references") {
  CHECK(normalized_score(Robot::halfcheetah, Domain::source, -280.178953) == doctest::Approx(0.0));
  CHECK(normalized_score(Robot::halfcheetah, Domain::source, 12135.0) == doctest::Approx(100.0));
  CHECK(normalized_score(Robot::hopper, Domain::kinematic, 2842.73) == doctest::Approx(100.0));
  CHECK(reference_scores(Robot::hopper, Domain::kinematic).min == doctest::Approx(-26.3360015397715));
  CHECK(reference_scores(Robot::hopper, Domain::source).min == doctest::Approx(-20.272305));
  CHECK(reference_scores(Robot::walker2d, Domain::morph).max == doctest::Approx(4398.43));
  CHECK(reference_scores(Robot::ant, Domain::gravity).max == doctest::Approx(4317.065));
  CHECK(reference_scores(Robot::halfcheetah, domain_from_name("morph")).max == doctest::Approx(9713.59));
  CHECK_THROWS_AS(domain_from_name("wind"), otdf::InvalidArgument);
}

TEST_CASE("rollouts: one fixed-size batch per step, deterministic for a seed and any thread count") {
  GymEnv hop(Robot::hopper);
  // A fixed linear policy (bounded by tanh), as a batch map.
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(11, 3);
  Rng wr(4);
  for (int i = 0; i < w.size(); ++i) w.data()[i] = wr.normal(0, 0.3);
  long calls = 0;
  auto policy = [&](const RowMatrix<double>& obs) -> RowMatrix<double> {
    ++calls;
    CHECK(obs.rows() == 6);
    return (obs * w).array().tanh().matrix();
  };
  const Rng seed(123);
  const EvalResult r1 = evaluate(hop, policy, Domain::source, 6, seed, 1);
  const long calls1 = calls;
  const EvalResult r2 = evaluate(hop, policy, Domain::source, 6, seed, 2);
  CHECK(r1.returns == r2.returns);
  CHECK(r1.lengths == r2.lengths);
  CHECK(calls == 2 * calls1);
  CHECK(calls1 == *std::max_element(r1.lengths.begin(), r1.lengths.end()));
  for (std::size_t i = 0; i < r1.returns.size(); ++i)
    CHECK(r1.normalized[i] == doctest::Approx(normalized_score(Robot::hopper, Domain::source, r1.returns[i])));

  // Each episode equals a sequential single-env run with the forked generator.
  GymEnv single(hop);
  Rng ep = seed.fork(3);
  Eigen::VectorXd obs = single.reset(ep);
  double ret = 0;
  for (int t = 0; t < 1000; ++t) {
    RowMatrix<double> row = (obs.transpose() * w).array().tanh().matrix();
    const StepResult s = single.step(Eigen::VectorXd(row.transpose()));
    ret += s.reward;
    obs = s.obs;
    if (s.done()) {
      CHECK(t + 1 == r1.lengths[3]);
      break;
    }
  }
  CHECK(ret == doctest::Approx(r1.returns[3]).epsilon(1e-12));

  CHECK_THROWS_AS(evaluate(hop, [](const RowMatrix<double>& o) { return RowMatrix<double>::Zero(o.rows(), 2); }, Domain::source, 2,
                           seed, 1),
                  otdf::InvalidArgument);
}

TEST_CASE("replay of self-generated data: float32 round-off, Ant lag rule, clipped rows skipped") {
  for (Robot r : all_robots) {
    CAPTURE(std::string(robot_name(r)));
    GymEnv env(r, EnvOptions{{named_shift(r, "morph")}, Inertia::legacy, 60});
    Rng rng(21), act_rng(22);
    const std::size_t n = 200;
    otdf::data::TransitionDataset ds;
    ds.observations = xt::zeros<float>({n, std::size_t(env.obs_dim())});
    ds.next_observations = ds.observations;
    ds.actions = xt::zeros<float>({n, std::size_t(env.act_dim())});
    ds.rewards = xt::zeros<float>({n});
    ds.terminals = xt::zeros<float>({n});
    Eigen::VectorXd obs = env.reset(rng);
    std::size_t clipped = 0;
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::VectorXf a = random_action(act_rng, env.act_dim()).cast<float>();
      const StepResult s = env.step(a.cast<double>());
      for (int j = 0; j < env.obs_dim(); ++j) {
        ds.observations(i, j) = static_cast<float>(obs[j]);
        ds.next_observations(i, j) = static_cast<float>(s.obs[j]);
      }
      for (int j = 0; j < env.act_dim(); ++j) ds.actions(i, j) = a[j];
      ds.rewards(i) = static_cast<float>(s.reward);
      ds.terminals(i) = s.terminal ? 1.0f : 0.0f;
      const int nv0 = env.model()->nq - env.spec().qpos_skip;
      bool c = false;
      for (int j = 0; j < env.model()->nv; ++j) c = c || std::abs(static_cast<float>(obs[j + nv0])) >= env.spec().vel_clip;
      clipped += c ? 1 : 0;
      obs = s.done() ? Eigen::VectorXd(env.reset(rng)) : Eigen::VectorXd(s.obs);
    }
    const ReplayReport rep = replay(env, ds, 2);
    // rows are independent: the result does not depend on the thread count
    const ReplayReport rep1 = replay(env, ds, 1);
    CHECK(rep1.state_err_median == rep.state_err_median);
    CHECK(rep1.state_err_max == rep.state_err_max);
    CHECK(rep1.reward_err_max == rep.reward_err_max);
    CHECK(rep.rows == n);
    CHECK(rep.skipped == clipped);
    CHECK(rep.used + rep.skipped == n);
    CHECK(rep.state_err_median < 2e-6);
    CHECK(rep.state_err_p90 < 1e-5);
    CHECK(rep.reward_err_median < 1e-5);
    CHECK(rep.terminal_mismatches == 0);
    CHECK(rep.contact_dims_max == 0.0);
    // the same data in the unshifted robot is far off
    const ReplayReport src = replay(GymEnv(r), ds, 1);
    CHECK(src.state_err_median > 1e3 * rep.state_err_median);
  }
}

}  // namespace env_test_gym_env
