#pragma once
// Synthetic datasets for the agent tests.
#include <cstdint>
#include <functional>

#include <xtensor/xbuilder.hpp>

#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"

namespace otdf::algo::testing {

// n transitions with s ~ U(-1, 1)^od, a ~ U(-0.9, 0.9)^ad, s' and r from `step`
// (step(s, a, s', r) fills s' and returns r), terminal every `episode` rows (0: never).
inline data::TransitionDataset make_dataset(
    std::size_t n, std::size_t od, std::size_t ad, Rng& rng,
    const std::function<float(const float*, const float*, float*)>& step, std::size_t episode = 0) {
  data::TransitionDataset d;
  d.observations = xt::empty<float>({n, od});
  d.next_observations = xt::empty<float>({n, od});
  d.actions = xt::empty<float>({n, ad});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  for (std::size_t i = 0; i < n; ++i) {
    float* s = d.observations.data() + i * od;
    float* a = d.actions.data() + i * ad;
    for (std::size_t k = 0; k < od; ++k) s[k] = static_cast<float>(rng.uniform(-1, 1));
    for (std::size_t k = 0; k < ad; ++k) a[k] = static_cast<float>(rng.uniform(-0.9, 0.9));
    d.rewards(i) = step(s, a, d.next_observations.data() + i * od);
    if (episode && (i + 1) % episode == 0) d.terminals(i) = 1.0f;
  }
  return d;
}

// A random-walk dataset (s' = s + 0.1 a padded, r = sum a) for shape/mechanics tests.
inline data::TransitionDataset random_dataset(std::size_t n, std::size_t od, std::size_t ad, std::uint64_t seed) {
  Rng rng(seed);
  return make_dataset(n, od, ad, rng, [od, ad](const float* s, const float* a, float* sn) {
    float r = 0;
    for (std::size_t k = 0; k < od; ++k) sn[k] = s[k] + 0.1f * a[k % ad];
    for (std::size_t k = 0; k < ad; ++k) r += a[k];
    return r;
  }, 50);
}

}  // namespace otdf::algo::testing
