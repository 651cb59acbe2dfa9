#pragma once
// A finished (or interrupted) run directory opened for use: its config and newest checkpoint,
// and the agent rebuilt from them. What `otdf eval` and `otdf export` share.
#include <memory>
#include <string>
#include <vector>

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
  if (!fs::is_regular_file(r.run / run_files::config))
    throw InvalidArgument(flag + ": '" + r.run.string() + "' is not a run directory (no " + run_files::config + ")");
  r.config = io::load_run_config(r.run / run_files::config, nullptr);
  io::validate(r.config);
  const auto checkpoints = list_checkpoints(r.run);
  if (checkpoints.empty()) throw DataError("'" + r.run.string() + "' has no checkpoint yet");
  r.step = checkpoints.front().first;
  r.checkpoint = checkpoints.front().second;
  return r;
}

// The run's agent with the checkpoint's parameters. The scores only steer sampling during
// training, so placeholders stand in for them.
template <class Agent>
std::unique_ptr<Agent> load_run_agent(const RunCheckpoint& r, const RunData& d) {
  const auto cfg = agent_config<Agent>(r.config);
  std::vector<double> scores(
      ot::rule_needs_scores(cfg.rule) ? data::feature_rows(d.source, parse_enum<data::NextObs>(r.config.next_obs)) : 0,
      0.0);
  auto agent = std::make_unique<Agent>(d.source, d.target, std::move(scores), cfg, r.config.seed);
  agent->load(r.checkpoint);
  return agent;
}

}  // namespace otdf::cli
