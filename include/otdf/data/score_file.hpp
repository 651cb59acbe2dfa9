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
#include "otdf/core/eigen.hpp"
#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/build_info.hpp"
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

inline void write_score_file(const ScoreFile& s, const std::filesystem::path& path) {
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

inline ScoreFile read_score_file(const std::filesystem::path& path) {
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

// True when `path` is a score file written by otdf score (what an output may replace).
inline bool is_score_file(const std::filesystem::path& path) {
  try {
    const h5::File f(path, h5::File::Mode::read);
    return f.has("cost") && f.has_attribute("/", "source_hash");
  } catch (const Error&) {
    return false;
  }
}

// Refuses scores computed for other source data: row count and feature hash must match.
inline void check_scores_match(const ScoreFile& s, std::int64_t rows, const std::string& hash,
                               const std::string& score_path) {
  if (s.source_rows != rows)
    throw DataError("score file '" + score_path + "' was computed for " + std::to_string(s.source_rows) +
                    " source rows, but the source dataset has " + std::to_string(rows));
  if (s.source_hash != hash)
    throw DataError("score file '" + score_path + "' was computed for other source data (content hash " +
                    s.source_hash + ", this source has " + hash + ")");
}

}  // namespace otdf::data
