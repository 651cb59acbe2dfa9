#pragma once
// The plan of `otdf sweep` (YAML): a grid of tasks x methods x seeds, each cell one ordinary
// `otdf train` run directory OUT/<task>_<method>_s<seed>.
//
//   out: runs                 # run directories (relative paths: to the plan's directory)
//   config: base.yaml         # optional otdf train config every cell starts from
//   train: {eval_freq: 10000} # optional train config keys for every cell
//   steps: 1000000            # optional, = train: {steps: ...}
//   seeds: [0, 1, 2]
//   tasks:                    # name (default <robot>-<shift>) + train config keys
//     - {robot: halfcheetah, shift: kinematic, source: src.hdf5, target: tar.hdf5}
//   methods:                  # name (default: algo[-backbone]) + train config keys; default [{}]
//     - {algo: otdf}
//     - {algo: iql-star}
//   slurm: {partition: p, time: "24:00:00", mem: 8G, account: a, max_parallel: 50,
//           signal_seconds: 300, extra: ["--qos=long"]}
//
// A cell's config: train defaults (threads 1, so results do not depend on the node) < config
// file < train < task < method < seed. Errors are InvalidArgument naming the plan file and key.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/io/config.hpp"

namespace otdf::cli {

struct SlurmOptions {
  std::string partition, time, mem, account;
  long long max_parallel = 0;     // array throttle %N (0 = none)
  long long signal_seconds = 300; // USR1 this long before the time limit: checkpoint, requeue
  std::vector<std::string> extra; // more #SBATCH options, verbatim ("--qos=long")
};

struct SweepCell {
  std::string name;  // the run directory's name under SweepPlan::out
  io::TrainConfig config;
};

struct SweepPlan {
  std::filesystem::path file, out;
  std::vector<SweepCell> cells;
  SlurmOptions slurm;
};

namespace plan_detail {

namespace fs = std::filesystem;

[[noreturn]] inline void bad(const std::string& where, const std::string& why) { throw InvalidArgument(where + ": " + why); }

// Cell names become directory names: no separators, nothing a shell or Slurm would expand.
inline void check_name(const std::string& name, const std::string& where) {
  const bool ok = !name.empty() && name.size() <= 100 && name[0] != '.' &&
                  name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.-+") ==
                      std::string::npos;
  if (!ok) bad(where, "key 'name' must be 1-100 characters of [A-Za-z0-9.+-] not starting with '.', got '" + name + "'");
}

// A grid entry: a mapping of `name` plus train config keys (applied to `cfg`).
struct Entry {
  std::string name;
  YAML::Node keys;  // the mapping without `name`
};

inline Entry read_entry(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) bad(where, "must be a mapping of train config keys (and an optional name)");
  Entry e;
  e.keys = YAML::Node(YAML::NodeType::Map);
  io::detail::unique_keys(n, where);
  for (const auto& kv : n) {
    if (kv.first.Scalar() == "seed") bad(where, "key 'seed' is set by the plan's 'seeds' list, not per entry");
    if (kv.first.Scalar() == "name") {
      e.name = io::detail::as_string(kv.second, where, "name");
      check_name(e.name, where);
    } else {
      e.keys[kv.first.Scalar()] = kv.second;
    }
  }
  return e;
}

inline std::vector<Entry> read_entries(const YAML::Node& n, const std::string& where, const std::string& key) {
  if (!n.IsSequence() || n.size() == 0) bad(where, "key '" + key + "' must be a non-empty list of mappings");
  std::vector<Entry> out;
  for (std::size_t i = 0; i < n.size(); ++i) out.push_back(read_entry(n[i], where + " " + key + "[" + std::to_string(i) + "]"));
  return out;
}

inline std::string scalar_or(const YAML::Node& n, const char* key) { return n[key] && n[key].IsScalar() ? n[key].Scalar() : ""; }

// Default names: task <robot>-<shift>, method <algo>[-<backbone>]; names must be unique.
inline void name_entries(std::vector<Entry>& es, const std::string& where, const std::string& key, bool task) {
  std::set<std::string> seen;
  for (std::size_t i = 0; i < es.size(); ++i) {
    const std::string at = where + " " + key + "[" + std::to_string(i) + "]";
    Entry& e = es[i];
    if (e.name.empty()) {
      if (task) {
        e.name = scalar_or(e.keys, "robot") + "-" + scalar_or(e.keys, "shift");
      } else {
        const std::string algo = scalar_or(e.keys, "algo"), backbone = scalar_or(e.keys, "backbone");
        e.name = (algo.empty() ? std::string("otdf") : algo) + (backbone.empty() ? "" : "-" + backbone);
      }
      check_name(e.name, at);
    }
    if (!seen.insert(e.name).second)
      bad(at, "name '" + e.name + "' is used by an earlier entry of '" + key + "'; give each entry its own 'name'");
  }
}

inline std::vector<std::uint64_t> read_seeds(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsSequence() || n.size() == 0) bad(where, "key 'seeds' must be a non-empty list of integers");
  std::vector<std::uint64_t> out;
  for (const auto& s : n) {
    const std::uint64_t v = io::detail::as_unsigned(s, where, "seeds");
    for (auto o : out)
      if (o == v) bad(where, "key 'seeds' lists seed " + std::to_string(v) + " twice");
    out.push_back(v);
  }
  return out;
}

