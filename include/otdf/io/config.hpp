#pragma once
// Training configuration of `otdf train`, read from and written to YAML (yaml-cpp) with the
// official OTDF key names (config/otdf/*.yaml: gamma, tau, lam, temp, proportion, ...), plus
// the keys that make a run self-describing (robot, shift, source, target, algo, ...).
//
// Loading rules: every key of the official YAML files that the official code reads but never
// uses (alpha, update_interval, start_steps, ...) is accepted with a warning so those files
// load unchanged; any other unknown key, a value of the wrong type and a value out of range
// are InvalidArgument errors naming the key (and the file).
//
// An official file (one with an `env:` key) also gives the robot and the shift: `env:`
// names the robot and, after a '-', the shift (HalfCheetah, Hopper-morph, Walker-gravity,
// HalfCheetah-morph-2; no suffix = kinematic, as the official target-dataset loader reads it),
// and a file name robot[_shift].yaml must agree with it. Its `proportion: 0.25` is never used
// by the official code: train_otdf.py overwrites config['proportion'] with its --proportion
// argument (default 0.8), so the loaded value is 0.8, with a warning saying so.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <utility>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "otdf/algo/presets.hpp"
#include "otdf/core/utf8.hpp"
#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parse_number.hpp"
#include "otdf/data/features.hpp"
#include "otdf/env/normalized_score.hpp"
#include "otdf/env/robot.hpp"
#include "otdf/rl/actor_weighting.hpp"

namespace otdf::io {

// Keys of the official config/otdf/*.yaml that the official code never reads (or overrides
// from the environment / argparse): accepted with a warning.
inline const std::vector<std::string>& official_unused_keys() {
  static const std::vector<std::string> keys = {
      "alpha", "temperature_opt", "update_interval", "expl_noise", "start_steps", "tar_env_interact_freq",
      "save_freq", "eval_episode", "device", "env", "max_epochs_since_update_decay_interval", "state_dim",
      "action_dim", "max_action", "metric", "tar_env_config"};
  return keys;
}

struct TrainConfig {
  // ---- what is trained on (ours) ----
  std::string robot;            // halfcheetah | hopper | walker2d | ant   (--env)
  std::string shift;            // kinematic | morph | gravity | none     (--shift)
  std::string source, target;   // D4RL HDF5 files (absolute once resolved)
  std::string scores;           // score file; empty = computed by `otdf train` into the run
  std::string algo = "otdf";    // otdf | uotdf | iql | iql-star
  std::string backbone = "iql"; // iql | td3bc | cql
  std::uint64_t seed = 0;
  std::string next_obs{to_string(data::default_transitions_plan)};  // data::TransitionsPlan

  // ---- official OTDF keys (values the official code actually runs with) ----
  long long batch_size = 128;  // per domain: 128 source + 128 target
  double actor_lr = 3e-4, critic_lr = 3e-4;
  double gamma = 0.99, tau = 0.005;
  double lam = 0.7;   // IQL expectile
  double temp = 3.0;  // IQL advantage inverse temperature
  double exp_adv_max = 100.0;  // IQL: exp(temp * advantage) clipped here (official update_policy, CORL's EXP_ADV_MAX)
  long long hidden_sizes = 256;
  long long max_step = 1000000;  // T_max of the cosine actor-LR schedule (official: independent of steps)
  long long eval_freq = 10000;   // evaluate (and checkpoint) every this many steps
  double proportion = 0.8;       // xi: kept fraction of each source batch (argparse default)
  std::optional<double> reg_weight;  // unset = per task: 0.1 HalfCheetah kinematic, else 0.5
  bool weight = true;            // exp(normalized score) weights on kept source samples

