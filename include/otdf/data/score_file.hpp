#pragma once
// Score files: the per-source-row OT deviation scores with every setting that produced them
// and content hashes of the source and target features, so training refuses scores that
// belong to other data. Layout (HDF5):
//   /cost                  (N,) float64   official sign: higher = closer to the target
//   /chunks/begin, rows    (K,) int64     the source rows of each solve
//   /chunks/iterations     (K,) int64
//   /chunks/error          (K,) float64   final marginal error
//   /chunks/converged      (K,) int64     0/1
//   /chunks/epsilon        (K,) float64   epsilon used
//   attributes on "/": settings (strings / numbers), source_rows, source_hash, target_rows,
//   target_hash, otdf_version, build_info (the writer's ISA / arithmetic / CPU, core/build_info.hpp).
// The same content as a NumPy .npz archive (the extension decides): arrays cost, chunks/*,
// source_rows, target_rows (0-d int64), source_hash, target_hash, otdf_version, build_info and
// settings/<key> (0-d text or float64). A .npy file holds the cost array alone.
//
// Foreign score files carry no content hash: the official make_otdf_cost.py writes an HDF5
// file with one gzip'ed float64 dataset 'cost' of shape (N,) (-sum_j P_ij C_ij, rows in the
// order of d4rl.qlearning_dataset of the source), and a bare .npy / an .npz without
// source_hash says nothing either. read_foreign_cost() reads their 'cost'; only its row count
// can be checked against the source data (algo/checked_scores.hpp).
#include "otdf/core/eigen.hpp"
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/build_info.hpp"
#include "otdf/data/array_file.hpp"
#include "otdf/data/h5file.hpp"
#include "otdf/ot/chunk_report.hpp"
#include "otdf/version.hpp"

