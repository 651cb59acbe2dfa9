#pragma once
// A read-only view of D4RL transition arrays (row = transition) over memory someone else
// owns: what the math layers (features, rl buffers, replay) take, so they never see the
// xtensor storage of data::TransitionDataset. A TransitionDataset converts to it implicitly;
// so can any user storage (numpy buffers, mmapped files) without a copy.
#include <cstddef>
#include <string>

#include "otdf/core/eigen.hpp"
#include "otdf/core/error.hpp"

namespace otdf::data {

struct TransitionView {
  ConstMatrixMap<float> observations;       // (N, obs_dim)
  ConstMatrixMap<float> actions;            // (N, act_dim)
  ConstVectorMap<float> rewards;            // (N)
  ConstMatrixMap<float> next_observations;  // (N, obs_dim)
  ConstVectorMap<float> terminals;          // (N) 0 or 1

  // Views of row-major float arrays (no copy, no check: see check_shapes).
  TransitionView(ConstMatrixMap<float> obs, ConstMatrixMap<float> act, ConstVectorMap<float> rew,
                 ConstMatrixMap<float> next, ConstVectorMap<float> term)
      : observations(obs), actions(act), rewards(rew), next_observations(next), terminals(term) {}

  // Throws DataError naming `where` and the array when shapes disagree.
  void check_shapes(const std::string& where = "dataset") const {
    const Index n = observations.rows();
    auto need = [&](bool ok, const std::string& what) {
      if (!ok) throw DataError(where + ": " + what);
    };
    need(n > 0, "'observations' is empty");
    need(actions.rows() == n, "'actions' has " + std::to_string(actions.rows()) + " rows, 'observations' has " + std::to_string(n));
    need(next_observations.rows() == n && next_observations.cols() == observations.cols(),
         "'next_observations' shape does not match 'observations'");
    need(rewards.size() == n, "'rewards' has " + std::to_string(rewards.size()) + " rows, expected " + std::to_string(n));
    need(terminals.size() == n, "'terminals' has " + std::to_string(terminals.size()) + " rows, expected " + std::to_string(n));
  }

  [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(observations.rows()); }
  [[nodiscard]] std::size_t obs_dim() const { return static_cast<std::size_t>(observations.cols()); }
  [[nodiscard]] std::size_t act_dim() const { return static_cast<std::size_t>(actions.cols()); }
  [[nodiscard]] const ConstMatrixMap<float>& obs() const { return observations; }
  [[nodiscard]] const ConstMatrixMap<float>& act() const { return actions; }
  [[nodiscard]] const ConstMatrixMap<float>& next_obs() const { return next_observations; }
  [[nodiscard]] const ConstVectorMap<float>& rew() const { return rewards; }
  [[nodiscard]] const ConstVectorMap<float>& term() const { return terminals; }
};

}  // namespace otdf::data
