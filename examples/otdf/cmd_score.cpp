#include "commands.hpp"

namespace otdf::cli {
Command add_score_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("score", "Score source transitions by optimal-transport deviation to the target data");
  return {app, [] { return 1; }};
}
}  // namespace otdf::cli
