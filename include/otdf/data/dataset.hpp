#pragma once
// In-memory transition dataset in the D4RL layout, held in xtensor arrays (row = transition),
// with zero-copy Eigen views for the math. The only header of the library that includes
// xtensor: everything above data/ takes a data::TransitionView (data/transitions.hpp).
#include "otdf/core/eigen.hpp"
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>
#include <xtensor/xtensor.hpp>

#include "otdf/core/error.hpp"
#include "otdf/data/transitions.hpp"

namespace otdf::data {

// A dataset or attribute of the file that is not one of the transition arrays (D4RL's
// infos/*, metadata/*, ...). Kept verbatim so a load/save round trip loses nothing.
struct ExtraArray {
  enum class Kind { float32, float64, int64, boolean, string };
  Kind kind = Kind::float64;
  std::vector<std::size_t> shape;  // empty = scalar
  std::vector<double> numbers;     // row-major values for numeric kinds (integers: |v| <= 2^53, exact)
  std::string text;                // value for Kind::string (scalar strings only)
};

// Integers of an extra array, which `numbers` holds exactly only up to 2^53 in magnitude:
// a reader refuses larger ones rather than round them (a load/save would change them).
inline constexpr std::int64_t kMaxExactInteger = std::int64_t(1) << 53;
template <class I>
void require_exact_integers(const std::vector<I>& values, const std::string& where) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    const bool exact = std::is_signed_v<I> ? values[i] >= -static_cast<I>(kMaxExactInteger) &&
                                                 values[i] <= static_cast<I>(kMaxExactInteger)
                                           : values[i] <= static_cast<I>(kMaxExactInteger);
    if (!exact)
      throw DataError(where + " element " + std::to_string(i) + " is the integer " + std::to_string(values[i]) +
                      ", beyond 2^53: it would not be kept exactly");
  }
}

struct TransitionDataset {
  xt::xtensor<float, 2> observations;       // (N, obs_dim)
  xt::xtensor<float, 2> actions;            // (N, act_dim)
  xt::xtensor<float, 1> rewards;            // (N,)
  xt::xtensor<float, 2> next_observations;  // (N, obs_dim)
  xt::xtensor<float, 1> terminals;          // (N,) 0 or 1
  std::optional<xt::xtensor<float, 1>> timeouts;  // (N,) 0 or 1, when the file has them

  std::map<std::string, ExtraArray> extras;           // other datasets, keyed by HDF5 path ("infos/qpos")
  std::map<std::string, ExtraArray> root_attributes;  // attributes of "/"

  [[nodiscard]] std::size_t size() const { return observations.shape(0); }
  [[nodiscard]] std::size_t obs_dim() const { return observations.shape(1); }
  [[nodiscard]] std::size_t act_dim() const { return actions.shape(1); }

  [[nodiscard]] ConstMatrixMap<float> obs() const { return view(observations); }
  [[nodiscard]] ConstMatrixMap<float> act() const { return view(actions); }
  [[nodiscard]] ConstMatrixMap<float> next_obs() const { return view(next_observations); }
  // The arrays as a TransitionView (no copy).
  [[nodiscard]] TransitionView view() const { return {obs(), act(), rew(), next_obs(), term()}; }
  operator TransitionView() const { return view(); }  // NOLINT: a dataset is usable wherever a view is
  [[nodiscard]] ConstVectorMap<float> rew() const { return {rewards.data(), static_cast<Eigen::Index>(rewards.size())}; }
  [[nodiscard]] ConstVectorMap<float> term() const { return {terminals.data(), static_cast<Eigen::Index>(terminals.size())}; }

  // Throws DataError naming `where` and the array when shapes disagree.
  void check_shapes(const std::string& where = "dataset") const {
    view().check_shapes(where);
    if (timeouts && timeouts->size() != size())
      throw DataError(where + ": 'timeouts' has " + std::to_string(timeouts->size()) + " rows, expected " +
                      std::to_string(size()));
  }

 private:
  static ConstMatrixMap<float> view(const xt::xtensor<float, 2>& a) {
    return {a.data(), static_cast<Eigen::Index>(a.shape(0)), static_cast<Eigen::Index>(a.shape(1))};
  }
};

}  // namespace otdf::data
