#pragma once
// A finished (or interrupted) run directory opened for use: its config and newest checkpoint,
// and the agent rebuilt from them. What `otdf eval` and `otdf export` share.
#include <memory>
#include <string>
#include <tuple>

#include "training.hpp"

namespace otdf::cli {

struct RunCheckpoint {
  fs::path run;
  io::TrainConfig config;
  long long step = 0;
  fs::path checkpoint;
};

// `flag` names the argument in errors ("--run", "RUN_DIR").
inline RunCheckpoint open_run(const std::string& dir, const std::string& flag) {
  RunCheckpoint r;
  r.run = fs::absolute(dir).lexically_normal();
  r.config = load_existing_run_config(r.run, flag);
  std::tie(r.step, r.checkpoint) = newest_checkpoint(r.run);
  return r;
}

// The run's agent with the checkpoint's parameters (training.hpp, load_agent).
template <class Agent>
std::unique_ptr<Agent> load_run_agent(const RunCheckpoint& r, const RunData& d) {
  return load_agent<Agent>(r.config, d, r.checkpoint);
}

}  // namespace otdf::cli
