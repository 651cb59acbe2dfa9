#pragma once
// Evaluation of the Gym robots: env::evaluate_episodes (env/episodes.hpp, any environment) plus
// the D4RL / OTDF normalized scores of GymEnv's robot.
#include <utility>

#include "otdf/env/episodes.hpp"
#include "otdf/env/gym_env.hpp"
#include "otdf/env/normalized_score.hpp"

namespace otdf::env {

// Evaluation of a Gym robot with D4RL / OTDF normalized scores for `domain`.
template <BatchPolicy P>
EvalResult evaluate(const GymEnv& prototype, P&& policy, Domain domain, int episodes, const Rng& rng,
                    int threads = 0) {
  EvalResult res = evaluate_episodes(prototype, std::forward<P>(policy), episodes, rng, threads);
  double s = 0;
  for (double r : res.returns) {
    res.normalized.push_back(normalized_score(prototype.robot(), domain, r));
    s += res.normalized.back();
  }
  res.mean_normalized = s / static_cast<double>(res.normalized.size());
  return res;
}

}  // namespace otdf::env
