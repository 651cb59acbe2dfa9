#pragma once
// What only `otdf train` (cmd_train.cpp) and agents.cpp need: the agent type of each backbone
// (agents.hpp), how a TrainConfig becomes the agent's configuration, the loaded agent, the
// divergence checks and the progress.csv columns. Everything else about a run directory is in
// run_dir.hpp, which has no agent type.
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
#include "run_dir.hpp"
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
  switch (parse_enum<algo::Backbone>(c.backbone)) {  // the name table's error names the choices
    case algo::Backbone::iql: return f(std::type_identity<CliAgent<rl::IQL<float>>>{});
    case algo::Backbone::td3bc: return f(std::type_identity<CliAgent<rl::TD3BC<float>>>{});
    case algo::Backbone::cql: return f(std::type_identity<CliAgent<rl::CQL<float>>>{});
  }
  throw InvalidArgument("unknown backbone '" + c.backbone + "'");
}

// The filter rule of the config's algo preset (otdf: proportion and weight from the config).
inline algo::PresetRule rule_config(const io::TrainConfig& t) {
  ot::ThresholdClampFilter uotdf;  // default: UOTDF's own batch and loss
  uotdf.batch_mean_weight = t.q_weighting == "default" || t.q_weighting == "batch_mean";
  uotdf.keep_rejected = t.q_weighting != "kept_rows";
  return algo::preset_rule(parse_enum<algo::Algo>(t.algo), ot::TopFractionFilter{t.proportion, t.weight}, uotdf);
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
  if constexpr (requires { c.exp_adv_max; }) c.exp_adv_max = t.exp_adv_max;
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
  const auto plan = data::parse_transitions_plan(t.next_obs);  // conversions: at load (run_dir.hpp)
  a.source_next_obs = data::source_reading(plan).mode;
  a.target_next_obs = data::target_reading(plan).mode;
  a.normalize_states = t.normalize_states;
  a.broadcast_mean_weight = t.q_weighting == "batch_mean";
  a.behavior_fit.steps = t.vae_steps;
  a.behavior_fit.batch = static_cast<Eigen::Index>(t.batch_size);
  a.behavior_fit.lr = t.vae_lr;
  c.backbone = backbone_config<typename Agent::Backbone::Config>(t);
  c.rule = rule_config(t);
  if constexpr (requires { c.behavior.hidden; }) c.behavior.hidden = static_cast<Eigen::Index>(t.vae_hidden);
  return c;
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

// The agent of a run with a checkpoint loaded, for evaluation. The scores only steer sampling
// during training; evaluation needs none of their values. `d` must outlive the agent.
template <class Agent>
std::unique_ptr<Agent> load_agent(const io::TrainConfig& c, const RunData& d, const fs::path& checkpoint) {
  const auto cfg = agent_config<Agent>(c);
  std::vector<double> scores(
      ot::rule_needs_scores(cfg.rule) ? data::feature_rows(d.source, data::source_reading(data::parse_transitions_plan(c.next_obs)).mode) : 0, 0.0);
  auto agent = std::make_unique<Agent>(d.source, d.target, std::move(scores), cfg, c.seed);  // the rule says whether source is read
  agent->load(checkpoint);
  return agent;
}

}  // namespace otdf::cli

