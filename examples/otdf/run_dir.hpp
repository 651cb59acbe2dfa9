#pragma once
// A run directory without the agent types: its layout, checkpoints, config, data and the
// evaluation of any deterministic policy. What `otdf eval`, `otdf export`, `otdf train` and the
// Python module share; the agents themselves are behind run_policy.hpp (eval, export, Python)
// or training.hpp (train only), so only agents.cpp and cmd_train.cpp compile them.
//
// RUN_DIR/
//   config.yaml           fully resolved configuration (written before training starts)
//   progress.csv          one row per evaluation (step 0 and every eval_freq steps)
//   checkpoints/step-<12 digits>.ckpt   complete training state (the newest, and the newest older one that loads)
//   scores.hdf5           OT scores computed by train when --scores is not given
//   summary.json          final/best normalized target score, speed, hashes (updated at every
//                         evaluation; "finished": true at the end)
//   .lock                 flock'ed by the one process working on the run (holds its PID)
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "run_checkpoints.hpp"
#include "run_files.hpp"
#include "otdf/core/eigen.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/data/dataset_file.hpp"
#include "otdf/data/features.hpp"
#include "otdf/env/gym_env.hpp"
#include "otdf/env/rollout.hpp"
#include "otdf/env/normalized_score.hpp"
#include "otdf/io/config.hpp"
#include "otdf/io/json.hpp"

namespace otdf::cli {

namespace fs = std::filesystem;

// ---- existing runs ---------------------------------------------------------------------------
// The validated config of an existing run directory (`otdf eval --run`, otdf.load_policy).
inline io::TrainConfig load_existing_run_config(const fs::path& run, const std::string& what) {
  if (!fs::is_regular_file(run / run_files::config))
    throw InvalidArgument(what + ": '" + run.string() + "' is not a run directory (no " + run_files::config + ")");
  io::TrainConfig c = io::load_run_config(run / run_files::config, nullptr);
  try {
    io::validate(c);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("'" + (run / run_files::config).string() + "': " + e.what());
  }
  return c;
}

// The newest checkpoint of a run (step, file).
inline std::pair<long long, fs::path> newest_checkpoint(const fs::path& run) {
  auto checkpoints = list_checkpoints(run);
  if (checkpoints.empty()) throw DataError("'" + run.string() + "' has no checkpoint yet");
  return checkpoints.front();
}

// ---- data --------------------------------------------------------------------------------
struct RunData {
  data::TransitionDataset source, target;
  std::string source_hash, target_hash;
};

inline void check_env_dims(const data::TransitionDataset& d, const std::string& what, const std::string& file,
                           const io::TrainConfig& c) {
  const auto e = env::make_env(c.robot, "none");
  if (static_cast<int>(d.obs_dim()) != e.obs_dim() || static_cast<int>(d.act_dim()) != e.act_dim())
    throw DataError(what + " '" + file + "' has (obs " + std::to_string(d.obs_dim()) + ", act " +
                    std::to_string(d.act_dim()) + ") dims but robot '" + c.robot + "' (--env, config key robot) has (obs " +
                    std::to_string(e.obs_dim()) + ", act " + std::to_string(e.act_dim()) + ")");
}

// Loads the datasets a config names (the target only for algo iql) and checks them against
// the robot. Their feature hashes go into summary.json.
inline RunData load_run_data(const io::TrainConfig& c) {
  RunData d;
  const auto plan = data::parse_transitions_plan(c.next_obs);
  const data::DomainReading tr = data::target_reading(plan), sr = data::source_reading(plan);
  d.target = data::load_for_reading(c.target, tr);  // D4RL HDF5 or .npz by extension
  check_env_dims(d.target, "target", c.target, c);
  d.target_hash = data::feature_hash(data::transition_features(d.target, tr.mode));
  if (!c.source.empty()) {
    d.source = data::load_for_reading(c.source, sr);
    check_env_dims(d.source, "source", c.source, c);
    d.source_hash = data::feature_hash(data::transition_features(d.source, sr.mode));
  }
  return d;
}

// Data that differ from what the run started on (the same path, other content: a re-collected
// dataset) are refused: the feature hashes of summary.json (written at step 0) against those of
// the files now. `who` starts the message ("--resume", "otdf eval"), `advice` ends it. Returns
// the summary it read (none before step 0: nothing trained yet).
inline std::optional<io::RunSummary> refuse_changed_run_data(const fs::path& run, const io::TrainConfig& c,
                                                             const RunData& d, const std::string& who,
                                                             const std::string& advice) {
  if (!fs::is_regular_file(run / run_files::summary)) return std::nullopt;
  const io::RunSummary s = io::read_summary(run / run_files::summary);
  auto same = [&](const char* which, const std::string& file, const std::string& then, const std::string& now) {
    if (!then.empty() && !now.empty() && then != now)
      throw DataError(who + ": the " + which + " data '" + file + "' is not what the run in '" + run.string() +
                      "' started on (feature hash " + then + ", now " + now + "); " + advice);
  };
  same("source", c.source, s.source_hash, d.source_hash);
  same("target", c.target, s.target_hash, d.target_hash);
  return s;
}

// The data of an existing run for using its networks (eval, export, Python's load_policy).
// They matter only through the state normalization (normalize_states: computed from them at
// load), so a changed file is refused then; otherwise the checkpoint holds everything.
inline RunData load_existing_run_data(const fs::path& run, const io::TrainConfig& c, const std::string& who) {
  RunData d = load_run_data(c);
  if (c.normalize_states)
    refuse_changed_run_data(run, c, d, who,
                            "the run's state normalization is computed from these data: restore the file the run "
                            "was trained on");
  return d;
}

// A finished (or interrupted) run directory opened for use: its config and newest checkpoint.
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

// ---- evaluation --------------------------------------------------------------------------
struct DomainEval {
  double mean_return = 0, std_return = 0, score = 0;
  env::MujocoWarnings mujoco_warnings;
};
struct Evaluation {
  DomainEval target, source;
};

// A deterministic batch policy on double observations (one type for every agent, so the
// evaluation code is compiled once, not once per agent type).
using EvalPolicy = std::function<otdf::RowMatrix<double>(const otdf::RowMatrix<double>&)>;

// The policy in the target env (OTDF references) and the source env (D4RL's), `episodes`
// each, reset streams from Rng(seed + 100) as the official code seeds its eval env.
inline Evaluation evaluate_policy(const EvalPolicy& policy, const io::TrainConfig& c, long long episodes,
                                  bool show_progress) {
  const auto robot = env::robot_from_name(c.robot);
  const Rng eval_rng(c.seed + 100);
  Progress progress("eval episodes", 2 * episodes, show_progress, 0.0);  // target, then source
  auto run = [&](const std::string& shift, env::Domain domain) {
    const env::GymEnv prototype(robot, env::EnvOptions{{env::named_shift(robot, shift)}, env::Inertia::legacy,
                                                       static_cast<int>(c.eval_horizon)});
    const auto r = env::evaluate(prototype, policy, domain, static_cast<int>(episodes), eval_rng,
                                 static_cast<int>(c.threads));
    return DomainEval{r.mean_return, r.std_return, r.mean_normalized, r.mujoco_warnings};
  };
  Evaluation e;
  e.target = run(c.shift, env::domain_from_name(c.shift));
  progress.update(episodes);
  e.source = run("none", env::Domain::source);
  progress.update(2 * episodes);
  progress.finish();
  return e;
}

}  // namespace otdf::cli
