#pragma once
// OT scores for training, refused when they belong to other data: the score file's row count
// and content hash must match the source transitions as the agent builds them (and, where the
// caller names them, the target transitions and the scoring rule).
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "otdf/data/features.hpp"
#include "otdf/data/score_file.hpp"

namespace otdf::algo {

// The score of every source transition (features [s, a, s'] under `mode`), after checking
// that the file was computed for exactly this data and every score is finite. Throws
// DataError otherwise.
// The hash covers the source features, not the scores: a NaN written into 'cost' afterwards
// would otherwise reach the sampling weights and make every loss NaN.
inline std::vector<double> finite_scores(const Eigen::VectorXd& cost, const std::filesystem::path& path) {
  for (Eigen::Index i = 0; i < cost.size(); ++i)
    if (!std::isfinite(cost[i]))
      throw DataError("score file '" + path.string() + "': 'cost' row " + std::to_string(i) + " is " +
                      (std::isnan(cost[i]) ? "NaN" : "infinite") + " (scores must be finite)");
  return {cost.data(), cost.data() + cost.size()};
}

// UOTDF's scores are plan marginals over their mean (so they average 1 and the threshold 1
// keeps the above-average rows). UOTDF's own solver writes the raw marginals (about 1/n each)
// and its training divides by the mean when it loads them; a foreign file is treated the same
// (dividing scores that already average 1 changes nothing).
inline void mean_normalize_uotdf(std::vector<double>& scores, const std::string& file,
                                 const std::function<void(const std::string&)>& warn) {
  double sum = 0;
  for (double s : scores) sum += s;
  const double mean = sum / static_cast<double>(scores.size());
  if (!(mean > 0) || !std::isfinite(mean))
    throw DataError(file + ": UOTDF scores must have a positive mean (plan marginals), got " + std::to_string(mean));
  for (double& s : scores) s /= mean;
  if (warn && std::abs(mean - 1.0) > 1e-6)
    warn(file + ": divided by its mean " + std::to_string(mean) + " as UOTDF's training does (algo uotdf)");
}

// `target`: also the target data and rule the scores must have been computed for.
inline std::vector<double> load_checked_scores(const std::filesystem::path& path, const data::TransitionView& source,
                                               data::NextObs mode = data::NextObs::stored,
                                               const data::ScoreTarget& target = {}) {
  const data::ScoreFile s = data::read_score_file(path);
  const auto features = data::transition_features(source, mode);
  data::check_scores_match(s, features.rows(), data::feature_hash(features), path.string(), target);
  return finite_scores(s.cost, path);
}

// The flag that lets training use a score file without otdf's provenance (an official
// make_otdf_cost.py file, a .npy, an .npz without source_hash).
inline constexpr const char* accept_foreign_flag = "--accept-foreign-scores";

// Scores for training from any score file. A file with otdf's provenance is checked fully
// (load_checked_scores). Without `accept_foreign` any other file is refused as before (a
// damaged file with its own error; one that holds scores but no provenance with DataError
// naming the flag). With it, only the row count (and finiteness) of its 'cost' can be
// checked, and `warn` says so.
inline std::vector<double> load_training_scores(const std::filesystem::path& path, const data::TransitionView& source,
                                                data::NextObs mode, bool accept_foreign,
                                                const std::function<void(const std::string&)>& warn,
                                                const data::ScoreTarget& target = {}) {
  const std::string file = "score file '" + path.string() + "'";
  const std::string hint = std::string("; a score file without otdf's provenance (the official make_otdf_cost.py "
                                       "output, a .npy, an .npz without source_hash) cannot be checked against the "
                                       "source data: pass ") + accept_foreign_flag +
                           " to use it anyway (only its row count is checked)";
  if (!accept_foreign) {
    if (data::npy::is_npy(path)) throw DataError(file + " is a .npy: it holds the scores alone" + hint);
    try {
      return load_checked_scores(path, source, mode, target);
    } catch (const DataError& e) {
      bool has_cost = false;
      try {
        (void)data::read_foreign_cost(path);
        has_cost = true;
      } catch (const Error&) {
      }
      if (has_cost && !data::has_score_provenance(path)) throw DataError(std::string(e.what()) + hint);
      throw;
    }
  }
  if (data::has_score_provenance(path)) return load_checked_scores(path, source, mode, target);
  const Eigen::VectorXd cost = data::read_foreign_cost(path);
  const auto rows = static_cast<Eigen::Index>(data::feature_rows(source, mode));
  if (cost.size() != rows)
    throw DataError(file + " has " + std::to_string(cost.size()) + " scores but the source dataset has " +
                    std::to_string(rows) + " transitions");
  if (warn)
    warn(file + " is a foreign score file: only its row count (" + std::to_string(rows) +
         ") could be checked; its rows must be in the order of d4rl.qlearning_dataset of this source file and "
         "computed from the same data (" + std::string(accept_foreign_flag) + ")");
  std::vector<double> scores = finite_scores(cost, path);
  if (target.rule == "uotdf") mean_normalize_uotdf(scores, file, warn);
  return scores;
}

}  // namespace otdf::algo
