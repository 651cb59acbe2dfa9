// Pruning of a run's checkpoints (examples/otdf/run_checkpoints.hpp): the newest and the
// newest older one that loads are kept, so one damaged file never leaves a single good one.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../../examples/otdf/run_checkpoints.hpp"

namespace algo_test_run_checkpoints {

namespace fs = std::filesystem;
using otdf::cli::checkpoint_path;
using otdf::cli::list_checkpoints;
using otdf::cli::prune_checkpoints;

// A run directory whose checkpoints are at `good` steps (loadable) and `bad` steps (torn).
fs::path run_with(const std::string& name, const std::vector<long long>& good, const std::vector<long long>& bad) {
  const fs::path run = fs::temp_directory_path() / ("otdf_test_run_checkpoints_" + std::to_string(::getpid())) / name;
  fs::remove_all(run);
  fs::create_directories(run / otdf::cli::run_files::checkpoints);
  for (long long step : good) {
    otdf::nn::Checkpoint ck;
    ck.put_scalar("step", static_cast<std::int64_t>(step));
    ck.save(checkpoint_path(run, step));
  }
  for (long long step : bad) std::ofstream(checkpoint_path(run, step), std::ios::binary) << "OTDFCKPT torn";
  return run;
}

std::vector<long long> steps_of(const fs::path& run) {
  std::vector<long long> out;
  for (const auto& [step, path] : list_checkpoints(run)) out.push_back(step);
  return out;
}

TEST_CASE("pruning keeps the newest and the newest older checkpoint that loads") {
  CHECK(steps_of(run_with("plain", {100, 200, 300}, {})) == std::vector<long long>{300, 200, 100});
  const fs::path plain = run_with("plain", {100, 200, 300}, {});
  prune_checkpoints(plain);
  CHECK(steps_of(plain) == std::vector<long long>{300, 200});

  // a torn stop checkpoint between two good ones: the older good one stays, the torn one goes
  const fs::path torn = run_with("torn", {100, 200}, {150});
  prune_checkpoints(torn);
  CHECK(steps_of(torn) == std::vector<long long>{200, 100});

  // nothing older loads: the newest of them stays (there is nothing better to keep)
  const fs::path none = run_with("none", {300}, {150, 250});
  prune_checkpoints(none);
  CHECK(steps_of(none) == std::vector<long long>{300, 250});

  const fs::path one = run_with("one", {100}, {});
  prune_checkpoints(one);
  CHECK(steps_of(one) == std::vector<long long>{100});
  fs::remove_all(plain.parent_path());
}

}  // namespace algo_test_run_checkpoints
