// Online SAC on a tiny continuous task: it learns the optimal policy, runs are deterministic,
// and an interrupted-and-resumed run equals an uninterrupted one bit for bit.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>

#include "otdf/collect/sac_run.hpp"
#include "otdf/env/environment.hpp"
#include "otdf/env/rollout.hpp"

namespace env_test_sac {

using namespace otdf;

namespace {

// A point on a line that should move to x = 0.5: x' = clip(x + 0.1 a, -2, 2),
// reward -|x' - 0.5|, time limit 20 steps, start x ~ U(-1, 1). The optimal policy moves at
// full speed towards the goal, then stays.
struct PointEnv {
  static constexpr double goal = 0.5;
  struct Step {
    Eigen::VectorXd obs;
    double reward;
    bool terminal, timeout;
  };
  double x = 0;
  int t = 0;

  [[nodiscard]] int obs_dim() const { return 1; }
  [[nodiscard]] int act_dim() const { return 1; }
  [[nodiscard]] Eigen::VectorXd action_low() const { return Eigen::VectorXd::Constant(1, -1.0); }
  [[nodiscard]] Eigen::VectorXd action_high() const { return Eigen::VectorXd::Constant(1, 1.0); }
  Eigen::VectorXd reset(Rng& rng) {
    x = rng.uniform(-1.0, 1.0);
    t = 0;
    return Eigen::VectorXd::Constant(1, x);
  }
  Step step(const Eigen::VectorXd& a) {
    x = std::clamp(x + 0.1 * std::clamp(a[0], -1.0, 1.0), -2.0, 2.0);
    ++t;
    return {Eigen::VectorXd::Constant(1, x), -std::abs(x - goal), false, t >= 20};
  }
};
static_assert(env::Environment<PointEnv>);
static_assert(!env::RestorableEnvironment<PointEnv>);  // no restore: collect only, no replay

collect::SacRunConfig small_config(long long steps) {
  collect::SacRunConfig c;
  c.sac.hidden = {64, 2};
  c.sac.batch = 64;
  c.sac.lr = 1e-3;
  c.total_steps = steps;
  c.random_steps = 500;
  c.update_after = 200;
  c.eval_every = 500;
  c.eval_episodes = 4;
  c.seed = 7;
  c.progress = false;
  return c;
}

double policy_action(rl::Sac<float>& agent, double x) {
  return static_cast<double>(agent.act(Eigen::VectorXd::Constant(1, x), nullptr)(0, 0));
}

// Return of the optimal policy from x0 (moves 0.1 per step until within reach, then sits).
double optimal_return(double x0) {
  PointEnv e;
  e.x = x0;
  double ret = 0;
  for (int t = 0; t < 20; ++t) {
    const double a = std::clamp((PointEnv::goal - e.x) / 0.1, -1.0, 1.0);
    ret += e.step(Eigen::VectorXd::Constant(1, a)).reward;
  }
  return ret;
}

template <class M>
bool same(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && a == b;
}

}  // namespace

TEST_CASE("the one environment concept serves evaluation too: a non-MuJoCo task through evaluate_episodes") {
  // The optimal batch policy; every episode's return must equal the analytic optimum from its
  // start, which evaluate_episodes draws with rng.fork(i) exactly as PointEnv::reset does.
  auto policy = [](const otdf::RowMatrix<double>& obs) {
    otdf::RowMatrix<double> a(obs.rows(), 1);
    for (Eigen::Index i = 0; i < obs.rows(); ++i) a(i, 0) = std::clamp((PointEnv::goal - obs(i, 0)) / 0.1, -1.0, 1.0);
    return a;
  };
  const Rng rng(11);
  const auto res = env::evaluate_episodes(PointEnv{}, policy, 6, rng, 2);
  REQUIRE(res.returns.size() == 6);
  for (std::size_t i = 0; i < 6; ++i) {
    Rng r = rng.fork(i);
    PointEnv probe;
    probe.reset(r);
    CHECK(res.returns[i] == doctest::Approx(optimal_return(probe.x)).epsilon(1e-12));
    CHECK(res.lengths[i] == 20);  // time limit
  }
}

TEST_CASE("many episodes run in blocks: at most kEpisodesPerBlock environments at once, every episode as alone") {
  // A policy that records its batch sizes; episode i must still reset with rng.fork(i).
  std::vector<Eigen::Index> batches;
  auto policy = [&](const otdf::RowMatrix<double>& obs) {
    batches.push_back(obs.rows());
    otdf::RowMatrix<double> a(obs.rows(), 1);
    for (Eigen::Index i = 0; i < obs.rows(); ++i) a(i, 0) = std::clamp((PointEnv::goal - obs(i, 0)) / 0.1, -1.0, 1.0);
    return a;
  };
  const int episodes = 2 * env::kEpisodesPerBlock + 7;
  const Rng rng(5);
  const auto res = env::evaluate_episodes(PointEnv{}, policy, episodes, rng, 2);
  REQUIRE(res.returns.size() == static_cast<std::size_t>(episodes));
  CHECK(*std::max_element(batches.begin(), batches.end()) == env::kEpisodesPerBlock);
  CHECK(batches.back() == 7);  // the last block
  CHECK(batches.size() == 3 * 20);  // 20 steps per block
  double mean = 0;
  for (int i = 0; i < episodes; ++i) {
    Rng r = rng.fork(static_cast<std::uint64_t>(i));
    PointEnv probe;
    probe.reset(r);
    CHECK(res.returns[static_cast<std::size_t>(i)] == doctest::Approx(optimal_return(probe.x)).epsilon(1e-12));
    mean += res.returns[static_cast<std::size_t>(i)] / episodes;
  }
  CHECK(res.mean_return == doctest::Approx(mean).epsilon(1e-12));
}

TEST_CASE("SAC learns the optimal policy of a 1-D point task") {
  collect::SacRun<PointEnv> run(PointEnv{}, small_config(6000));
  CHECK(run.run());
  auto& agent = run.agent();
  // Far from the goal: full speed towards it, in both directions.
  CHECK(policy_action(agent, -0.8) > 0.8);
  CHECK(policy_action(agent, -0.2) > 0.8);
  CHECK(policy_action(agent, 1.0) < -0.8);
  // Evaluation return within 10% of the optimum, averaged over the evaluation starts.
  Rng r = Rng(7).fork(99);
  double opt = 0;
  for (int i = 0; i < 4; ++i) {
    Rng ri = r.fork(static_cast<std::uint64_t>(i));
    opt += optimal_return(ri.uniform(-1.0, 1.0));
  }
  opt /= 4;
  const double got = run.evaluate(r);
  MESSAGE("eval return " << got << ", optimum " << opt << ", alpha " << agent.alpha());
  CHECK(got >= 1.1 * opt);  // returns are negative
  // A random policy is far worse (the test can fail).
  CHECK(run.evals().front().eval_return < 1.5 * opt);
  // The temperature was tuned down from 1 towards the target entropy.
  CHECK(agent.alpha() < 0.5);
  CHECK(run.replay().size() == static_cast<std::size_t>(run.steps()));
  CHECK(run.steps() == 6000);  // episodes of 20 steps end on multiples of 20
}

TEST_CASE("SAC update: critics fit the reward with gamma = 0; Polyak target tracks slowly") {
  Rng rng(3);
  rl::SacConfig cfg;
  cfg.hidden = {32, 2};
  cfg.gamma = 0.0;
  cfg.lr = 3e-3;
  rl::Sac<double> agent(2, 1, 1.0, rng, cfg);
  rl::TransitionBatch<double> b;
  b.obs = otdf::RowMatrix<double>::Random(32, 2);
  b.next_obs = otdf::RowMatrix<double>::Random(32, 2);
  b.act = otdf::RowMatrix<double>::Random(32, 1);
  b.reward = (b.obs.col(0) + 0.5 * b.act.col(0)).eval();
  b.terminal = otdf::Vector<double>::Zero(32);
  const otdf::RowMatrix<double> targ0 = agent.target_critic().q1.forward(b.obs, b.act);
  rl::SacStats st;
  for (int i = 0; i < 1500; ++i) st = agent.update(b, rng);
  const otdf::RowMatrix<double> q1 = agent.critic().q1.forward(b.obs, b.act);
  const otdf::RowMatrix<double> q2 = agent.critic().q2.forward(b.obs, b.act);
  CHECK((q1.col(0) - b.reward).cwiseAbs().maxCoeff() < 0.05);
  CHECK((q2.col(0) - b.reward).cwiseAbs().maxCoeff() < 0.05);
  CHECK(st.q_loss < 1e-3);
  // After n updates the target is sum_k tau (1 - tau)^(n-k) Q_k + (1 - tau)^n Q_0: still
  // partly the initial network, but already closer to the fitted one than at the start.
  const otdf::RowMatrix<double> targ = agent.target_critic().q1.forward(b.obs, b.act);
  CHECK((targ - q1).norm() < (targ0 - q1).norm());
  CHECK((targ - q1).norm() > 1e-3);
}

TEST_CASE("SAC runs are deterministic and resume after an interruption bit for bit") {
  const auto dir = std::filesystem::temp_directory_path() / ("otdf_test_sac_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto cfg = small_config(1500);
  cfg.eval_every = 300;

  collect::SacRun<PointEnv> full(PointEnv{}, cfg);
  CHECK(full.run());

  auto interrupted_cfg = cfg;
  interrupted_cfg.dir = dir / "b";
  interrupted_cfg.after_checkpoint = [](long long step) { return step < 900; };
  {
    collect::SacRun<PointEnv> first(PointEnv{}, interrupted_cfg);
    CHECK_FALSE(first.run());
    CHECK(first.steps() == 900);
  }
  interrupted_cfg.after_checkpoint = nullptr;
  collect::SacRun<PointEnv> resumed(PointEnv{}, interrupted_cfg);
  CHECK(resumed.run());
  CHECK(resumed.steps() == full.steps());

  auto pa = full.agent().policy().parameters(), pb = resumed.agent().policy().parameters();
  REQUIRE(pa.size() == pb.size());
  bool equal = true;
  for (std::size_t i = 0; i < pa.size(); ++i) equal = equal && (pa[i].values() == pb[i].values()).all();
  CHECK(equal);
  auto qa = full.agent().target_critic().parameters(), qb = resumed.agent().target_critic().parameters();
  for (std::size_t i = 0; i < qa.size(); ++i) equal = equal && (qa[i].values() == qb[i].values()).all();
  CHECK(equal);
  CHECK(full.agent().alpha() == resumed.agent().alpha());
  CHECK(full.replay().observations() == resumed.replay().observations());
  CHECK(full.replay().actions() == resumed.replay().actions());
  CHECK(full.replay().log_probs() == resumed.replay().log_probs());
  CHECK(full.replay().timeouts() == resumed.replay().timeouts());
  REQUIRE(full.evals().size() == resumed.evals().size());
  for (std::size_t i = 0; i < full.evals().size(); ++i) {
    CHECK(full.evals()[i].step == resumed.evals()[i].step);
    CHECK(full.evals()[i].eval_return == resumed.evals()[i].eval_return);
  }
  // The stored policies carry their evaluation return.
  Rng init(0);
  nn::TanhGaussianPolicy<float> pi(1, 1, 1.0f, init, cfg.sac.hidden);
  const auto p = collect::load_policy(resumed.policy_path(600), pi);
  CHECK(p.step == 600);
  CHECK(p.eval_return == full.evals()[2].eval_return);

  // A different seed gives a different run (the comparison above can fail).
  auto other = cfg;
  other.seed = 8;
  other.total_steps = 300;
  collect::SacRun<PointEnv> o(PointEnv{}, other);
  o.run();
  CHECK(o.replay().observations() != std::vector<float>(full.replay().observations().begin(),
                                                         full.replay().observations().begin() + 300));
  // A run directory refuses other settings.
  auto clash = interrupted_cfg;
  clash.seed = 9;
  collect::SacRun<PointEnv> c(PointEnv{}, clash);
  CHECK_THROWS_AS(c.run(), InvalidArgument);
  std::filesystem::remove_all(dir);
}

}  // namespace env_test_sac
