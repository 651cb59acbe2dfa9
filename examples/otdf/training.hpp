#pragma once
// What `otdf train`, `otdf eval` and `otdf demo` share: the layout of a run directory, the
// agent type of each backbone (one per backbone, instantiated in agents.cpp), how a TrainConfig becomes the agent's configuration, the
// evaluation in the target and source environments, and the checkpoint files.
//
// RUN_DIR/
//   config.yaml           fully resolved configuration (written before training starts)
//   progress.csv          one row per evaluation (step 0 and every eval_freq steps)
//   checkpoints/step-<12 digits>.ckpt   complete training state (the last two are kept)
//   scores.hdf5           OT scores computed by train when --scores is not given
//   summary.json          final/best normalized target score, speed, hashes (updated at every
//                         evaluation; "finished": true at the end)
//   .lock                 flock'ed by the one process working on the run (holds its PID)
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "agents.hpp"
#include "run_files.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/data/dataset_file.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/env/gym_env.hpp"
#include "otdf/env/rollout.hpp"
#include "otdf/env/normalized_score.hpp"
#include "otdf/io/config.hpp"
#include "otdf/io/csv.hpp"
#include "otdf/io/json.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace otdf::cli {

namespace fs = std::filesystem;

// ---- one process per run -------------------------------------------------------------------
// An exclusive flock on RUN_DIR/.lock for as long as this object lives. The kernel drops it
// when the process ends in any way (kill -9 included), so a stale lock cannot exist. The lock
// is on the inode: taken on a run's temp directory it survives the rename that publishes it.
class RunLock {
 public:
  explicit RunLock(const fs::path& dir) {
    const fs::path path = dir / run_files::lock;
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError(system_error_message("lock", path, errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      char pid[32] = {};
      const ssize_t n = ::pread(fd_, pid, sizeof pid - 1, 0);
      std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string("unknown");
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      ::close(fd_);
      if (err == EWOULDBLOCK)
        throw Error("run directory '" + dir.string() + "' is in use by another otdf process (PID " + holder +
                    "); wait for it to finish or stop it");
      throw IoError(system_error_message("lock", path, err));
    }
    const std::string me = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
      const int err = errno;
      ::close(fd_);
      throw IoError(system_error_message("write", path, err));
    }
  }
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock() { ::close(fd_); }

 private:
  int fd_ = -1;
};

// ---- divergence ------------------------------------------------------------------------------
// The first loss of a step that is not finite: the critic loss and mean Q every backbone
// fills every step, and any other field that is +-inf (unfilled fields are NaN by design).
struct NonFiniteLoss {
  const char* name;
  double value;
};
inline std::optional<NonFiniteLoss> non_finite_loss(const algo::StepStats& s) {
  if (!std::isfinite(s.losses.q)) return NonFiniteLoss{"q_loss", s.losses.q};
  if (!std::isfinite(s.losses.mean_q)) return NonFiniteLoss{"mean_q", s.losses.mean_q};
  std::optional<NonFiniteLoss> bad;
  s.losses.for_each([&](const char* name, double v) {
    if (!bad && !std::isfinite(v)) bad = NonFiniteLoss{name, v};
  });
  if (!bad && std::isinf(s.mean_log_prob)) bad = NonFiniteLoss{"mean_log_prob", s.mean_log_prob};
  return bad;
}

// The first floating-point tensor of a checkpoint that holds a NaN or an infinity ("" if none).
inline std::string first_non_finite_tensor(const nn::Checkpoint& ck) {
  for (const auto& name : ck.names()) {
    const auto& t = ck.tensor(name);
    auto scan = [&](auto zero) {
      using T = decltype(zero);
      const std::size_t n = t.bytes.size() / sizeof(T);
      for (std::size_t i = 0; i < n; ++i) {
        T v;
        std::memcpy(&v, t.bytes.data() + i * sizeof(T), sizeof(T));
        if (!std::isfinite(v)) return true;
      }
      return false;
    };
    if ((t.dtype == nn::DType::F32 && scan(0.0f)) || (t.dtype == nn::DType::F64 && scan(0.0))) return name;
  }
  return {};
}

// progress.csv columns. The last three are timings (they differ between runs); all others
// are bit-identical for the same seed and thread count, resumed or not.
inline const std::vector<std::string>& progress_columns() {
  static const std::vector<std::string> cols = {
      "step", "q_loss", "v_loss", "actor_loss", "actor_extra", "alpha", "alpha_loss", "cql_penalty", "mean_q",
      "mean_log_prob", "source_kept", "target_return", "target_return_std", "target_score", "source_return",
      "source_return_std", "source_score", "wall_s", "train_s", "steps_per_s"};
  return cols;
}
inline constexpr std::size_t timing_columns = 3;

// ---- agents (types: agents.hpp) -----------------------------------------------------------
// Calls f(std::type_identity<Agent>{}) with the agent type of the config's backbone.
template <class F>
decltype(auto) with_agent_type(const io::TrainConfig& c, F&& f) {
  if (c.backbone == "iql") return f(std::type_identity<CliAgent<rl::IQL<float>>>{});
  if (c.backbone == "td3bc") return f(std::type_identity<CliAgent<rl::TD3BC<float>>>{});
  if (c.backbone == "cql") return f(std::type_identity<CliAgent<rl::CQL<float>>>{});
  throw InvalidArgument("unknown backbone '" + c.backbone + "' (expected iql, td3bc or cql)");
}

