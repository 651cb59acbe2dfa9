#pragma once
// summary.json of a training run: what `otdf demo`, `otdf plot` and the results script read
// back. Written atomically with nlohmann::json (Debian nlohmann-json3-dev); NaN is written
// as null and read back as NaN.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/build_info.hpp"
#include "otdf/core/error.hpp"
#include "otdf/version.hpp"

namespace otdf::io {

using json = nlohmann::ordered_json;

struct RunSummary {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::string otdf_version = otdf::version_string;
  std::string run_dir, algo, backbone, robot, shift;
  std::uint64_t seed = 0;
  long long steps = 0;     // gradient steps completed
  long long run_steps = 0; // gradient steps configured (config key steps)
  long long max_step = 0;  // cosine actor-LR horizon (config key max_step)
  bool finished = false;
  long long threads = 0;
  double final_target_score = nan;  // normalized (OTDF target references), last evaluation
  double best_target_score = nan;   // best evaluation of the run
  long long best_step = 0;
  double final_source_score = nan;  // normalized (D4RL references)
  double final_target_return = nan, final_source_return = nan;
  long long eval_episodes = 0;
  double steps_per_second = nan;  // gradient steps per second of training (evaluation excluded)
  double wall_time_s = nan;       // whole run, summed over resumed segments
  std::string source_file, target_file, scores_file;
  std::string source_hash, target_hash;  // feature hashes ([s, a, s'], see data/features.hpp)
  // The arithmetic of the writing binary and its host (core/build_info.hpp): a run reproduces
  // bit for bit only with the same build_isa / build_arithmetic (docs/architecture.md).
  BuildFields build = build_info_fields();
};

namespace detail {
inline json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
inline double number_or_nan(const json& j, const char* key) {
  if (!j.contains(key) || j.at(key).is_null()) return RunSummary::nan;
  return j.at(key).get<double>();
}
}  // namespace detail

inline json to_json(const RunSummary& s) {
  using detail::number_or_null;
  json j;
  j["otdf_version"] = s.otdf_version;
  j["run_dir"] = s.run_dir;
  j["algo"] = s.algo;
  j["backbone"] = s.backbone;
  j["robot"] = s.robot;
  j["shift"] = s.shift;
  j["seed"] = s.seed;
  j["steps"] = s.steps;
  j["run_steps"] = s.run_steps;
  j["max_step"] = s.max_step;
  j["finished"] = s.finished;
  j["threads"] = s.threads;
  j["final_target_score"] = number_or_null(s.final_target_score);
  j["best_target_score"] = number_or_null(s.best_target_score);
  j["best_step"] = s.best_step;
  j["final_source_score"] = number_or_null(s.final_source_score);
  j["final_target_return"] = number_or_null(s.final_target_return);
  j["final_source_return"] = number_or_null(s.final_source_return);
  j["eval_episodes"] = s.eval_episodes;
  j["steps_per_second"] = number_or_null(s.steps_per_second);
  j["wall_time_s"] = number_or_null(s.wall_time_s);
  j["source_file"] = s.source_file;
  j["target_file"] = s.target_file;
  j["scores_file"] = s.scores_file;
  j["source_hash"] = s.source_hash;
  j["target_hash"] = s.target_hash;
  json build = json::object();
  for (const auto& [k, v] : s.build) build[k] = v;
  j["build"] = std::move(build);
  return j;
}

inline RunSummary summary_from_json(const json& j, const std::string& where = "summary") {
  RunSummary s;
  try {
    auto str = [&](const char* k) { return j.contains(k) ? j.at(k).get<std::string>() : std::string(); };
    auto integer = [&](const char* k) { return j.contains(k) ? j.at(k).get<long long>() : 0LL; };
    s.otdf_version = str("otdf_version");
    s.run_dir = str("run_dir");
    s.algo = str("algo");
    s.backbone = str("backbone");
    s.robot = str("robot");
    s.shift = str("shift");
    s.seed = j.contains("seed") ? j.at("seed").get<std::uint64_t>() : 0;
    s.steps = integer("steps");
    s.run_steps = j.contains("run_steps") ? integer("run_steps") : integer("max_step");  // older runs: max_step
    s.max_step = integer("max_step");
    s.finished = j.contains("finished") && j.at("finished").get<bool>();
    s.threads = integer("threads");
    s.final_target_score = detail::number_or_nan(j, "final_target_score");
    s.best_target_score = detail::number_or_nan(j, "best_target_score");
    s.best_step = integer("best_step");
    s.final_source_score = detail::number_or_nan(j, "final_source_score");
    s.final_target_return = detail::number_or_nan(j, "final_target_return");
    s.final_source_return = detail::number_or_nan(j, "final_source_return");
    s.eval_episodes = integer("eval_episodes");
    s.steps_per_second = detail::number_or_nan(j, "steps_per_second");
    s.wall_time_s = detail::number_or_nan(j, "wall_time_s");
    s.source_file = str("source_file");
    s.target_file = str("target_file");
    s.scores_file = str("scores_file");
    s.source_hash = str("source_hash");
    s.target_hash = str("target_hash");
    s.build.clear();  // a summary without "build" (older runs) records none
    if (j.contains("build"))
      for (const auto& [k, v] : j.at("build").items()) s.build.emplace_back(k, v.get<std::string>());
  } catch (const json::exception& e) {
    throw DataError(where + ": malformed summary: " + e.what());
  }
  return s;
}

// Indented JSON text. Paths and names come from the user and may not be UTF-8 (a Latin-1 file
// name): such bytes become U+FFFD instead of an exception after the work is done.
inline std::string json_text(const json& j) { return j.dump(2, ' ', false, json::error_handler_t::replace); }

inline void write_json(const json& j, const std::filesystem::path& path) { write_file_atomically(path, json_text(j) + "\n"); }

inline json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read '" + path.string() + "'");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw DataError("'" + path.string() + "' is not valid JSON: " + e.what());
  }
}

inline void write_summary(const RunSummary& s, const std::filesystem::path& path) { write_json(to_json(s), path); }
inline RunSummary read_summary(const std::filesystem::path& path) {
  // (appending instead of operator+ chains: GCC 12 reports a false -Wrestrict on those)
  std::string where = "'";
  where.append(path.string()).append("'");
  return summary_from_json(read_json(path), where);
}

}  // namespace otdf::io