  // ---- ours ----
  long long steps = 1000000;     // gradient steps of the run (official argparse --steps)
  // IQL actor weighting: batch_mean = what the official code runs (mean(exp_adv) * mean BC, from
  // its (N,1) x (N,) broadcast); per_sample = the IQL paper's mean(exp_adv_i * BC_i).
  std::string actor_weighting = "batch_mean";
  // CORL-style state normalization (s - mean) / (std + 1e-3): off as in the official OTDF code
  // (IQL); TD3+BC and CORL's TD3+BC / CQL normalize.
  bool normalize_states = false;
  // The Q loss's source weights: default = the algo's official form (uotdf: batch_mean, the
  // mean weight on every row as UOTDF's broadcasting gives; otherwise per_sample), per_sample =
  // mean(w_i err_i^2), batch_mean = mean(w) * mean(err^2), kept_rows = per sample with uotdf's
  // rejected rows dropped from the batch (otdf before session 11; filled in for its run dirs).
  std::string q_weighting = "default";
  long long eval_episodes = 10;
  long long vae_steps = 10000;   // behavior-model pre-training steps on the target data
  double vae_lr = 1e-3;
  long long vae_hidden = 750;    // CVAE hidden width (official 750)
  long long eval_horizon = 1000; // evaluation episode length (Gym's 1000; shorter only for smoke tests)
  long long threads = 0;         // 0 = all; results are bit-identical for one thread count