// The filter rule of the config's algo preset (otdf: proportion and weight from the config).
inline algo::PresetRule rule_config(const io::TrainConfig& t) {
  return algo::preset_rule(parse_enum<algo::Algo>(t.algo), ot::TopFractionFilter{t.proportion, t.weight});
}

// Backbone hyper-parameters from the official key names; a backbone takes the ones its
// config has (IQL: all of them; TD3+BC/CQL: learning rates, gamma, tau, hidden sizes).
template <class C>
C backbone_config(const io::TrainConfig& t) {
  C c{};
  if constexpr (requires { c.gamma; }) c.gamma = t.gamma;
  if constexpr (requires { c.tau; }) c.tau = t.tau;
  if constexpr (requires { c.actor_lr; }) c.actor_lr = t.actor_lr;
  if constexpr (requires { c.critic_lr; }) c.critic_lr = t.critic_lr;
  if constexpr (requires { c.q_lr; }) c.q_lr = t.critic_lr;
  if constexpr (requires { c.value_lr; }) c.value_lr = t.critic_lr;
  if constexpr (requires { c.expectile; }) c.expectile = t.lam;
  if constexpr (requires { c.temperature; }) c.temperature = t.temp;
  if constexpr (requires { c.hidden.width; }) c.hidden.width = static_cast<Eigen::Index>(t.hidden_sizes);
  if constexpr (requires { c.max_steps; }) c.max_steps = t.max_step;  // LR horizon, not the run length
  if constexpr (requires { c.actor_weighting; }) c.actor_weighting = parse_enum<rl::ActorWeighting>(t.actor_weighting);
  return c;
}

template <class Agent>
typename Agent::Config agent_config(const io::TrainConfig& t) {
  typename Agent::Config c{};
  auto& a = c.agent;
  a.batch = static_cast<Eigen::Index>(t.batch_size);
  a.reg_weight = t.reg_weight.value_or(algo::default_reg_weight(t.robot, t.shift));
  a.source_next_obs = a.target_next_obs = parse_enum<data::NextObs>(t.next_obs);
  a.behavior_fit.steps = t.vae_steps;
  a.behavior_fit.batch = static_cast<Eigen::Index>(t.batch_size);
  a.behavior_fit.lr = t.vae_lr;
  c.backbone = backbone_config<typename Agent::Backbone::Config>(t);
  c.rule = rule_config(t);
  if constexpr (requires { c.behavior.hidden; }) c.behavior.hidden = static_cast<Eigen::Index>(t.vae_hidden);
  return c;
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

// The agent's deterministic actions (float networks) on double observations.
template <class Agent>
otdf::RowMatrix<double> deterministic_action(Agent& agent, const otdf::RowMatrix<double>& obs) {
  const otdf::RowMatrix<float> o = obs.cast<float>();
  return agent.policy_action(o).template cast<double>();
}

// The agent's deterministic policy evaluated as above.
template <class Agent>
Evaluation evaluate_agent(Agent& agent, const io::TrainConfig& c, long long episodes, bool show_progress) {
  return evaluate_policy(
      [&agent](const otdf::RowMatrix<double>& obs) { return deterministic_action(agent, obs); }, c, episodes,
      show_progress);
}

// ---- checkpoints -------------------------------------------------------------------------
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

// ---- existing runs ---------------------------------------------------------------------------
// The validated config of an existing run directory (`otdf eval --run`, otdf.load_policy).
inline io::TrainConfig load_existing_run_config(const fs::path& run, const std::string& what) {
  if (!fs::is_regular_file(run / run_files::config))
    throw InvalidArgument(what + ": '" + run.string() + "' is not a run directory (no " + run_files::config + ")");
  io::TrainConfig c = io::load_run_config(run / run_files::config, nullptr);
  io::validate(c);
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
                    std::to_string(d.act_dim()) + ") dims but robot '" + c.robot + "' (--env) has (obs " +
                    std::to_string(e.obs_dim()) + ", act " + std::to_string(e.act_dim()) + ")");
}

// Loads the datasets a config names (the target only for algo iql) and checks them against
// the robot. Their feature hashes go into summary.json.
inline RunData load_run_data(const io::TrainConfig& c) {
  RunData d;
  const auto mode = data::parse_next_obs(c.next_obs);
  d.target = data::load_dataset(c.target);  // D4RL HDF5 or .npz by extension
  check_env_dims(d.target, "target", c.target, c);
  d.target_hash = data::feature_hash(data::transition_features(d.target, mode));
  if (!c.source.empty()) {
    d.source = data::load_dataset(c.source);
    check_env_dims(d.source, "source", c.source, c);
    d.source_hash = data::feature_hash(data::transition_features(d.source, mode));
  }
  return d;
}

// The agent of a run with a checkpoint loaded, for evaluation. The scores only steer sampling
// during training; evaluation needs none of their values. `d` must outlive the agent.
template <class Agent>
std::unique_ptr<Agent> load_agent(const io::TrainConfig& c, const RunData& d, const fs::path& checkpoint) {
  const auto cfg = agent_config<Agent>(c);
  std::vector<double> scores(
      ot::rule_needs_scores(cfg.rule) ? data::feature_rows(d.source, parse_enum<data::NextObs>(c.next_obs)) : 0, 0.0);
  auto agent = std::make_unique<Agent>(d.source, d.target, std::move(scores), cfg, c.seed);  // the rule says whether source is read
  agent->load(checkpoint);
  return agent;
}

}  // namespace otdf::cli

