#pragma once
// A random D4RL-shaped dataset for the agent-step benchmarks (HalfCheetah's 17/6 dims by
// default): normal observations and rewards, actions uniform in (-0.9, 0.9), no terminals.
#include <cstddef>
#include <cstdint>
#include <xtensor/xbuilder.hpp>

#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"

namespace otdf::bench {

inline data::TransitionDataset random_dataset(std::size_t n, std::uint64_t seed, std::size_t S = 17,
                                              std::size_t A = 6) {
  Rng rng(seed);
  data::TransitionDataset d;
  d.observations = xt::empty<float>({n, S});
  d.next_observations = xt::empty<float>({n, S});
  d.actions = xt::empty<float>({n, A});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  for (std::size_t i = 0; i < n * S; ++i) {
    d.observations.data()[i] = static_cast<float>(rng.normal());
    d.next_observations.data()[i] = static_cast<float>(rng.normal());
  }
  for (std::size_t i = 0; i < n * A; ++i) d.actions.data()[i] = static_cast<float>(rng.uniform(-0.9, 0.9));
  for (std::size_t i = 0; i < n; ++i) d.rewards(i) = static_cast<float>(rng.normal());
  return d;
}

}  // namespace otdf::bench