  bool operator==(const TrainConfig&) const = default;
};

namespace detail {

[[noreturn]] inline void bad_key(const std::string& where, const std::string& key, const std::string& why) {
  throw InvalidArgument(where + ": key '" + key + "' " + why);
}

inline double as_number(const YAML::Node& n, const std::string& where, const std::string& key) {
  if (!n.IsScalar()) bad_key(where, key, "must be a number");
  const std::string s = n.Scalar();
  // yaml-cpp refuses "1e6" as an integer and PyYAML reads it as a string; accept both as numbers.
  const std::optional<double> parsed = parse_whole_double(s);
  if (!parsed) bad_key(where, key, "must be a number, got '" + s + "'");
  const double v = *parsed;
  if (!std::isfinite(v)) bad_key(where, key, "must be finite, got '" + s + "'");
  return v;
}

inline long long as_integer(const YAML::Node& n, const std::string& where, const std::string& key) {
  const double v = as_number(n, where, key);
  if (v != std::floor(v) || std::fabs(v) > 9.0e15)
    bad_key(where, key, "must be an integer, got '" + n.Scalar() + "'");
  return static_cast<long long>(v);
}

// Full 64-bit range for seeds (a double cannot hold every one).
inline std::uint64_t as_unsigned(const YAML::Node& n, const std::string& where, const std::string& key) {
  if (n.IsScalar()) {
    const std::string& s = n.Scalar();
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty()) return v;
  }
  const long long v = as_integer(n, where, key);
  if (v < 0) bad_key(where, key, "must be >= 0, got " + n.Scalar());
  return static_cast<std::uint64_t>(v);
}

inline bool as_bool(const YAML::Node& n, const std::string& where, const std::string& key) {
  if (!n.IsScalar()) bad_key(where, key, "must be true or false");
  std::string s = n.Scalar();
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (s == "true" || s == "yes" || s == "on") return true;
  if (s == "false" || s == "no" || s == "off") return false;
  bad_key(where, key, "must be true or false, got '" + n.Scalar() + "'");
}

// The keys of mapping `map`, each checked to be a plain string given once: yaml-cpp keeps
// duplicate keys, and a lookup would silently take the first, an overwrite the last.
inline std::vector<std::string> unique_keys(const YAML::Node& map, const std::string& where) {
  std::vector<std::string> keys;
  for (const auto& kv : map) {
    // A complex key ("? [a, b]: 1") is not a string: as<std::string>() would throw yaml-cpp's
    // own exception type instead of an error naming the file.
    if (!kv.first.IsScalar()) throw InvalidArgument(where + ": every key must be a plain string (found a sequence or mapping as a key)");
    if (std::find(keys.begin(), keys.end(), kv.first.Scalar()) != keys.end())
      throw InvalidArgument(where + ": key '" + kv.first.Scalar() + "' is given more than once");
    keys.push_back(kv.first.Scalar());
  }
  return keys;
}

inline std::string as_string(const YAML::Node& n, const std::string& where, const std::string& key) {
  if (!n.IsScalar()) bad_key(where, key, "must be a string");
  // The YAML writer replaces invalid UTF-8 by U+FFFD, so such a value (a path in another
  // encoding) would not survive config.yaml and a resumed run would use another path.
  if (!is_utf8(n.Scalar())) bad_key(where, key, "must be valid UTF-8 text");
  return n.Scalar();
}

// The shortest text that reads back as the same double (so config.yaml shows 0.0003, and a
// resumed run gets bit-identical hyper-parameters).
inline std::string shortest(double v) { return shortest_text(v); }

// One table drives loading, saving and the list of known keys, so they cannot disagree.
struct KeySpec {
  const char* name;
  std::function<void(TrainConfig&, const YAML::Node&, const std::string&)> read;
  std::function<void(const TrainConfig&, YAML::Emitter&)> write;  // emits the value only
};

template <class M>
KeySpec number_key(const char* name, M TrainConfig::*m) {
  return {name,
          [m, name](TrainConfig& c, const YAML::Node& n, const std::string& w) {
            if constexpr (std::is_same_v<M, double>) c.*m = as_number(n, w, name);
            else if constexpr (std::is_same_v<M, std::uint64_t>) c.*m = as_unsigned(n, w, name);
            else c.*m = as_integer(n, w, name);
          },
          [m](const TrainConfig& c, YAML::Emitter& e) {
            if constexpr (std::is_same_v<M, double>) e << shortest(c.*m);
            else e << c.*m;
          }};
}
inline KeySpec string_key(const char* name, std::string TrainConfig::*m) {
  return {name, [m, name](TrainConfig& c, const YAML::Node& n, const std::string& w) { c.*m = as_string(n, w, name); },
          [m](const TrainConfig& c, YAML::Emitter& e) { e << YAML::DoubleQuoted << c.*m; }};
}

inline const std::vector<KeySpec>& key_specs() {
  static const std::vector<KeySpec> specs = [] {
    std::vector<KeySpec> s;
    s.push_back(string_key("robot", &TrainConfig::robot));
    s.push_back(string_key("shift", &TrainConfig::shift));
    s.push_back(string_key("source", &TrainConfig::source));
    s.push_back(string_key("target", &TrainConfig::target));
    s.push_back(string_key("scores", &TrainConfig::scores));
    s.push_back(string_key("algo", &TrainConfig::algo));
    s.push_back(string_key("backbone", &TrainConfig::backbone));
    s.push_back(number_key("seed", &TrainConfig::seed));
    s.push_back(string_key("next_obs", &TrainConfig::next_obs));
    s.push_back(number_key("batch_size", &TrainConfig::batch_size));
    s.push_back(number_key("actor_lr", &TrainConfig::actor_lr));
    s.push_back(number_key("critic_lr", &TrainConfig::critic_lr));
    s.push_back(number_key("gamma", &TrainConfig::gamma));
    s.push_back(number_key("tau", &TrainConfig::tau));
    s.push_back(number_key("lam", &TrainConfig::lam));
    s.push_back(number_key("temp", &TrainConfig::temp));
    s.push_back(number_key("exp_adv_max", &TrainConfig::exp_adv_max));
    s.push_back(number_key("hidden_sizes", &TrainConfig::hidden_sizes));
    s.push_back(number_key("steps", &TrainConfig::steps));
    s.push_back(number_key("max_step", &TrainConfig::max_step));
    s.push_back(string_key("actor_weighting", &TrainConfig::actor_weighting));
    s.push_back(number_key("eval_freq", &TrainConfig::eval_freq));
    s.push_back(number_key("proportion", &TrainConfig::proportion));
    s.push_back({"reg_weight",
                 [](TrainConfig& c, const YAML::Node& n, const std::string& w) {
                   // null / "default" = the per-task default
                   if (n.IsNull() || (n.IsScalar() && n.Scalar() == "default")) c.reg_weight.reset();
                   else c.reg_weight = as_number(n, w, "reg_weight");
                 },
                 [](const TrainConfig& c, YAML::Emitter& e) {
                   if (c.reg_weight) e << detail::shortest(*c.reg_weight);
                   else e << YAML::Null;
                 }});
    s.push_back({"weight",
                 [](TrainConfig& c, const YAML::Node& n, const std::string& w) { c.weight = as_bool(n, w, "weight"); },
                 [](const TrainConfig& c, YAML::Emitter& e) { e << c.weight; }});
    s.push_back(string_key("q_weighting", &TrainConfig::q_weighting));
    s.push_back({"normalize_states",
                 [](TrainConfig& c, const YAML::Node& n, const std::string& w) {
                   c.normalize_states = as_bool(n, w, "normalize_states");
                 },
                 [](const TrainConfig& c, YAML::Emitter& e) { e << c.normalize_states; }});
    s.push_back(number_key("eval_episodes", &TrainConfig::eval_episodes));
    s.push_back(number_key("vae_steps", &TrainConfig::vae_steps));
    s.push_back(number_key("vae_lr", &TrainConfig::vae_lr));
    s.push_back(number_key("vae_hidden", &TrainConfig::vae_hidden));
    s.push_back(number_key("eval_horizon", &TrainConfig::eval_horizon));
    s.push_back(number_key("threads", &TrainConfig::threads));
    return s;
  }();
  return specs;
}

}  // namespace detail

