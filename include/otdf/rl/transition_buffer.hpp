#pragma once
// Transition buffers and the weighted mixed batch every backbone trains on.
//  * TransitionBuffer: (s, a, r, s', not_done) rows copied from a data::TransitionView (any TransitionDataset converts), with s'
//    either the stored next_observations or the official target loader's observations[i+1];
//    optional CORL state normalization (s - mean) / (std + 1e-3).
//  * MixedBatch: {s, a, r, s', not_done, w}; w multiplies each sample's critic loss.
//  * sample_rows / gather_rows: uniform sampling with replacement through an explicit Rng
//    (one rng.below(N) per row, as numpy's randint) and a copy of the chosen rows.
// Workspaces keep their allocation between steps: a loop with fixed batch sizes allocates
// nothing after its first step.
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/transitions.hpp"
#include "otdf/data/features.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::rl {

template <class T = float>
struct MixedBatch {
  RowMatrix<T> states, actions, next_states;
  Vector<T> rewards, not_done, weights;

  [[nodiscard]] Index rows() const { return states.rows(); }
  // Every member has rows() rows (weights: rows() or none) of the given widths; else an
  // InvalidArgument naming `who` and the member.
  void check(Index state_dim, Index action_dim, const std::string& who) const {
    const Index n = rows();
    const auto need = [&](bool ok, const char* what) {
      if (!ok) throw InvalidArgument(who + ": batch member '" + what + "' does not fit " + std::to_string(n) + " rows");
    };
    need(n > 0 && states.cols() == state_dim, "states");
    need(actions.rows() == n && actions.cols() == action_dim, "actions");
    need(next_states.rows() == n && next_states.cols() == state_dim, "next_states");
    need(rewards.size() == n, "rewards");
    need(not_done.size() == n, "not_done");
    need(weights.size() == 0 || weights.size() == n, "weights");
  }
  void resize(Index rows, Index state_dim, Index action_dim) {
    otdf::ensure_shape(states, rows, state_dim);
    otdf::ensure_shape(actions, rows, action_dim);
    otdf::ensure_shape(next_states, rows, state_dim);
    otdf::ensure_shape(rewards, rows, 1);
    otdf::ensure_shape(not_done, rows, 1);
    otdf::ensure_shape(weights, rows, 1);
  }
};

// Per-dimension state statistics; std gets CORL's + 1e-3 when it is used to normalize.
template <class T = float>
struct StateNormalizer {
  otdf::RowVector<T> mean, std;
  [[nodiscard]] bool active() const { return mean.size() > 0; }
  // In place on the rows of x.
  template <class Derived>
  void apply(Eigen::MatrixBase<Derived>& x) const {
    if (!active()) return;
    x = ((x.array().rowwise() - mean.array()).rowwise() / std.array()).matrix();
  }
};

template <class T = float>
class TransitionBuffer {
 public:
  TransitionBuffer() = default;
  TransitionBuffer(const data::TransitionView& d, data::NextObs mode = data::NextObs::stored,
                   const std::string& name = "dataset") {
    d.check_shapes(name);
    const auto n = static_cast<Index>(data::feature_rows(d, mode));
    if (n == 0) throw DataError(name + ": too few rows for the '" + data::to_string(mode) + "' transitions");
    states_ = d.obs().topRows(n).template cast<T>();
    actions_ = d.act().topRows(n).template cast<T>();
    rewards_ = d.rew().head(n).template cast<T>();
    not_done_ = (T(1) - d.term().head(n).template cast<T>().array()).matrix();
    if (mode == data::NextObs::stored) next_states_ = d.next_obs().template cast<T>();
    else next_states_ = d.obs().bottomRows(n).template cast<T>();
  }

  [[nodiscard]] Index size() const { return states_.rows(); }
  [[nodiscard]] Index state_dim() const { return states_.cols(); }
  [[nodiscard]] Index action_dim() const { return actions_.cols(); }
  [[nodiscard]] const RowMatrix<T>& states() const { return states_; }
  [[nodiscard]] const RowMatrix<T>& actions() const { return actions_; }
  [[nodiscard]] const RowMatrix<T>& next_states() const { return next_states_; }
  [[nodiscard]] const Vector<T>& rewards() const { return rewards_; }
  [[nodiscard]] const Vector<T>& not_done() const { return not_done_; }

  // Normalizes s and s' in place.
  void normalize(const StateNormalizer<T>& norm) {
    norm.apply(states_);
    norm.apply(next_states_);
  }

  // Copies rows[i] into batch row offset + i with weight weights[i] (1 when weights is empty).
  void gather(std::span<const Index> rows, std::span<const double> weights, MixedBatch<T>& out, Index offset) const {
    detail::require(weights.empty() || weights.size() == rows.size(), "gather: one weight per row");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Index r = rows[i], o = offset + static_cast<Index>(i);
      out.states.row(o) = states_.row(r);
      out.actions.row(o) = actions_.row(r);
      out.next_states.row(o) = next_states_.row(r);
      out.rewards[o] = rewards_[r];
      out.not_done[o] = not_done_[r];
      out.weights[o] = weights.empty() ? T(1) : static_cast<T>(weights[i]);
    }
  }

 private:
  RowMatrix<T> states_, actions_, next_states_;
  Vector<T> rewards_, not_done_;
};

// n row indices uniform in [0, size) with replacement.
inline void sample_rows(Rng& rng, Index size, Index n, std::vector<Index>& out) {
  detail::require(size > 0, "sample_rows: empty buffer");
  out.resize(static_cast<std::size_t>(n));
  for (auto& i : out) i = static_cast<Index>(rng.below(static_cast<std::uint64_t>(size)));
}

// Mean and std (population, as numpy) over the observations of several buffers; std + eps.
template <class T>
StateNormalizer<T> state_statistics(std::span<const TransitionBuffer<T>* const> buffers, double eps = 1e-3) {
  detail::require(!buffers.empty(), "state_statistics: no buffers");
  const Index d = buffers.front()->state_dim();
  Eigen::Array<double, 1, Eigen::Dynamic> sum = Eigen::Array<double, 1, Eigen::Dynamic>::Zero(d), sq = sum;
  double n = 0;
  for (const auto* b : buffers) {
    detail::require(b->state_dim() == d, "state_statistics: state dims differ");
    sum += b->states().template cast<double>().array().colwise().sum();
    n += static_cast<double>(b->size());
  }
  const auto mean = (sum / n).eval();
  for (const auto* b : buffers)
    sq += (b->states().template cast<double>().array().rowwise() - mean).square().colwise().sum();
  StateNormalizer<T> s;
  s.mean = mean.matrix().template cast<T>();
  s.std = ((sq / n).sqrt() + eps).matrix().template cast<T>();
  return s;
}

}  // namespace otdf::rl
