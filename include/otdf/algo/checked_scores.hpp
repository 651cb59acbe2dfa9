#pragma once
// OT scores for training, refused when they belong to other source data: the score file's
// row count and content hash must match the source transitions as the agent builds them.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "otdf/data/features.hpp"
#include "otdf/data/score_file.hpp"

namespace otdf::algo {

// The score of every source transition (features [s, a, s'] under `mode`), after checking
// that the file was computed for exactly this data and every score is finite. Throws
// DataError otherwise.
inline std::vector<double> load_checked_scores(const std::filesystem::path& path, const data::TransitionView& source,
                                               data::NextObs mode = data::NextObs::stored) {
  const data::ScoreFile s = data::read_score_file(path);
  const auto features = data::transition_features(source, mode);
  data::check_scores_match(s, features.rows(), data::feature_hash(features), path.string());
  // The hash covers the source features, not the scores: a NaN written into 'cost' afterwards
  // would otherwise reach the sampling weights and make every loss NaN.
  for (Eigen::Index i = 0; i < s.cost.size(); ++i)
    if (!std::isfinite(s.cost[i]))
      throw DataError("score file '" + path.string() + "': 'cost' row " + std::to_string(i) + " is " +
                      (std::isnan(s.cost[i]) ? "NaN" : "infinite") + " (scores must be finite)");
  return {s.cost.data(), s.cost.data() + s.cost.size()};
}

}  // namespace otdf::algo