inline bool is_known_key(const std::string& key) {
  for (const auto& s : detail::key_specs())
    if (key == s.name) return true;
  return false;
}

// Warnings for accepted-but-unused keys go here (stderr by default).
using WarningSink = std::function<void(const std::string&)>;
inline void warn_stderr(const std::string& m) { std::fprintf(stderr, "otdf: warning: %s\n", m.c_str()); }

// Applies the keys of a parsed YAML mapping on top of `cfg`. `where` names the source in
// messages (the file path).
inline void apply_yaml(TrainConfig& cfg, const YAML::Node& root, const std::string& where,
                       const WarningSink& warn = warn_stderr) {
  if (root.IsNull()) return;  // empty file
  if (!root.IsMap()) throw InvalidArgument(where + ": a config must be a YAML mapping of key: value");
  const auto& unused = official_unused_keys();
  detail::unique_keys(root, where);
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    bool done = false;
    for (const auto& s : detail::key_specs())
      if (key == s.name) {
        s.read(cfg, kv.second, where);
        done = true;
        break;
      }
    if (done) continue;
    if (std::find(unused.begin(), unused.end(), key) != unused.end()) {
      if (key == "env") continue;  // read by apply_official (robot and shift)
      if (warn) warn(where + ": key '" + key + "' is in the official OTDF config files but unused by the official code; ignored");
      continue;
    }
    throw InvalidArgument(where + ": unknown key '" + key + "'");
  }
}

namespace detail {

inline std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// (robot, shift) of an official name: "HalfCheetah-morph-2" -> (halfcheetah, morph), a file
// stem "walker2d_gravity" -> (walker2d, gravity), "hopper" -> (hopper, kinematic). Empty
// robot when the name is not one.
inline std::pair<std::string, std::string> official_task(const std::string& name, char sep) {
  const std::string n = lower(name);
  const auto cut = n.find(sep);
  const std::string head = n.substr(0, cut), tail = cut == std::string::npos ? "" : n.substr(cut + 1);
  static const std::vector<std::pair<std::string, std::string>> robots = {
      {"halfcheetah", "halfcheetah"}, {"hopper", "hopper"}, {"walker", "walker2d"}, {"walker2d", "walker2d"}, {"ant", "ant"}};
  std::string robot;
  for (const auto& [official, ours] : robots)
    if (head == official) robot = ours;
  const std::string shift_word = tail.substr(0, tail.find(sep));
  std::string shift;
  if (shift_word.empty() || shift_word == "kinematic") shift = "kinematic";
  else if (shift_word == "morph" || shift_word == "gravity") shift = shift_word;
  if (robot.empty() || shift.empty()) return {};
  return {robot, shift};
}

// The official rules above; `stem` is the file name without .yaml ("" = no file).
inline void apply_official(TrainConfig& cfg, const YAML::Node& root, const std::string& where, const std::string& stem,
                           const WarningSink& warn) {
  if (!root.IsMap() || !root["env"]) return;
  const std::string env = as_string(root["env"], where, "env");
  const auto [robot, shift] = official_task(env, '-');
  if (robot.empty())
    throw InvalidArgument(where + ": key 'env' is '" + env + "', not an official OTDF task (HalfCheetah, Hopper, "
                          "Walker, Ant, optionally followed by -morph or -gravity)");
  if (!stem.empty()) {
    const auto [file_robot, file_shift] = official_task(stem, '_');
    if (!file_robot.empty() && (file_robot != robot || file_shift != shift))
      throw InvalidArgument(where + ": key 'env: " + env + "' means " + robot + " " + shift + " but the file name says " +
                            file_robot + " " + file_shift);
  }
  if (!root["robot"]) cfg.robot = robot;
  if (!root["shift"]) cfg.shift = shift;
  if (root["proportion"]) {
    const TrainConfig defaults;
    if (warn && cfg.proportion != defaults.proportion)
      warn(where + ": key 'proportion: " + root["proportion"].Scalar() + "' is not what the official code runs: "
           "train_otdf.py replaces it by its --proportion argument (default " + shortest(defaults.proportion) +
           "); using " + shortest(defaults.proportion) + " (pass --proportion to change it)");
    cfg.proportion = defaults.proportion;
  }
}

}  // namespace detail