// Seconds of a Slurm time limit ("minutes", "minutes:seconds", "hours:minutes:seconds",
// "days-hours", "days-hours:minutes", "days-hours:minutes:seconds"); nullopt for
// UNLIMITED / INFINITE; -1 when `t` is none of these.
inline std::optional<long long> slurm_time_seconds(const std::string& t) {
  if (t == "UNLIMITED" || t == "INFINITE" || t == "unlimited" || t == "infinite") return std::nullopt;
  const auto dash = t.find('-');
  const std::string days = dash == std::string::npos ? "" : t.substr(0, dash);
  const std::string rest = dash == std::string::npos ? t : t.substr(dash + 1);
  std::vector<long long> f;
  for (std::size_t b = 0;;) {
    const std::size_t e = rest.find(':', b);
    const std::string part = rest.substr(b, e == std::string::npos ? std::string::npos : e - b);
    if (part.empty() || part.size() > 9 || part.find_first_not_of("0123456789") != std::string::npos) return -1;
    f.push_back(std::stoll(part));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  if (f.size() > 3 || (dash != std::string::npos && (days.empty() || days.size() > 6 ||
                                                      days.find_first_not_of("0123456789") != std::string::npos)))
    return -1;
  if (dash == std::string::npos) {  // M, M:S, H:M:S
    if (f.size() == 1) return f[0] * 60;
    if (f.size() == 2) return f[0] * 60 + f[1];
    return f[0] * 3600 + f[1] * 60 + f[2];
  }
  const long long d = std::stoll(days) * 86400;  // D-H, D-H:M, D-H:M:S
  return d + f[0] * 3600 + (f.size() > 1 ? f[1] * 60 : 0) + (f.size() > 2 ? f[2] : 0);
}

inline SlurmOptions read_slurm(const YAML::Node& n, const std::string& where) {
  SlurmOptions s;
  if (!n) return s;
  if (!n.IsMap()) bad(where, "key 'slurm' must be a mapping");
  const std::string at = where + " slurm";
  io::detail::unique_keys(n, at);
  for (const auto& kv : n) {
    const std::string key = kv.first.Scalar();
    // Values go into #SBATCH lines: one line each, no shell expansion.
    auto text = [&] {
      const std::string v = io::detail::as_string(kv.second, at, key);
      if (v.empty() || v.find_first_of("\n\r'\"`$\\") != std::string::npos)
        bad(at, "key '" + key + "' must be non-empty, on one line, without quotes, '$', '`' or '\\'");
      return v;
    };
    if (key == "partition") s.partition = text();
    else if (key == "time") s.time = text();
    else if (key == "mem") s.mem = text();
    else if (key == "account") s.account = text();
    else if (key == "max_parallel") s.max_parallel = io::detail::as_integer(kv.second, at, key);
    else if (key == "signal_seconds") s.signal_seconds = io::detail::as_integer(kv.second, at, key);
    else if (key == "extra") {
      if (!kv.second.IsSequence()) bad(at, "key 'extra' must be a list of sbatch options");
      for (const auto& x : kv.second) {
        const std::string v = io::detail::as_string(x, at, "extra");
        if (v.rfind("--", 0) != 0 || v.find_first_of("\n\r'\"`$\\ ") != std::string::npos)
          bad(at, "key 'extra': '" + v + "' is not one sbatch option of the form --name[=value]");
        s.extra.push_back(v);
      }
    } else {
      bad(at, "unknown key '" + key + "' (known: partition, time, mem, account, max_parallel, signal_seconds, extra)");
    }
  }
  if (s.max_parallel < 0) bad(at, "key 'max_parallel' must be >= 0");
  if (s.signal_seconds < 1 || s.signal_seconds > 65535) bad(at, "key 'signal_seconds' must be in [1, 65535]");
  if (!s.time.empty()) {
    const auto limit = slurm_time_seconds(s.time);
    if (limit && *limit < 0)
      bad(at, "key 'time' must be a Slurm time limit (M, M:S, H:M:S, D-H, D-H:M, D-H:M:S or UNLIMITED), got '" + s.time + "'");
    // The checkpoint signal comes signal_seconds before the limit: at or before the start, every
    // attempt would be stopped at once and requeued without progress.
    if (limit && *limit <= s.signal_seconds)
      bad(at, "key 'signal_seconds' (" + std::to_string(s.signal_seconds) + ") must be less than the time limit '" +
                  s.time + "' (" + std::to_string(*limit) + " s)");
  }
  return s;
}

inline fs::path relative_to(const fs::path& dir, const std::string& p) {
  return (fs::path(p).is_absolute() ? fs::path(p) : dir / p).lexically_normal();
}

inline void absolute_paths(io::TrainConfig& c, const fs::path& dir) {
  for (std::string* p : {&c.source, &c.target, &c.scores})
    if (!p->empty()) *p = relative_to(dir, *p).string();
}

// The cell's config resolved and validated as `otdf train` will; errors name the cell.
inline void check_cell(const SweepCell& cell, const std::string& where) {
  try {
    if (cell.config.robot.empty()) throw InvalidArgument("config key 'robot' is required");
    if (cell.config.shift.empty()) throw InvalidArgument("config key 'shift' is required");
    if (cell.config.target.empty()) throw InvalidArgument("config key 'target' is required");
    io::validate(cell.config);
    const io::TrainConfig r = io::resolve(cell.config);
    if (algo::preset_uses_source(parse_enum<algo::Algo>(r.algo)) && r.source.empty()) throw InvalidArgument("config key 'source' is required for algo " + r.algo);
  } catch (const InvalidArgument& e) {
    bad(where, "cell '" + cell.name + "': " + e.what());
  }
}

}  // namespace plan_detail

