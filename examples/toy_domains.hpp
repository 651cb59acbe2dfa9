#pragma once
// A tiny two-domain problem for the examples (no MuJoCo, no files): a point on a line with a
// second, passive coordinate. Target dynamics: x' = x + 0.1 a. The source data mixes
// transitions of the same dynamics with ones from a reversed actuator (x' = x - 0.1 a),
// which OT scores should rank last. Reward: -|x - 1| (reach x = 1).
#include <cmath>
#include <xtensor/xtensor.hpp>

#include "otdf/core/eigen.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"

namespace toy {

inline float reward(float x) { return -std::fabs(x - 1.0f); }

// The rows of L for MetricSqEuclidean (metric_cost.hpp) on the features [x, y, a, x', y']:
// x, a, and 10 (x' - x - 0.1 a), the residual of the target dynamics. A generic cost (cosine,
// squared Euclidean) hardly tells the two actuators apart here: the residual is 0.02 of a
// feature range of 4.
inline otdf::RowMatrix<double> dynamics_metric() {
  otdf::RowMatrix<double> l = otdf::RowMatrix<double>::Zero(3, 5);
  l(0, 0) = 1.0;
  l(1, 2) = 1.0;
  l(2, 0) = -10.0, l(2, 2) = -1.0, l(2, 3) = 10.0;
  return l;
}

// n transitions; rows with index >= n * matching_fraction use the reversed actuator.
inline otdf::data::TransitionDataset make_dataset(otdf::Rng& rng, std::size_t n, double matching_fraction) {
  otdf::data::TransitionDataset d;
  d.observations = xt::xtensor<float, 2>::from_shape({n, 2});
  d.next_observations = xt::xtensor<float, 2>::from_shape({n, 2});
  d.actions = xt::xtensor<float, 2>::from_shape({n, 1});
  d.rewards = xt::xtensor<float, 1>::from_shape({n});
  d.terminals = xt::zeros<float>({n});
  const auto matching = static_cast<std::size_t>(static_cast<double>(n) * matching_fraction);
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = static_cast<float>(rng.uniform(-2, 2)), y = static_cast<float>(rng.uniform(-1, 1));
    const auto a = static_cast<float>(rng.uniform(-1, 1));
    const float sign = i < matching ? 1.0f : -1.0f;
    d.observations(i, 0) = x;
    d.observations(i, 1) = y;
    d.actions(i, 0) = a;
    d.next_observations(i, 0) = x + sign * 0.1f * a;
    d.next_observations(i, 1) = y;
    d.rewards(i) = reward(d.next_observations(i, 0));
  }
  d.check_shapes("toy dataset");
  return d;
}

}  // namespace toy
