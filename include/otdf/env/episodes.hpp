#pragma once
// Policy evaluation on any env::Environment, without MuJoCo: episodes stepped side by side (in
// blocks of at most 100), the policy evaluated as ONE batch per step of a block (all its rows,
// finished episodes included, so the batch never changes shape and the results do not depend on
// when episodes end), environments stepped in parallel. env/rollout.hpp adds the Gym robots'
// normalized scores.
#include "otdf/core/eigen.hpp"
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"
#include "otdf/env/environment.hpp"
#include "otdf/env/mujoco_warnings.hpp"

namespace otdf::env {

// Maps a (batch, obs_dim) row-major batch of observations to (batch, act_dim) actions
// (the deterministic action).
template <class P>
concept BatchPolicy = requires(P& p, const RowMatrix<double>& obs) {
  { p(obs) } -> std::convertible_to<RowMatrix<double>>;
};

struct EvalResult {
  std::vector<double> returns;     // per episode
  std::vector<double> normalized;  // per episode, percent (empty when no normalizer)
  std::vector<int> lengths;        // steps per episode
  double mean_return = 0, std_return = 0, mean_normalized = 0;
  MujocoWarnings mujoco_warnings;  // summed over the episodes' simulations (MuJoCo environments)
};

// Episodes stepped side by side at most: each holds a copy of the environment (a MuJoCo
// model's data is a few MB), so 10^5 episodes run as 1000 blocks of 100, not 10^5 copies.
inline constexpr int kEpisodesPerBlock = 100;

namespace detail {

// Episodes [first, first + count) of `prototype` copies, stepped side by side as one batch,
// into res.returns / res.lengths; episode i resets with rng.fork(i).
template <Environment E, BatchPolicy P>
void evaluate_block(const E& prototype, P& policy, int first, int count, const Rng& rng, int threads, EvalResult& res) {
  const auto n = static_cast<std::size_t>(count);
  std::vector<E> envs(n, prototype);
  std::vector<Rng> rngs;
  rngs.reserve(n);
  RowMatrix<double> obs(count, prototype.obs_dim());
  for (std::size_t i = 0; i < n; ++i) {
    rngs.push_back(rng.fork(static_cast<std::uint64_t>(first) + i));
    obs.row(static_cast<Eigen::Index>(i)) = envs[i].reset(rngs[i]).transpose();
  }
  double* returns = res.returns.data() + first;
  int* lengths = res.lengths.data() + first;
  std::vector<char> active(n, 1);
  std::size_t remaining = n;
  // One parallel region per environment step: a team only when each thread gets at least 4
  // episodes' steps (a region shorter than that costs more in fork/join than it saves, and
  // under contention every join waits for a descheduled thread). Episodes are independent,
  // so the result does not depend on the team size or schedule.
  const int nt = threads_for_work(threads, static_cast<double>(count), 4.0);
  RowMatrix<double> act;
  while (remaining > 0) {
    act = policy(obs);
    if (act.rows() != obs.rows() || act.cols() != prototype.act_dim())
      throw InvalidArgument("evaluate: the policy returned a " + std::to_string(act.rows()) + "x" +
                            std::to_string(act.cols()) + " batch, expected " + std::to_string(obs.rows()) + "x" +
                            std::to_string(prototype.act_dim()));
#pragma omp parallel for num_threads(nt) schedule(dynamic, 1) if (nt > 1)
    for (int i = 0; i < count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (!active[k]) continue;
      const Eigen::VectorXd a = act.row(i).transpose();
      const auto r = envs[k].step(a);
      returns[k] += r.reward;
      ++lengths[k];
      obs.row(i) = r.obs.transpose();
      if (r.terminal || r.timeout) active[k] = 0;
    }
    remaining = 0;
    for (char a : active) remaining += a ? 1 : 0;
  }
  if constexpr (requires(const E& e) { res.mujoco_warnings += e.mujoco_warnings(); })
    for (const auto& e : envs) res.mujoco_warnings += e.mujoco_warnings();
}

}  // namespace detail

// Runs `episodes` episodes of `prototype` copies, in blocks of kEpisodesPerBlock stepped side
// by side; episode i resets with rng.fork(i).
template <Environment E, BatchPolicy P>
EvalResult evaluate_episodes(const E& prototype, P&& policy, int episodes, const Rng& rng, int threads = 0) {
  otdf::detail::require(episodes > 0, "evaluate: episodes must be positive, got " + std::to_string(episodes));
  const auto n = static_cast<std::size_t>(episodes);
  EvalResult res;
  res.returns.assign(n, 0.0);
  res.lengths.assign(n, 0);
  for (int first = 0; first < episodes; first += kEpisodesPerBlock)
    detail::evaluate_block(prototype, policy, first, std::min(kEpisodesPerBlock, episodes - first), rng, threads, res);
  double s = 0, s2 = 0;
  for (double r : res.returns) s += r;
  res.mean_return = s / static_cast<double>(n);
  for (double r : res.returns) s2 += (r - res.mean_return) * (r - res.mean_return);
  res.std_return = std::sqrt(s2 / static_cast<double>(n));
  return res;
}

}  // namespace otdf::env