inline SweepPlan parse_sweep_plan(const std::filesystem::path& file) {
  namespace pd = plan_detail;
  const std::string where = "plan '" + file.string() + "'";
  YAML::Node root;
  try {
    root = YAML::Load(io::read_config_text(file));
  } catch (const YAML::Exception& e) {
    pd::bad(where, std::string("not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) pd::bad(where, "a plan must be a YAML mapping (keys out, tasks, seeds, ...)");
  static const std::set<std::string> known = {"out", "config", "train", "steps", "seeds", "tasks", "methods", "slurm"};
  for (const auto& key : io::detail::unique_keys(root, where))
    if (!known.count(key)) pd::bad(where, "unknown key '" + key + "' (known: out, config, train, steps, seeds, tasks, methods, slurm)");

  SweepPlan plan;
  plan.file = std::filesystem::absolute(file).lexically_normal();
  const auto dir = plan.file.parent_path();
  if (!root["out"]) pd::bad(where, "key 'out' (the directory of the run directories) is required");
  plan.out = pd::relative_to(dir, io::detail::as_string(root["out"], where, "out"));

  io::TrainConfig base;
  base.threads = 1;
  if (root["config"]) base = io::load_config(pd::relative_to(dir, io::detail::as_string(root["config"], where, "config")), base);
  if (root["train"]) {
    if (!root["train"].IsMap()) pd::bad(where, "key 'train' must be a mapping of train config keys");
    if (root["train"]["seed"]) pd::bad(where + " train", "key 'seed' is set by the plan's 'seeds' list");
    io::apply_yaml(base, root["train"], where + " train");
  }
  if (root["steps"]) {
    if (root["train"] && root["train"]["steps"]) pd::bad(where, "key 'steps' is given both at the top and in 'train'");
    base.steps = io::detail::as_integer(root["steps"], where, "steps");
  }
  if (!root["tasks"]) pd::bad(where, "key 'tasks' (a list of {robot, shift, source, target}) is required");
  auto tasks = pd::read_entries(root["tasks"], where, "tasks");
  auto methods = root["methods"] ? pd::read_entries(root["methods"], where, "methods")
                                 : std::vector<pd::Entry>{pd::Entry{"", YAML::Node(YAML::NodeType::Map)}};
  pd::name_entries(tasks, where, "tasks", true);
  pd::name_entries(methods, where, "methods", false);
  const auto seeds = pd::read_seeds(root["seeds"], where);
  plan.slurm = pd::read_slurm(root["slurm"], where);

  for (std::size_t t = 0; t < tasks.size(); ++t)
    for (std::size_t m = 0; m < methods.size(); ++m)
      for (const std::uint64_t seed : seeds) {
        SweepCell cell{tasks[t].name + "_" + methods[m].name + "_s" + std::to_string(seed), base};
        io::apply_yaml(cell.config, tasks[t].keys, where + " tasks[" + std::to_string(t) + "]");
        io::apply_yaml(cell.config, methods[m].keys, where + " methods[" + std::to_string(m) + "]");
        cell.config.seed = seed;
        pd::absolute_paths(cell.config, dir);
        pd::check_cell(cell, where);
        plan.cells.push_back(std::move(cell));
      }
  return plan;
}

}  // namespace otdf::cli