inline TrainConfig parse_config(const std::string& text, const std::string& where = "config",
                                TrainConfig base = {}, const WarningSink& warn = warn_stderr,
                                const std::string& stem = "") {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(where + ": not valid YAML: " + e.what());
  }
  apply_yaml(base, root, where, warn);
  detail::apply_official(base, root, where, stem, warn);
  return base;
}

inline std::string read_config_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!std::filesystem::is_regular_file(path) || !in)
    throw InvalidArgument("config file '" + path.string() + "' does not exist or cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline TrainConfig load_config(const std::filesystem::path& path, TrainConfig base = {},
                               const WarningSink& warn = warn_stderr) {
  return parse_config(read_config_text(path), "config '" + path.string() + "'", std::move(base), warn,
                      path.stem().string());
}

// The config.yaml of an existing run directory. Runs written before `steps`,
// `actor_weighting` and `q_weighting` existed used max_step as both run length and LR horizon,
// per-sample actor weighting, and (uotdf) per-sample Q weights over the kept rows only: those
// values are filled in so such a run resumes exactly as it started.
inline TrainConfig load_run_config(const std::filesystem::path& path, const WarningSink& warn = warn_stderr) {
  const std::string text = read_config_text(path);
  TrainConfig c = parse_config(text, "config '" + path.string() + "'", {}, warn);
  const YAML::Node root = YAML::Load(text);
  // otdf train writes every key; a run config without its robot is damaged, not a default.
  for (const char* key : {"robot", "shift", "algo"})
    if (!root.IsMap() || !root[key])
      throw DataError("run config '" + path.string() + "' is empty or damaged (no key '" + key +
                      "'); it was not written by a complete otdf train start");
  if (root.IsMap() && !root["steps"]) c.steps = c.max_step;
  if (root.IsMap() && !root["actor_weighting"]) c.actor_weighting = "per_sample";
  // Runs before q_weighting: uotdf dropped its rejected rows and weighted per sample.
  if (root.IsMap() && !root["q_weighting"]) c.q_weighting = "kept_rows";
  // Before the official loaders became the default, a config without next_obs read stored.
  if (root.IsMap() && !root["next_obs"]) c.next_obs = "stored";
  return c;
}

// The official per-task reg_weight (0.1 for HalfCheetah kinematic, else 0.5): algo/presets.hpp.
using algo::default_reg_weight;

