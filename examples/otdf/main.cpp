// otdf: cross-domain offline RL with optimal-transport data filtering.
// Exit status: 0 success, 2 usage error (bad flag or value), 1 runtime error.
#include <cstdio>
#include <exception>
#include <vector>

#include "command_help.hpp"
#include "commands.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/version.hpp"
#ifdef OTDF_HAVE_MUJOCO
#include "otdf/env/mujoco_messages.hpp"
#endif

int main(int argc, char** argv) {
  // Idle OpenMP threads sleep instead of spinning (re-executes once with OMP_WAIT_POLICY=PASSIVE
  // unless OMP_WAIT_POLICY or GOMP_SPINCOUNT is set; see otdf/core/parallel.hpp, issue 13).
  otdf::prefer_passive_omp_wait(argv);
#ifdef OTDF_HAVE_MUJOCO
  otdf::env::route_mujoco_messages_to_stderr();  // MuJoCo warnings to stderr, errors exit 1 (env/mujoco_messages.hpp)
#endif
  CLI::App app{"otdf " + std::string(otdf::version_string) +
               ": cross-domain offline RL with optimal-transport data filtering (OTDF)"};
  app.set_version_flag("--version", std::string(otdf::version_string));
  app.require_subcommand(1);

  std::vector<otdf::cli::Command> commands;
  commands.push_back(otdf::cli::add_score_command(app));
#ifdef OTDF_HAVE_MUJOCO
  commands.push_back(otdf::cli::add_replay_command(app));
  commands.push_back(otdf::cli::add_collect_command(app));
  commands.push_back(otdf::cli::add_train_command(app));
  commands.push_back(otdf::cli::add_eval_command(app));
  commands.push_back(otdf::cli::add_demo_command(app));
  commands.push_back(otdf::cli::add_sweep_command(app));
  commands.push_back(otdf::cli::add_export_command(app));
#endif
  commands.push_back(otdf::cli::add_plot_command(app));

  if (const auto code = otdf::cli::help_or_suggest(app, argc, argv)) return *code;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    for (auto& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const std::exception& e) {
    return otdf::cli::report_error(e);
  }
  return 2;
}
