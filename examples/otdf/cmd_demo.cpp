// otdf demo: the README's main job. A complete small cross-domain experiment, run as the
// sequence of `otdf` commands a user would type (each printed before it runs):
//   1. source data: a small HalfCheetah `medium` dataset from a short SAC run (otdf collect)
//   2. target data: the real halfcheetah_kinematic_medium.hdf5 from the shared folder, or,
//      when there is none, a small dataset collected in the kinematic-shifted env
//   3. OT scores of the source data against the target data (otdf score)
//   4. IQL* and OTDF trained briefly, evaluated in the target and source envs (otdf train)
//   5. learning curves (otdf plot) and a table of normalized target scores read back from
//      the summary.json files just written.
// Writes only under --work; every step is cached (existing outputs are reused, training
// resumes), so re-running finishes an interrupted demo or just prints its table.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "training.hpp"

extern char** environ;

namespace otdf::cli {

namespace {

struct DemoArgs {
  std::string shared, work = "otdf-demo";
  long long steps = 4000, eval_every = 1000, eval_episodes = 5, vae_steps = 2000;
  long long sac_steps = 15000, source_size = 20000, target_size = 5000;
  long long seed = 0, threads = 0;
  std::string config;  // extra train config (e.g. smaller networks for a smoke test)
};

std::string quote(const std::string& s) {
  if (s.find_first_of(" \t'\"\\$") == std::string::npos) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs `otdf ARGS...` (this executable) and fails unless it exits 0.
void run_otdf(const std::vector<std::string>& args) {
  // /proc/self/exe (not the path it links to): the same program even if the file on disk
  // is replaced (rebuilt) while the demo runs.
  const std::string exe = "/proc/self/exe";
  std::string shown = "otdf";
  for (const auto& a : args) shown += " " + quote(a);
  std::fprintf(stderr, "\n$ %s\n", shown.c_str());
  std::vector<std::string> full{exe};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  // The children's stdout goes to stderr: the demo's stdout is its table alone.
  posix_spawn_file_actions_t io;
  posix_spawn_file_actions_init(&io);
  posix_spawn_file_actions_adddup2(&io, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &io, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&io);
  if (rc != 0) throw IoError("cannot start '" + exe + "'");
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) throw IoError("waitpid failed for: " + shown);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw Error("demo step failed (" + (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : std::string("killed")) +
                "): " + shown);
}

// --shared, else $OTDF_SHARED, else the shared/ folder beside the source tree.
std::optional<fs::path> find_target(const DemoArgs& a) {
  std::vector<fs::path> roots;
  if (!a.shared.empty()) roots.emplace_back(a.shared);
  else if (const char* env = std::getenv("OTDF_SHARED"); env && *env) roots.emplace_back(env);
  else roots.emplace_back(fs::path(OTDF_SOURCE_DIR) / ".." / "shared");
  for (const auto& r : roots) {
    const fs::path f = r / "data" / "otdf-target" / "halfcheetah_kinematic_medium.hdf5";
    if (fs::is_regular_file(f)) return fs::absolute(f).lexically_normal();
    std::fprintf(stderr, "otdf demo: no target data at %s\n", f.c_str());
  }
  return std::nullopt;
}

int run_demo(const DemoArgs& a) {
  const fs::path work = fs::absolute(a.work).lexically_normal();
  fs::create_directories(work / "data");
  fs::create_directories(work / "runs");
  const std::string threads = std::to_string(a.threads), seed = std::to_string(a.seed);
  const auto t0 = std::chrono::steady_clock::now();

  // 1. source data
  const fs::path source = work / "data" / "halfcheetah_medium_source.hdf5";
  if (!fs::exists(source))
    run_otdf({"collect", "--env", "halfcheetah", "--recipe", "medium", "--size", std::to_string(a.source_size),
              "--sac-steps", std::to_string(a.sac_steps), "--out", source.string(), "--work",
              (work / "sac-source").string(), "--seed", seed, "--threads", threads});
  // 2. target data
  fs::path target;
  std::string target_origin;
  if (const auto shared = find_target(a)) {
    target = *shared;
    target_origin = "real OTDF target data";
  } else {
    target = work / "data" / "halfcheetah_kinematic_medium_target.hdf5";
    target_origin = "collected by the demo in the kinematic-shifted env";
    if (!fs::exists(target))
      run_otdf({"collect", "--env", "halfcheetah", "--shift", "kinematic", "--recipe", "medium", "--size",
                std::to_string(a.target_size), "--sac-steps", std::to_string(a.sac_steps), "--out", target.string(),
                "--work", (work / "sac-target").string(), "--seed", seed, "--threads", threads});
  }
  // 3. scores
  const fs::path scores = work / "data" / "scores.hdf5";
  if (!fs::exists(scores))
    run_otdf({"score", "--source", source.string(), "--target", target.string(), "--out", scores.string(), "--threads",
              threads});
  // 4. training
  std::vector<fs::path> runs;
  for (const std::string algo : {"iql-star", "otdf"}) {
    const fs::path run = work / "runs" / (algo + "-seed" + seed);
    std::vector<std::string> args = {"train", "--source", source.string(), "--target", target.string(), "--env",
                                     "halfcheetah", "--shift", "kinematic", "--algo", algo, "--out", run.string(),
                                     "--steps", std::to_string(a.steps), "--eval-every", std::to_string(a.eval_every),
                                     "--eval-episodes", std::to_string(a.eval_episodes), "--vae-steps",
                                     std::to_string(a.vae_steps), "--seed", seed, "--threads", threads, "--resume"};
    if (algo == "otdf") args.insert(args.end(), {"--scores", scores.string()});
    if (!a.config.empty()) args.insert(args.end(), {"--config", fs::absolute(a.config).string()});
    run_otdf(args);
    runs.push_back(run);
  }
  // 5. curves and table
  std::vector<std::string> plot = {"plot"};
  for (const auto& r : runs) plot.push_back(r.string());
  plot.insert(plot.end(), {"--out", (work / "curves.svg").string(), "--table", (work / "table.md").string()});
  run_otdf(plot);

  std::printf("\notdf demo: HalfCheetah, kinematic shift; source %s; target %s (%s)\n", source.c_str(), target.c_str(),
              target_origin.c_str());
  std::printf("%-44s %-9s %5s %7s %22s %12s\n", "run directory", "algorithm", "seed", "steps",
              "final target score", "best score");
  for (const auto& r : runs) {
    const auto s = io::read_summary(r / run_files::summary);
    std::printf("%-44s %-9s %5llu %7lld %22.2f %12.2f\n", s.run_dir.c_str(), s.algo.c_str(),
                static_cast<unsigned long long>(s.seed), s.steps, s.final_target_score, s.best_target_score);
  }
  std::printf("(normalized with the OTDF HalfCheetah-kinematic references; curves: %s; %.0f s)\n",
              (work / "curves.svg").c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

}  // namespace

Command add_demo_command(CLI::App& parent) {
  auto a = std::make_shared<DemoArgs>();
  auto* app = parent.add_subcommand(
      "demo", "A complete small cross-domain experiment (source data, target data, scores, IQL* and OTDF, table)");
  app->add_option("--shared", a->shared, "Shared folder with data/otdf-target/ [$OTDF_SHARED, else ../shared]");
  app->add_option("--work", a->work, "Working directory; the demo writes only here")->capture_default_str();
  app->add_option("--steps", a->steps, "Gradient steps per run")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--eval-every", a->eval_every, "Evaluate every N steps")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--eval-episodes", a->eval_episodes, "Episodes per evaluation")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--vae-steps", a->vae_steps, "CVAE pre-training steps")->capture_default_str()->check(CLI::NonNegativeNumber);
  app->add_option("--sac-steps", a->sac_steps, "SAC steps for collecting data")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--source-size", a->source_size, "Source dataset rows")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--target-size", a->target_size, "Target dataset rows when the demo collects them")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--seed", a->seed, "Seed")->capture_default_str()->check(CLI::NonNegativeNumber);
  app->add_option("--threads", a->threads, "Threads (0 = all)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app->add_option("--config", a->config, "Extra YAML train config (e.g. smaller networks)")->check(CLI::ExistingFile);
  return {app, [a] { return run_demo(*a); }};
}

}  // namespace otdf::cli
