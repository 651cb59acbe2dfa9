#pragma once
// A run's trained agent behind an interface without its type: what `otdf eval`, `otdf export`
// and the Python module's load_policy need. The agent types (agents.hpp) are compiled once,
// in agents.cpp, which defines load_run_policy; a file that includes only this header
// compiles no agent code.
#include <array>
#include <cstdio>
#include <memory>
#include <utility>

#include "official_names.hpp"
#include "run_dir.hpp"

namespace otdf::cli {

class RunPolicy {
 public:
  virtual ~RunPolicy() = default;
  // The deterministic actions of the actor (float networks) on a batch of observations.
  [[nodiscard]] virtual RowMatrix<float> act(const RowMatrix<float>& obs) = 0;
  // The same on double observations (the environments' precision): cast in, act, cast out.
  [[nodiscard]] RowMatrix<double> act(const RowMatrix<double>& obs) {
    const RowMatrix<float> o = obs.cast<float>();
    return act(o).cast<double>();
  }
  [[nodiscard]] virtual double max_action() const = 0;
  // Whether the run has the dataset constraint (a behavior model fitted to the target data).
  [[nodiscard]] virtual bool constrained() const = 0;
  // The networks under the official PyTorch names (official_names.hpp); IQL backbone only
  // (throws InvalidArgument naming the backbone otherwise).
  virtual void for_each_official_parameter(bool backbone, bool behavior, const OfficialPut& put) = 0;
  // The state normalization the networks see (normalize_states: (s - mean) / std; both empty
  // when the run has none).
  [[nodiscard]] virtual std::pair<RowVector<float>, RowVector<float>> state_normalizer() const = 0;
  // Q1, Q2 (B x 1 each) and V (B x 1) of the IQL backbone on raw (unnormalized) states and
  // actions, as the agent computes them (throws InvalidArgument for another backbone).
  [[nodiscard]] virtual std::array<RowMatrix<float>, 3> critic_values(const RowMatrix<float>& obs,
                                                                      const RowMatrix<float>& actions) = 0;
};

// The agent of run config `c` with `checkpoint` loaded. `d` (load_run_data(c)) must outlive it.
std::unique_ptr<RunPolicy> load_run_policy(const io::TrainConfig& c, const RunData& d, const fs::path& checkpoint);

// The agent at the run's newest checkpoint that loads: a damaged newest one is skipped with a
// warning naming it (as `otdf train --resume` skips it; pruning keeps an older one that loads
// for this). Sets r.step and r.checkpoint to the one loaded; the last error when none loads.
inline std::unique_ptr<RunPolicy> load_run_policy(RunCheckpoint& r, const RunData& d, const std::string& who) {
  const auto checkpoints = list_checkpoints(r.run);
  for (std::size_t i = 0; i < checkpoints.size(); ++i) {
    const auto& [step, path] = checkpoints[i];
    try {
      auto policy = load_run_policy(r.config, d, path);
      r.step = step;
      r.checkpoint = path;
      return policy;
    } catch (const Error& e) {
      if (i + 1 == checkpoints.size()) throw;
      std::fprintf(stderr, "%s: warning: skipping checkpoint %s (%s)\n", who.c_str(), path.c_str(), e.what());
    }
  }
  throw DataError("'" + r.run.string() + "' has no checkpoint yet");
}

}  // namespace otdf::cli
