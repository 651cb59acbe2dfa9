#pragma once
// The `otdf` program: one file per subcommand, each adding itself to the CLI11 app and
// returning the function that runs it once the command line is parsed.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <functional>

#include "otdf/core/error.hpp"

namespace otdf::cli {

using Runner = std::function<int()>;

struct Command {
  CLI::App* app;
  Runner run;
};

// "otdf: error: ..." on stderr; the exit status: 2 for bad usage (InvalidArgument), else 1.
inline int report_error(const std::exception& e) {
  std::fprintf(stderr, "otdf: error: %s\n", e.what());
  return dynamic_cast<const InvalidArgument*>(&e) ? 2 : 1;
}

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
