// Dataset recipes in code: medium selection, the SAC schedule, episode bookkeeping of the
// logger, determinism of collect() and the replay-buffer prefix of medium-replay.
#include <doctest/doctest.h>

#include <filesystem>
#include <unistd.h>

#include "otdf/collect/d4rl_recipes.hpp"

namespace env_test_collect {

using namespace otdf;

TEST_CASE("medium selection: closest to the level up to the first point reaching it, earliest on ties") {
  std::vector<collect::EvalPoint> e(5);
  const double norm[] = {2.0, 30.0, 39.0, 42.0, 60.0};
  for (int i = 0; i < 5; ++i) {
    e[static_cast<std::size_t>(i)].step = 1000 * i;
    e[static_cast<std::size_t>(i)].eval_normalized = norm[i];
  }
  CHECK(collect::select_medium(e, 40.5).step == 2000);  // |39 - 40.5| = |42 - 40.5|: earliest
  CHECK(collect::select_medium(e, 45.0).step == 3000);
  CHECK(collect::select_medium(e, 100.0).step == 4000);
  CHECK_THROWS_AS(collect::select_medium({}, 40.0), InvalidArgument);
  // Training "stopped" at the first point reaching the level: later points do not count.
  e[1].eval_normalized = 46.0;
  e[2].eval_normalized = 40.5;
  CHECK(collect::select_medium(e, 40.5).step == 1000);
  // medium-replay of N rows: only points at or after step N count (the buffer must hold N).
  CHECK(collect::select_medium(e, 40.5, 1500).step == 2000);  // 40.5 at 2000 reaches the level
  CHECK(collect::select_medium(e, 50.0, 2500).step == 3000);  // 42 (off by 8) beats 60 (off by 10)
  CHECK(collect::select_medium(e, 40.5, 4000).step == 4000);
  CHECK_THROWS_AS(collect::select_medium(e, 40.5, 4001), InvalidArgument);
  CHECK(collect::medium_level(env::Robot::halfcheetah) >= 40.0);
  CHECK(collect::medium_level(env::Robot::halfcheetah) <= 45.0);
}

TEST_CASE("SAC schedule: 5000 random steps, updates from 1000, checkpoints every 5000 on long runs") {
  const auto c = collect::sac_schedule(300000, 256);
  CHECK(c.random_steps == 5000);
  CHECK(c.update_after == 1000);
  CHECK(c.eval_every == 5000);
  CHECK(c.sac.batch == 256);
  CHECK(c.sac.hidden.width == 256);
  CHECK(c.sac.lr == doctest::Approx(3e-4));
  CHECK(c.sac.gamma == doctest::Approx(0.99));
  CHECK(c.sac.tau == doctest::Approx(0.005));
  const auto s = collect::sac_schedule(3000, 32);
  CHECK(s.random_steps == 1500);
  CHECK(s.eval_every == 1000);
  CHECK_THROWS_AS(collect::sac_schedule(0, 256), InvalidArgument);
  CHECK(parse_enum<collect::Recipe>("medium-replay") == collect::Recipe::medium_replay);
  CHECK_THROWS_AS(parse_enum<collect::Recipe>("medium_replay"), InvalidArgument);
  CHECK(std::string(to_string(collect::Recipe::medium_expert)) == "medium-expert");
  CHECK_THROWS_WITH(parse_enum<collect::Recipe>("best"), doctest::Contains("unknown recipe 'best' (expected random, medium, medium-replay, expert or medium-expert)"));
}

TEST_CASE("logger: a cut episode ends in a timeout, time-limit episodes are 1000 steps") {
  const env::GymEnv e = env::make_env("halfcheetah");
  collect::DatasetBuilder b(e.obs_dim(), e.act_dim(), e.model()->nq, e.model()->nv);
  Rng rng(4);
  collect::log_episodes(e, collect::uniform_policy(e), 1500, rng, b, "test", false);
  const data::TransitionDataset d = b.build();
  REQUIRE(d.size() == 1500);
  CHECK(b.complete_rows() == 1000);
  CHECK(b.episode_returns.size() == 1);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const bool expect_timeout = i == 999 || i == 1499;
    CHECK((*d.timeouts)(i) == (expect_timeout ? 1.0f : 0.0f));
    CHECK(d.terminals(i) == 0.0f);
  }
  // infos/qpos is the state before the step: qpos[1:] is the start of the observation.
  const auto& qpos = d.extras.at("infos/qpos");
  const std::size_t nq = static_cast<std::size_t>(e.model()->nq);
  for (std::size_t i : {std::size_t{0}, std::size_t{700}, std::size_t{1499}})
    for (std::size_t k = 1; k < nq; ++k)
      CHECK(qpos.numbers[i * nq + k] == doctest::Approx(d.observations(i, k - 1)).epsilon(1e-6));
}

TEST_CASE("collect: deterministic, seed-dependent, medium-replay is the run's buffer prefix") {
  const auto work = std::filesystem::temp_directory_path() / ("otdf_test_collect_" + std::to_string(::getpid()));
  std::filesystem::remove_all(work);
  collect::CollectConfig c;
  c.robot = env::Robot::hopper;
  c.recipe = collect::Recipe::medium;
  c.size = 700;
  c.sac_steps = 2000;
  c.hidden = 16;
  c.threads = 1;
  c.seed = 2;
  c.work = work;
  c.progress = false;
  const auto a = collect::collect_dataset(c);
  const auto b = collect::collect_dataset(c);  // reuses the finished run
  CHECK(a.observations == b.observations);
  CHECK(a.actions == b.actions);
  CHECK(a.extras.at("infos/action_log_probs").numbers == b.extras.at("infos/action_log_probs").numbers);

  c.recipe = collect::Recipe::medium_replay;
  const auto r = collect::collect_dataset(c);
  collect::SacRun<env::GymEnv> run(env::make_env("hopper"), collect::sac_run_config(c));
  run.run();  // loads the stored run
  const auto& buf = run.replay();
  const std::size_t od = 11;
  for (std::size_t i = 0; i < r.size(); ++i)
    for (std::size_t k = 0; k < od; ++k) REQUIRE(r.observations(i, k) == buf.observations()[i * od + k]);

  auto other = c;
  other.recipe = collect::Recipe::medium;
  other.seed = 3;
  const auto o = collect::collect_dataset(other);
  CHECK(o.observations != a.observations);
  CHECK(std::filesystem::exists(work / collect::run_name(c) / "curve.svg"));
  std::filesystem::remove_all(work);
}

}  // namespace env_test_collect
