#pragma once
// Shared pre-training loop of the behavior models: minibatches drawn uniformly with
// replacement (one rng.below(N) per row), one model step per batch.
#include <algorithm>
#include <string>

#include "otdf/core/error.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/core/random.hpp"
#include "otdf/behavior/concepts.hpp"

namespace otdf::behavior::detail {

template <class T, class Step>
FitResult fit_loop(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng& rng,
                   const FitConfig& cfg, RowMatrix<T>& batch_s, RowMatrix<T>& batch_a, const std::string& label,
                   Step&& step) {
  otdf::detail::require(states.rows() == actions.rows() && states.rows() > 0,
                        label + ".fit: states and actions need the same, positive number of rows");
  otdf::detail::require(cfg.steps >= 0 && cfg.batch > 0 && cfg.lr > 0, label + ".fit: invalid FitConfig");
  otdf::ensure_shape(batch_s, cfg.batch, states.cols());
  otdf::ensure_shape(batch_a, cfg.batch, actions.cols());
  const auto n = static_cast<std::uint64_t>(states.rows());
  const long long tail = std::min<long long>(100, cfg.steps);
  double tail_sum = 0;
  Progress progress(label + " pre-training", cfg.steps, cfg.progress);
  for (long long t = 0; t < cfg.steps; ++t) {
    for (Eigen::Index r = 0; r < cfg.batch; ++r) {
      const auto i = static_cast<Eigen::Index>(rng.below(n));
      batch_s.row(r) = states.row(i);
      batch_a.row(r) = actions.row(i);
    }
    const double loss = static_cast<double>(step(batch_s, batch_a));
    if (t >= cfg.steps - tail) tail_sum += loss;
    if (cfg.on_step) cfg.on_step(t, loss);
    progress.update(t + 1);
  }
  progress.finish();
  return {tail ? tail_sum / static_cast<double>(tail) : 0.0, cfg.steps};
}

}  // namespace otdf::behavior::detail
