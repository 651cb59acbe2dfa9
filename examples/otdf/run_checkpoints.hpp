#pragma once
// The checkpoint files of a run directory (RUN_DIR/checkpoints/step-<12 digits>.ckpt): their
// names, the list of them and their pruning. Without agent types or MuJoCo, so that tests and
// `otdf sweep` can use it.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "run_files.hpp"

namespace otdf::cli {

namespace fs = std::filesystem;

inline fs::path checkpoint_path(const fs::path& run, long long step) {
  char name[40];
  std::snprintf(name, sizeof name, "step-%012lld.ckpt", step);
  return run / run_files::checkpoints / name;
}

// Checkpoints of a run, highest step first.
inline std::vector<std::pair<long long, fs::path>> list_checkpoints(const fs::path& run) {
  std::vector<std::pair<long long, fs::path>> out;
  const fs::path dir = run / run_files::checkpoints;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    long long step = -1;
    if (n.size() == 22 && n.rfind("step-", 0) == 0 && n.ends_with(".ckpt") &&
        std::sscanf(n.c_str(), "step-%12lld.ckpt", &step) == 1)
      out.emplace_back(step, e.path());
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  return out;
}

// Keeps the newest checkpoint (just written) and the newest older one that loads, so that a
// damaged one (a torn copy, a bad block) never leaves the run with a single good checkpoint;
// if none of the older ones loads, the newest of them stays (as before: nothing better).
inline void prune_checkpoints(const fs::path& run) {
  const auto cks = list_checkpoints(run);  // newest first
  if (cks.size() < 2) return;
  std::size_t keep = 1;
  for (std::size_t i = 1; i < cks.size(); ++i) {
    try {
      (void)nn::Checkpoint::load(cks[i].second);
      keep = i;
      break;
    } catch (const Error&) {
    }
  }
  for (std::size_t i = 1; i < cks.size(); ++i)
    if (i != keep) fs::remove(cks[i].second);
}

}  // namespace otdf::cli
