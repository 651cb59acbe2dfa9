#pragma once
// In-memory transition dataset in the D4RL layout, held in xtensor arrays (row = transition),
// with zero-copy Eigen views for the math.
#include <Eigen/Core>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>
#include <xtensor/xtensor.hpp>

#include "otdf/core/error.hpp"

namespace otdf::data {

template <class T>
using RowMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using ConstMatrixMap = Eigen::Map<const RowMatrix<T>>;
template <class T>
using MatrixMap = Eigen::Map<RowMatrix<T>>;
template <class T>
using ConstVectorMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>;

// A dataset or attribute of the file that is not one of the transition arrays (D4RL's
// infos/*, metadata/*, ...). Kept verbatim so a load/save round trip loses nothing.
struct ExtraArray {
  enum class Kind { float32, float64, int64, boolean, string };
  Kind kind = Kind::float64;
  std::vector<std::size_t> shape;  // empty = scalar
  std::vector<double> numbers;     // row-major values for numeric kinds
  std::string text;                // value for Kind::string (scalar strings only)
};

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
  [[nodiscard]] ConstVectorMap<float> rew() const { return {rewards.data(), static_cast<Eigen::Index>(rewards.size())}; }
  [[nodiscard]] ConstVectorMap<float> term() const { return {terminals.data(), static_cast<Eigen::Index>(terminals.size())}; }

  // Throws DataError naming the array when shapes disagree.
  void check_shapes(const std::string& where = "dataset") const {
    const std::size_t n = observations.shape(0);
    auto need = [&](bool ok, const std::string& what) {
      if (!ok) throw DataError(where + ": " + what);
    };
    need(n > 0, "'observations' is empty");
    need(actions.shape(0) == n, "'actions' has " + std::to_string(actions.shape(0)) + " rows, 'observations' has " + std::to_string(n));
    need(next_observations.shape(0) == n && next_observations.shape(1) == observations.shape(1),
         "'next_observations' shape does not match 'observations'");
    need(rewards.size() == n, "'rewards' has " + std::to_string(rewards.size()) + " rows, expected " + std::to_string(n));
    need(terminals.size() == n, "'terminals' has " + std::to_string(terminals.size()) + " rows, expected " + std::to_string(n));
    if (timeouts) need(timeouts->size() == n, "'timeouts' has " + std::to_string(timeouts->size()) + " rows, expected " + std::to_string(n));
  }

 private:
  static ConstMatrixMap<float> view(const xt::xtensor<float, 2>& a) {
    return {a.data(), static_cast<Eigen::Index>(a.shape(0)), static_cast<Eigen::Index>(a.shape(1))};
  }
};

}  // namespace otdf::data
