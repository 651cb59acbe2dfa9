// otdf demo (placeholder while it is written)
#include <memory>

#include "commands.hpp"

namespace otdf::cli {
Command add_demo_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("demo", "Small complete cross-domain experiment");
  return {app, [] { return 0; }};
}
}  // namespace otdf::cli
