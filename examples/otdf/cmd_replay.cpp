// otdf replay: one-step replay of a D4RL-format dataset in a (shifted) Gym robot.
// --json prints exactly one JSON object on stdout; messages go to stderr.
#include <cstdio>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/env/state_replay.hpp"

namespace otdf::cli {
namespace {

struct ReplayArgs {
  std::string env, shift = "none", data, inertia = "legacy";
  bool json = false, quiet = false;
  int threads = 0;
};

int run_replay(const ReplayArgs& a) {
  using namespace otdf::env;
  const Robot robot = robot_from_name(a.env);  // InvalidArgument -> exit 2
  const Shift shift = named_shift(robot, a.shift);
  if (a.inertia != "legacy" && a.inertia != "exact")
    throw InvalidArgument("unknown inertia '" + a.inertia + "' (expected legacy or exact)");
  const Inertia inertia = a.inertia == "legacy" ? Inertia::legacy : Inertia::exact;

  const data::TransitionDataset ds = data::load_d4rl(a.data);
  const GymEnv env(robot, EnvOptions{{shift}, inertia, 1000});
  const ReplayReport r = replay(env, ds, a.threads, "'" + a.data + "'");

  if (a.json) {
    std::printf(
        "{\"env\": \"%s\", \"shift\": \"%s\", \"inertia\": \"%s\", \"rows\": %zu, \"used\": %zu, \"skipped\": %zu, "
        "\"reward_rows\": %zu, \"reward_skipped\": %zu, \"state_err_median\": %.9g, \"state_err_p90\": %.9g, "
        "\"state_err_max\": %.9g, \"reward_err_median\": %.9g, \"reward_err_p90\": %.9g, \"reward_err_max\": %.9g, "
        "\"contact_dims_max\": %.9g, \"terminal_mismatches\": %zu, \"mujoco_warnings\": %s}\n",
        robot_name(robot), a.shift.c_str(), a.inertia.c_str(), r.rows, r.used, r.skipped, r.reward_rows,
        r.reward_skipped, r.state_err_median, r.state_err_p90, r.state_err_max, r.reward_err_median,
        r.reward_err_p90, r.reward_err_max, r.contact_dims_max, r.terminal_mismatches, r.mujoco_warnings.json().c_str());
  } else {
    std::printf("replay of %s in %s (shift %s, %s inertia)\n", a.data.c_str(), robot_name(robot), a.shift.c_str(),
                a.inertia.c_str());
    std::printf("  rows %zu, used %zu, skipped %zu (velocity at the observation clip)\n", r.rows, r.used, r.skipped);
    std::printf("  state error (max-abs per row): median %.3g  p90 %.3g  max %.3g\n", r.state_err_median,
                r.state_err_p90, r.state_err_max);
    std::printf("  reward error over %zu rows (%zu without a usable predecessor): median %.3g  p90 %.3g  max %.3g\n",
                r.reward_rows, r.reward_skipped, r.reward_err_median, r.reward_err_p90, r.reward_err_max);
    std::printf("  terminal mismatches %zu\n", r.terminal_mismatches);
  }
  // The individual warnings went to stderr as MuJoCo raised them (first of each kind per env copy).
  if (r.mujoco_warnings.total() > 0 && !a.quiet) std::fprintf(stderr, "otdf replay: %s\n", r.mujoco_warnings.summary().c_str());
  return 0;
}

}  // namespace

Command add_replay_command(CLI::App& parent) {
  auto args = std::make_shared<ReplayArgs>();
  auto* app = parent.add_subcommand(
      "replay", "One-step replay of a dataset in a simulator: which dynamics did the data come from?");
  app->add_option("--env", args->env, "Robot")->required()->check(CLI::IsMember(enum_choices<env::Robot>()));
  app->add_option("--shift", args->shift, "Target domain")->check(CLI::IsMember(choices(env::shift_names)))->capture_default_str();
  app->add_option("--data", args->data, "D4RL-format HDF5 file")->required()->check(CLI::ExistingFile);
  app->add_option("--inertia", args->inertia, "Capsule inertia rule: legacy (pre-2.1.2, the data's) or exact")
      ->check(CLI::IsMember({"legacy", "exact"}))
      ->capture_default_str();
  app->add_option("--threads", args->threads, "Threads (0 = all)")->check(thread_count())->capture_default_str();
  app->add_flag("--json", args->json, "Print one JSON object on stdout");
  app->add_flag("--quiet", args->quiet, "No summary of MuJoCo warnings on stderr (the warnings themselves still go there)");
  return {app, [args] { return run_replay(*args); }};
}

}  // namespace otdf::cli
