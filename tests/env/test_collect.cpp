// Dataset recipes in code: medium selection, the SAC schedule, episode bookkeeping of the
// logger, determinism of collect() and medium-replay's episodes of the replay buffer.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <utility>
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

TEST_CASE("medium-replay rows: whole episodes of the buffer up to the medium step, drawn uniformly, in order") {
  // A buffer of 6 episodes (lengths 3, 5, 2, 4, 6, 1 over rows 0..20), the last still running
  // at row 21; reward = row, obs[0] = row.
  rl::OnlineBuffer buf({1, 1, 0, 0});
  const std::size_t lengths[] = {3, 5, 2, 4, 6, 1};
  float row = 0;
  for (std::size_t e = 0; e < 6; ++e)
    for (std::size_t k = 0; k < lengths[e]; ++k, ++row) {
      const float a = 0, next = row + 1;
      buf.add(&row, &a, row, &next, e == 1 && k + 1 == lengths[e], e != 1 && e != 5 && k + 1 == lengths[e], 0.f);
    }
  const auto eps = collect::replay_episodes(buf, 21);
  REQUIRE(eps.size() == 6);
  CHECK(eps[3] == std::pair<std::size_t, std::size_t>{10, 14});
  CHECK(eps[5] == std::pair<std::size_t, std::size_t>{20, 21});  // running at the end
  CHECK(collect::replay_episodes(buf, 12).back() == std::pair<std::size_t, std::size_t>{10, 12});

  int first_episode_drawn = 0, last_rows_drawn = 0;
  for (std::uint64_t seed = 0; seed < 400; ++seed) {
    collect::DatasetBuilder out(1, 1, 0, 0);
    collect::add_replay_episodes(out, buf, 21, 7, Rng(seed));
    REQUIRE(out.size() == 7);
    const auto d = out.build();
    // rows are buffer rows in increasing order; each run of consecutive rows is an episode
    // (or the cut one), and every episode end carries a terminal or timeout flag
    std::size_t cuts = 0;
    for (std::size_t i = 0; i < 7; ++i) {
      const auto b = static_cast<std::size_t>(d.rewards(i));
      if (i > 0) CHECK(d.rewards(i) > d.rewards(i - 1));
      const bool ends = d.terminals(i) != 0 || (*d.timeouts)(i) != 0;
      const bool next_is_next_row = i + 1 < 7 && d.rewards(i + 1) == d.rewards(i) + 1;
      const bool buffer_end = std::any_of(eps.begin(), eps.end(), [&](const auto& e) { return e.second == b + 1; });
      if (i + 1 < 7 && !buffer_end && !out.cut_at(i)) CHECK(next_is_next_row);  // episodes are whole, but the cut one
      if (out.cut_at(i)) ++cuts;
      CHECK(ends == (buffer_end || out.cut_at(i) || i == 6));
      if (b == 20) CHECK(out.cut_at(i));  // the running episode ends with a (cut) timeout
    }
    CHECK(cuts <= 2);
    first_episode_drawn += d.rewards(0) == 0.0f;
    last_rows_drawn += d.rewards(6) >= 14.0f;
  }
  // uniform draws: episode 0 is in about half the files, the late episodes too (a prefix of
  // the buffer would give 400 and 0)
  CHECK(first_episode_drawn > 100);
  CHECK(first_episode_drawn < 300);
  CHECK(last_rows_drawn > 100);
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

TEST_CASE("logger: a termination on the time limit's step is a timeout, as D4RL's collect_data.py labels it") {
  // A Hopper under uniform actions falls within a few dozen steps: find the step T of the
  // first termination, then log the same episode (same seed) with a time limit of exactly T.
  const env::GymEnv free_run(env::Robot::hopper, env::EnvOptions{{}, env::Inertia::legacy, 1000});
  collect::DatasetBuilder a(free_run.obs_dim(), free_run.act_dim(), free_run.model()->nq, free_run.model()->nv);
  Rng rng_a(11);
  collect::log_episodes(free_run, collect::uniform_policy(free_run), 200, rng_a, a, "test", false);
  const data::TransitionDataset da = a.build();
  std::size_t t = 0;
  while (t < da.size() && da.terminals(t) == 0.0f) ++t;
  REQUIRE(t < da.size());
  REQUIRE((*da.timeouts)(t) == 0.0f);  // a termination before the limit: terminal, not timeout
  const int limit = static_cast<int>(t) + 1;
  const env::GymEnv limited(env::Robot::hopper, env::EnvOptions{{}, env::Inertia::legacy, limit});
  collect::DatasetBuilder b(limited.obs_dim(), limited.act_dim(), limited.model()->nq, limited.model()->nv);
  Rng rng_b(11);
  collect::log_episodes(limited, collect::uniform_policy(limited), t + 1, rng_b, b, "test", false);
  const data::TransitionDataset db = b.build();
  REQUIRE(db.size() == t + 1);
  for (std::size_t i = 0; i <= t; ++i) {
    CHECK(db.rewards(i) == da.rewards(i));  // the same episode
    CHECK(db.terminals(i) == 0.0f);
    CHECK((*db.timeouts)(i) == (i == t ? 1.0f : 0.0f));
  }
}

TEST_CASE("collect: deterministic, seed-dependent, medium-replay holds episodes of the run's buffer") {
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
  CHECK(collect::collect_dataset(c).observations == r.observations);
  collect::SacRun<env::GymEnv> run(env::make_env("hopper"), collect::sac_run_config(c));
  run.run();  // loads the stored run
  const auto& buf = run.replay();
  const std::size_t od = 11;
  const auto medium_step = static_cast<std::size_t>(r.root_attributes.at("policy_step").numbers.at(0));
  // every row is a buffer row before the medium step, in buffer order
  std::size_t at = 0;
  for (std::size_t i = 0; i < r.size(); ++i, ++at) {
    auto same = [&](std::size_t b) {
      for (std::size_t k = 0; k < od; ++k)
        if (r.observations(i, k) != buf.observations()[b * od + k]) return false;
      return true;
    };
    while (at < medium_step && !same(at)) ++at;
    REQUIRE(at < medium_step);
  }

  auto other = c;
  other.recipe = collect::Recipe::medium;
  other.seed = 3;
  const auto o = collect::collect_dataset(other);
  CHECK(o.observations != a.observations);
  CHECK(std::filesystem::exists(work / collect::run_name(c) / "curve.svg"));
  std::filesystem::remove_all(work);
}

}  // namespace env_test_collect
