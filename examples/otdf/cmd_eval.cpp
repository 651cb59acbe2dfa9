// otdf eval: loads a run's final checkpoint and evaluates the deterministic policy in the
// target and the source environment (normalized with the OTDF and D4RL references).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/io/json.hpp"
#include "run_policy.hpp"

namespace otdf::cli {

namespace {

struct EvalArgs {
  std::string run;
  std::optional<long long> episodes, threads;
  bool json = false, quiet = false;
};

int run_eval(const EvalArgs& a) {
  RunCheckpoint r = open_run(a.run, "--run");
  const fs::path& run = r.run;
  io::TrainConfig& c = r.config;
  if (a.threads) c.threads = *a.threads;
  const long long episodes = a.episodes.value_or(c.eval_episodes);
  if (episodes < 1) throw InvalidArgument("--episodes must be >= 1, got " + std::to_string(episodes));
  const ThreadScope threads(static_cast<int>(c.threads));
  const RunData d = load_existing_run_data(r.run, c, "otdf eval");
  const auto policy = load_run_policy(r, d, "otdf eval");  // the newest checkpoint that loads
  const long long step = r.step;
  const Evaluation e = evaluate_policy([&](const RowMatrix<double>& obs) { return policy->act(obs); }, c, episodes,
                                       !a.quiet);
  if (a.json) {
    io::json j;
    j["run_dir"] = run.string();
    j["algo"] = c.algo;
    j["seed"] = c.seed;
    j["step"] = step;
    j["episodes"] = episodes;
    j["target_return"] = e.target.mean_return;
    j["target_return_std"] = e.target.std_return;
    j["target_score"] = e.target.score;
    j["source_return"] = e.source.mean_return;
    j["source_return_std"] = e.source.std_return;
    j["source_score"] = e.source.score;
    env::MujocoWarnings all = e.target.mujoco_warnings;
    all += e.source.mujoco_warnings;
    j["mujoco_warnings"] = io::json::parse(all.json());
    j["mujoco_warnings"]["target"] = e.target.mujoco_warnings.total();
    j["mujoco_warnings"]["source"] = e.source.mujoco_warnings.total();
    std::printf("%s\n", io::json_text(j).c_str());
  } else {
    std::printf("run %s (%s, seed %llu, step %lld, %lld episodes)\n", run.c_str(), c.algo.c_str(),
                static_cast<unsigned long long>(c.seed), step, episodes);
    std::printf("target (%s %s): normalized score %.2f  return %.1f +- %.1f\n", c.robot.c_str(), c.shift.c_str(),
                e.target.score, e.target.mean_return, e.target.std_return);
    std::printf("source (%s):  normalized score %.2f  return %.1f +- %.1f\n", c.robot.c_str(), e.source.score,
                e.source.mean_return, e.source.std_return);
  }
  for (const auto* domain : {&e.target, &e.source})
    if (domain->mujoco_warnings.total() > 0)
      std::fprintf(stderr, "otdf eval: %s domain: %s\n", domain == &e.target ? "target" : "source",
                   domain->mujoco_warnings.summary().c_str());
  return 0;
}

}  // namespace

Command add_eval_command(CLI::App& parent) {
  auto a = std::make_shared<EvalArgs>();
  auto* app = parent.add_subcommand("eval", "Evaluate a run's final checkpoint in the target and source environments");
  app->add_option("--run", a->run, "Run directory written by `otdf train`")->required();
  app->add_option("--episodes", a->episodes, "Episodes per domain")
      ->check(integer_in(1LL, 100000LL))
      ->default_str("the run's eval_episodes");
  app->add_option("--threads", a->threads, "Threads (0 = all)")->check(thread_count())->default_str("the run's");
  app->add_flag("--json", a->json, "Print the result as one JSON document on stdout (progress and warnings on stderr)");
  app->add_flag("--quiet", a->quiet, "No progress output");
  return {app, [a] { return run_eval(*a); }};
}

}  // namespace otdf::cli
