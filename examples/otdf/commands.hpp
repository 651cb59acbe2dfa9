#pragma once
// The `otdf` program: one file per subcommand, each adding itself to the CLI11 app and
// returning the function that runs it once the command line is parsed.
#include <CLI/CLI.hpp>
#include <functional>

namespace otdf::cli {

using Runner = std::function<int()>;

struct Command {
  CLI::App* app;
  Runner run;
};

Command add_score_command(CLI::App& parent);
#ifdef OTDF_HAVE_MUJOCO
Command add_replay_command(CLI::App& parent);
Command add_collect_command(CLI::App& parent);
Command add_train_command(CLI::App& parent);
Command add_eval_command(CLI::App& parent);
Command add_demo_command(CLI::App& parent);
Command add_sweep_command(CLI::App& parent);
Command add_export_command(CLI::App& parent);
#endif
Command add_plot_command(CLI::App& parent);

}  // namespace otdf::cli