// Range checks; every message names the key. Paths are checked by the caller (it knows
// which are needed for the algorithm).
inline void validate(const TrainConfig& c) {
  auto need = [](bool ok, const std::string& key, const std::string& why) {
    if (!ok) throw InvalidArgument("config key '" + key + "' " + why);
  };
  auto one_of = [&](const std::string& key, const std::string& v, const std::vector<std::string>& allowed) {
    std::string list;
    for (const std::string& a : allowed) {
      if (v == a) return;
      list += std::string(list.empty() ? "" : ", ") + a;
    }
    need(false, key, "must be one of " + list + ", got '" + v + "'");
  };
  // Canonical spellings only: the written config names each value one way.
  one_of("robot", c.robot, enum_choices<env::Robot>());
  one_of("shift", c.shift, enum_choices<env::Domain>());
  one_of("algo", c.algo, enum_choices<algo::Algo>());
  one_of("backbone", c.backbone, enum_choices<algo::Backbone>());
  one_of("next_obs", c.next_obs, enum_choices<data::TransitionsPlan>());
  need(c.batch_size >= 2 && c.batch_size <= 1000000, "batch_size", "must be in [2, 1e6], got " + std::to_string(c.batch_size));
  need(c.actor_lr > 0 && c.actor_lr < 1, "actor_lr", "must be in (0, 1)");
  need(c.critic_lr > 0 && c.critic_lr < 1, "critic_lr", "must be in (0, 1)");
  need(c.gamma >= 0 && c.gamma < 1, "gamma", "must be in [0, 1)");
  need(c.tau > 0 && c.tau <= 1, "tau", "must be in (0, 1]");
  need(c.lam > 0 && c.lam < 1, "lam", "must be in (0, 1)");
  need(std::isfinite(c.temp) && c.temp >= 0, "temp", "must be finite and >= 0");
  need(std::isfinite(c.exp_adv_max) && c.exp_adv_max > 0, "exp_adv_max",
       "must be finite and > 0 (the clip of exp(temp * advantage); official 100)");
  need(c.hidden_sizes >= 1 && c.hidden_sizes <= 65536, "hidden_sizes", "must be in [1, 65536]");
  // Below 1e12: checkpoint file names hold 12 digits (examples/otdf/run_checkpoints.hpp).
  need(c.steps >= 1 && c.steps < 1000000000000LL, "steps", "must be in [1, 1e12) (the run's gradient steps)");
  need(c.max_step >= 1 && c.max_step <= 1000000000000LL, "max_step", "must be in [1, 1e12] (the cosine actor-LR horizon)");
  one_of("actor_weighting", c.actor_weighting, enum_choices<rl::ActorWeighting>());
  one_of("q_weighting", c.q_weighting, {"default", "per_sample", "batch_mean", "kept_rows"});
  need(c.eval_freq >= 1, "eval_freq", "must be >= 1");
  need(c.proportion > 0 && c.proportion <= 1, "proportion", "must be in (0, 1]");
  if (c.algo == "uotdf") {  // its filter is UOTDF's threshold clamp: a top fraction would be dropped silently
    need(c.proportion == TrainConfig{}.proportion, "proportion",
         "(--proportion) is not used by algo uotdf (its filter keeps scores above a threshold); leave it at its default");
    need(c.weight == TrainConfig{}.weight, "weight", "(--no-weight) is not used by algo uotdf (it clamps its weights to [1, 5])");
  }
  if (c.reg_weight) need(std::isfinite(*c.reg_weight) && *c.reg_weight >= 0, "reg_weight", "must be finite and >= 0");
  need(c.eval_episodes >= 1 && c.eval_episodes <= 100000, "eval_episodes", "must be in [1, 100000]");
  need(c.vae_steps >= 0, "vae_steps", "must be >= 0");
  need(c.vae_lr > 0 && c.vae_lr < 1, "vae_lr", "must be in (0, 1)");
  need(c.vae_hidden >= 1 && c.vae_hidden <= 65536, "vae_hidden", "must be in [1, 65536]");
  need(c.eval_horizon >= 1 && c.eval_horizon <= 1000000, "eval_horizon", "must be in [1, 1e6]");
  need(c.threads >= 0 && c.threads <= 4096, "threads", "must be in [0, 4096] (0 = all)");
}

// Resolves the per-task defaults and the algorithm presets, so the written config states
// the values the run actually uses: IQL* trains on source + target with no filter, no
// weights and no constraint; IQL trains on the target data alone.
inline TrainConfig resolve(TrainConfig c) {
  if (!c.reg_weight) c.reg_weight = default_reg_weight(c.robot, c.shift);
  const algo::Algo preset = parse_enum<algo::Algo>(c.algo);
  if (!algo::preset_needs_scores(preset)) {
    c.proportion = 1.0;
    c.weight = false;
    c.reg_weight = 0.0;
    c.scores.clear();
  }
  if (!algo::preset_uses_source(preset)) c.source.clear();
  return c;
}

// Emits the config as YAML, one key per line in the table's order.
inline std::string to_yaml(const TrainConfig& c) {
  YAML::Emitter e;
  e << YAML::Comment("otdf train configuration (fully resolved; official OTDF key names where they exist)");
  e << YAML::BeginMap;
  for (const auto& s : detail::key_specs()) {
    e << YAML::Key << s.name << YAML::Value;
    s.write(c, e);
  }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

inline void save_config(const TrainConfig& c, const std::filesystem::path& path) {
  write_file_atomically(path, to_yaml(c));
}

// Names of the keys whose values differ (for --resume consistency checks).
inline std::vector<std::string> differing_keys(const TrainConfig& a, const TrainConfig& b) {
  std::vector<std::string> out;
  for (const auto& s : detail::key_specs()) {
    YAML::Emitter ea, eb;
    s.write(a, ea);
    s.write(b, eb);
    if (std::string(ea.c_str()) != std::string(eb.c_str())) out.emplace_back(s.name);
  }
  return out;
}

}  // namespace otdf::io