namespace otdf::data {

using ot::ChunkReport;

struct ScoreFile {
  Eigen::VectorXd cost;
  std::vector<ChunkReport> chunks;
  std::map<std::string, std::variant<std::string, double>> settings;
  std::int64_t source_rows = 0, target_rows = 0;
  std::string source_hash, target_hash;
  std::string version = otdf::version_string;
};

inline void write_score_hdf5(const ScoreFile& s, const std::filesystem::path& path) {
  h5::write_file(path, [&](h5::File& f) {
    f.write("cost", s.cost.data(), {static_cast<std::size_t>(s.cost.size())}, 0);
    const std::size_t k = s.chunks.size();
    std::vector<std::int64_t> begin(k), rows(k), iters(k), conv(k);
    std::vector<double> err(k), eps(k);
    for (std::size_t i = 0; i < k; ++i) {
      begin[i] = s.chunks[i].begin;
      rows[i] = s.chunks[i].rows;
      iters[i] = s.chunks[i].iterations;
      conv[i] = s.chunks[i].converged;
      err[i] = s.chunks[i].error;
      eps[i] = s.chunks[i].epsilon;
    }
    f.write("chunks/begin", begin.data(), {k}, 0);
    f.write("chunks/rows", rows.data(), {k}, 0);
    f.write("chunks/iterations", iters.data(), {k}, 0);
    f.write("chunks/error", err.data(), {k}, 0);
    f.write("chunks/converged", conv.data(), {k}, 0);
    f.write("chunks/epsilon", eps.data(), {k}, 0);
    for (const auto& [key, value] : s.settings) {
      if (const auto* str = std::get_if<std::string>(&value)) f.set_attribute("/", key, *str);
      else f.set_attribute("/", key, std::get<double>(value));
    }
    f.set_attribute("/", "source_rows", s.source_rows);
    f.set_attribute("/", "target_rows", s.target_rows);
    f.set_attribute("/", "source_hash", s.source_hash);
    f.set_attribute("/", "target_hash", s.target_hash);
    f.set_attribute("/", "otdf_version", std::string(otdf::version_string));
    f.set_attribute("/", "build_info", build_info_line());
  });
}

inline ScoreFile read_score_hdf5(const std::filesystem::path& path) {
  const h5::File f(path, h5::File::Mode::read);
  ScoreFile s;
  const auto shape = f.shape("cost");
  if (shape.size() != 1) throw DataError("'" + path.string() + "': dataset 'cost' must be 1-D");
  const auto cost = f.read<double>("cost");
  s.cost = Eigen::Map<const Eigen::VectorXd>(cost.data(), static_cast<Eigen::Index>(cost.size()));
  for (const char* key : {"source_rows", "source_hash"})
    if (!f.has_attribute("/", key))
      throw DataError("'" + path.string() + "': missing attribute '" + std::string(key) +
                      "' (not a score file written by otdf score?)");
  s.source_rows = f.attribute_number<std::int64_t>("/", "source_rows");
  s.source_hash = f.attribute_string("/", "source_hash");
  if (f.has_attribute("/", "target_rows")) s.target_rows = f.attribute_number<std::int64_t>("/", "target_rows");
  if (f.has_attribute("/", "target_hash")) s.target_hash = f.attribute_string("/", "target_hash");
  if (f.has_attribute("/", "otdf_version")) s.version = f.attribute_string("/", "otdf_version");
  for (const char* key : {"rule", "next_obs"})  // the settings training checks (check_scores_match)
    if (f.has_attribute("/", key)) s.settings[key] = f.attribute_string("/", key);
  if (s.cost.size() != s.source_rows)
    throw DataError("'" + path.string() + "': 'cost' has " + std::to_string(s.cost.size()) +
                    " rows but source_rows = " + std::to_string(s.source_rows));
  if (f.has("chunks/rows")) {
    const auto begin = f.read<std::int64_t>("chunks/begin"), rows = f.read<std::int64_t>("chunks/rows");
    const auto iters = f.read<std::int64_t>("chunks/iterations"), conv = f.read<std::int64_t>("chunks/converged");
    const auto err = f.read<double>("chunks/error"), eps = f.read<double>("chunks/epsilon");
    // Every chunks/* array has one entry per solve: a shorter one was read out of bounds.
    const std::pair<const char*, std::size_t> lengths[] = {{"begin", begin.size()}, {"iterations", iters.size()},
                                                           {"converged", conv.size()}, {"error", err.size()},
                                                           {"epsilon", eps.size()}};
    for (const auto& [key, len] : lengths)
      if (len != rows.size())
        throw DataError("'" + path.string() + "': 'chunks/" + key + "' has " + std::to_string(len) +
                        " entries but 'chunks/rows' has " + std::to_string(rows.size()));
    for (std::size_t i = 0; i < rows.size(); ++i)
      s.chunks.push_back({begin[i], rows[i], iters[i], err[i], conv[i] != 0, eps[i]});
  }
  return s;
}


// ---- NumPy forms -----------------------------------------------------------------------------
inline void write_score_npz(const ScoreFile& s, const std::filesystem::path& path) {
  npy::Archive z;
  const std::size_t k = s.chunks.size();
  z["cost"] = npy::make_array(s.cost.data(), {static_cast<std::size_t>(s.cost.size())});
  std::vector<std::int64_t> begin(k), rows(k), iters(k), conv(k);
  std::vector<double> err(k), eps(k);
  for (std::size_t i = 0; i < k; ++i) {
    const auto& c = s.chunks[i];
    begin[i] = c.begin, rows[i] = c.rows, iters[i] = c.iterations, conv[i] = c.converged;
    err[i] = c.error, eps[i] = c.epsilon;
  }
  z["chunks/begin"] = npy::make_array(begin.data(), {k});
  z["chunks/rows"] = npy::make_array(rows.data(), {k});
  z["chunks/iterations"] = npy::make_array(iters.data(), {k});
  z["chunks/error"] = npy::make_array(err.data(), {k});
  z["chunks/converged"] = npy::make_array(conv.data(), {k});
  z["chunks/epsilon"] = npy::make_array(eps.data(), {k});
  for (const auto& [key, value] : s.settings) {
    if (const auto* str = std::get_if<std::string>(&value)) z["settings/" + key] = npy::make_text(*str);
    else z["settings/" + key] = npy::make_array(&std::get<double>(value), {});
  }
  z["source_rows"] = npy::make_array(&s.source_rows, {});
  z["target_rows"] = npy::make_array(&s.target_rows, {});
  z["source_hash"] = npy::make_text(s.source_hash);
  z["target_hash"] = npy::make_text(s.target_hash);
  z["otdf_version"] = npy::make_text(otdf::version_string);
  z["build_info"] = npy::make_text(build_info_line());
  npy::save_npz(z, path, /*compress=*/true);
}

inline ScoreFile read_score_npz(const std::filesystem::path& path) {
  const npy::Archive z = npy::load_npz(path);
  const std::string file = "'" + path.string() + "'";
  auto get = [&](const std::string& key) -> const npy::Array& { return npy::member(z, key, path); };
  auto one = [&](const std::string& key) {
    const auto v = get(key).values<std::int64_t>(file + ": array '" + key + "'");
    if (v.size() != 1) throw DataError(file + ": array '" + key + "' must hold one value");
    return v[0];
  };
  ScoreFile s;
  const npy::Array& cost = get("cost");
  if (cost.shape.size() != 1) throw DataError(file + ": array 'cost' must be 1-D");
  const auto c = cost.values<double>(file + ": array 'cost'");
  s.cost = Eigen::Map<const Eigen::VectorXd>(c.data(), static_cast<Eigen::Index>(c.size()));
  s.source_rows = one("source_rows");
  s.source_hash = get("source_hash").text(file + ": array 'source_hash'");
  if (z.count("target_rows")) s.target_rows = one("target_rows");
  if (z.count("target_hash")) s.target_hash = z.at("target_hash").text(file + ": array 'target_hash'");
  if (z.count("otdf_version")) s.version = z.at("otdf_version").text(file + ": array 'otdf_version'");
  for (const std::string key : {"rule", "next_obs"})
    if (z.count("settings/" + key)) s.settings[key] = z.at("settings/" + key).text(file + ": array 'settings/" + key + "'");
  if (s.cost.size() != s.source_rows)
    throw DataError(file + ": 'cost' has " + std::to_string(s.cost.size()) + " rows but source_rows = " +
                    std::to_string(s.source_rows));
  return s;
}

// Score files by extension: .npz (NumPy, full provenance), .npy (the scores alone), else HDF5.
inline void write_score_file(const ScoreFile& s, const std::filesystem::path& path) {
  if (npy::is_npz(path)) write_score_npz(s, path);
  else if (npy::is_npy(path)) npy::save_npy(npy::make_array(s.cost.data(), {static_cast<std::size_t>(s.cost.size())}), path);
  else write_score_hdf5(s, path);
}
inline ScoreFile read_score_file(const std::filesystem::path& path) {
  if (npy::is_npz(path)) return read_score_npz(path);
  if (npy::is_npy(path))
    throw DataError("'" + path.string() + "': a .npy file holds the scores alone, without the content hash of the "
                    "source data they belong to");
  return read_score_hdf5(path);
}

// True when the file carries the source rows and content hash of otdf score (else only its
// 'cost' can be read: read_foreign_cost).
inline bool has_score_provenance(const std::filesystem::path& path) {
  try {
    if (npy::is_npy(path)) return false;
    if (npy::is_npz(path)) return npy::load_npz(path).count("source_hash") > 0;
    const h5::File f(path, h5::File::Mode::read);
    return f.has_attribute("/", "source_hash");
  } catch (const Error&) {
    return false;
  }
}

// The 'cost' array of any score file, otdf's or foreign: shape (N,) or (N, 1), as float64.
inline Eigen::VectorXd read_foreign_cost(const std::filesystem::path& path) {
  const std::string file = "'" + path.string() + "'";
  std::vector<std::size_t> shape;
  std::vector<double> v;
  if (npy::is_npy(path) || npy::is_npz(path)) {
    const npy::Archive z = npy::is_npz(path) ? npy::load_npz(path) : npy::Archive{{"cost", npy::load_npy(path)}};
    const npy::Array& a = npy::member(z, "cost", path);
    shape = a.shape;
    v = a.values<double>(file + ": array 'cost'");
  } else {
    const h5::File f(path, h5::File::Mode::read);
    if (!f.has("cost")) throw DataError(file + ": no dataset 'cost' (the official make_otdf_cost.py writes one)");
    shape = f.shape("cost");
    v = f.read<double>("cost");
  }
  if (!(shape.size() == 1 || (shape.size() == 2 && shape[1] == 1)))
    throw DataError(file + ": 'cost' must have shape (N,) or (N, 1), one score per source transition");
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// True when `path` is a score file written by otdf score (what an output may replace).
inline bool is_score_file(const std::filesystem::path& path) {
  try {
    if (npy::is_npy(path)) return npy::load_npy(path).shape.size() == 1;
    if (npy::is_npz(path)) return npy::load_npz(path).count("source_hash") > 0;
    const h5::File f(path, h5::File::Mode::read);
    return f.has("cost") && f.has_attribute("/", "source_hash");
  } catch (const Error&) {
    return false;
  }
}

// Besides the source data, what scores may be required to match: the target data they were
// computed against and the scoring rule ("otdf" / "uotdf"). Empty fields are not checked.
struct ScoreTarget {
  std::optional<std::int64_t> rows;
  std::string hash;
  std::string rule;
  std::string next_obs;  // the reading of the data (data::TransitionsPlan name)
};

// Refuses scores computed for other source data (row count and feature hash must match), and
// for another target or rule where `target` names them.
inline void check_scores_match(const ScoreFile& s, std::int64_t rows, const std::string& hash,
                               const std::string& score_path, const ScoreTarget& target = {}) {
  const std::string file = "score file '" + score_path + "'";
  const auto setting = [&](const char* key) -> const std::string* {
    const auto it = s.settings.find(key);
    return it == s.settings.end() ? nullptr : std::get_if<std::string>(&it->second);
  };
  // First: another reading of the same files is why rows and hashes differ.
  if (const std::string* n = setting("next_obs"); n && !target.next_obs.empty() && *n != target.next_obs)
    throw DataError(file + " was computed with next_obs '" + *n + "', but the data are read with next_obs '" +
                    target.next_obs + "' (otdf score --next-obs " + target.next_obs + ")");
  if (s.source_rows != rows)
    throw DataError(file + " was computed for " + std::to_string(s.source_rows) +
                    " source rows, but the source dataset has " + std::to_string(rows));
  if (s.source_hash != hash)
    throw DataError(file + " was computed for other source data (content hash " + s.source_hash +
                    ", this source has " + hash + ")");
  if (target.rows && s.target_rows != 0 && s.target_rows != *target.rows)  // 0: a file without target_rows
    throw DataError(file + " was computed against " + std::to_string(s.target_rows) +
                    " target rows, but the target dataset has " + std::to_string(*target.rows));
  if (!target.hash.empty() && !s.target_hash.empty() && s.target_hash != target.hash)
    throw DataError(file + " was computed against other target data (content hash " + s.target_hash +
                    ", this target has " + target.hash + ")");
  if (!target.rule.empty()) {
    const std::string* rule = setting("rule");
    if (rule && *rule != target.rule)
      throw DataError(file + " holds '" + *rule + "' scores, but '" + target.rule + "' scores are needed (otdf score --rule " +
                      target.rule + ")");
  }
}

}  // namespace otdf::data
