#pragma once
// Whether a dataset's rows follow its episodes. The readings that take s' = observations[i+1]
// (d4rl.qlearning_dataset, the official target loader: next_obs `official`, `qlearning`,
// `shifted`) pair states of different episodes when the rows are shuffled or subsampled, and
// nothing else would say so. A file that stores next_observations tells: inside an episode
// (a row that is not terminal, not a time limit and not the last) it must store
// observations[i+1].
#include <cmath>
#include <cstddef>
#include <string>

#include "otdf/core/error.hpp"
#include "otdf/data/transitions.hpp"

namespace otdf::data {

struct EpisodeOrder {
  std::size_t inside = 0;      // rows inside an episode
  std::size_t mismatched = 0;  // of those, rows whose next_observation is not observations[i+1]
  std::size_t first = 0;       // the first such row (when mismatched > 0)

  // Up to 10 % of the rows may differ: files without a timeouts key end their time-limited
  // episodes unflagged (0.1 % of the rows for 1000-step episodes, 10 % for 10-step ones);
  // shuffled or subsampled rows differ in nearly every row.
  [[nodiscard]] bool in_order() const { return mismatched * 10 <= inside; }
};

// float32 values of one state written twice agree exactly; 1e-5 relative leaves room for a
// writer that recomputed them in another precision.
inline bool same_state(const ConstMatrixMap<float>& a, Index i, const ConstMatrixMap<float>& b, Index j) {
  for (Index c = 0; c < a.cols(); ++c)
    if (!(std::abs(a(i, c) - b(j, c)) <= 1e-5f * (1.0f + std::abs(b(j, c))))) return false;
  return true;
}

// `timeouts`: the dataset's time-limit flags (N values), or nullptr when it has none.
inline EpisodeOrder episode_order(const TransitionView& d, const float* timeouts) {
  EpisodeOrder r;
  const auto n = static_cast<Index>(d.size());
  for (Index i = 0; i + 1 < n; ++i) {
    if (d.terminals(i) != 0.0f || (timeouts != nullptr && timeouts[i] != 0.0f)) continue;
    ++r.inside;
    if (same_state(d.next_observations, i, d.observations, i + 1)) continue;
    if (r.mismatched++ == 0) r.first = static_cast<std::size_t>(i);
  }
  return r;
}

inline constexpr const char* kStoredReadingAdvice = "use next_obs: stored (otdf score --next-obs stored)";

// Throws DataError naming `where` (the file) when its rows are not in episode order; `advice`
// says how to read them as they are, in the caller's terms.
inline void require_episode_order(const TransitionView& d, const float* timeouts, const std::string& where,
                                  const std::string& advice = kStoredReadingAdvice) {
  const EpisodeOrder r = episode_order(d, timeouts);
  if (r.in_order()) return;
  throw DataError(where + ": next_observations[i] is not observations[i+1] in " + std::to_string(r.mismatched) +
                  " of " + std::to_string(r.inside) + " rows inside episodes (first at row " + std::to_string(r.first) +
                  "): the rows are not in episode order (shuffled or subsampled?), so s' = observations[i+1] "
                  "(next_obs official, the default, or qlearning / shifted) would pair states of different "
                  "episodes; " + advice + " to take the stored next_observations");
}

}  // namespace otdf::data
