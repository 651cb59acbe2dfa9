#pragma once
// A run's trained agent behind an interface without its type: what `otdf eval`, `otdf export`
// and the Python module's load_policy need. The agent types (agents.hpp) are compiled once,
// in agents.cpp, which defines load_run_policy; a file that includes only this header
// compiles no agent code.
#include <memory>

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
};

// The agent of run config `c` with `checkpoint` loaded. `d` (load_run_data(c)) must outlive it.
std::unique_ptr<RunPolicy> load_run_policy(const io::TrainConfig& c, const RunData& d, const fs::path& checkpoint);

inline std::unique_ptr<RunPolicy> load_run_policy(const RunCheckpoint& r, const RunData& d) {
  return load_run_policy(r.config, d, r.checkpoint);
}

}  // namespace otdf::cli
