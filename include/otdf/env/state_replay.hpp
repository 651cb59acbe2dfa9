#pragma once
// One-step replay of a transition dataset in a simulator: for every row restore the state
// from the observation, apply the action for one env step and compare the predicted next
// observation, reward and terminal flag with the dataset's. Tells which dynamics a dataset
// came from and how far two domains are apart.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/data/transitions.hpp"
#include "otdf/env/gym_env.hpp"

namespace otdf::env {

struct ReplayReport {
  std::size_t rows = 0;
  std::size_t used = 0;            // rows whose state could be restored exactly
  std::size_t skipped = 0;         // rows with a velocity at the observation clip
  std::size_t reward_rows = 0;     // used rows whose reward was compared
  std::size_t reward_skipped = 0;  // used rows without a usable predecessor (Ant's stale xpos)
  double state_err_median = 0, state_err_p90 = 0, state_err_max = 0;  // max-abs over state dims, per row
  double reward_err_median = 0, reward_err_p90 = 0, reward_err_max = 0;
  double contact_dims_max = 0;     // largest |value| the model predicts in the Ant's contact-force dims
  std::size_t terminal_mismatches = 0;
  MujocoWarnings mujoco_warnings;  // over every row (env/mujoco_messages.hpp)
};

// Ant rewards: a previous row whose replayed step lands within kReplayLinkTolerance (max-abs
// over state dims) of this row's state is its predecessor; one that misses by
// kReplayBoundaryError or more ends another episode (a medium_expert boundary row). Replays
// of the real target data land at 1e-7..1e-6, boundary rows miss by 1..10.
inline constexpr double kReplayLinkTolerance = 1e-3;
inline constexpr double kReplayBoundaryError = 1.0;

namespace detail {
// Linear-interpolation quantile (numpy's default) of unsorted values; 0 for none.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}
}  // namespace detail

// Throws DataError when the dataset's dimensions do not match the robot.
inline void check_dims(const GymEnv& env, const data::TransitionView& ds, const std::string& where = "dataset") {
  ds.check_shapes(where);
  if (static_cast<int>(ds.obs_dim()) != env.obs_dim() || static_cast<int>(ds.act_dim()) != env.act_dim())
    throw DataError(where + ": observation/action dims " + std::to_string(ds.obs_dim()) + "/" +
                    std::to_string(ds.act_dim()) + " do not match robot '" + env.spec().name + "' (" +
                    std::to_string(env.obs_dim()) + "/" + std::to_string(env.act_dim()) + ")");
}

// Rows are independent given the previous row's stale-xpos lag, so they are stepped in
// parallel (one env copy per thread) and the lag enters the reward afterwards:
// reward = reward(lag 0) - lag_prev / dt.
inline ReplayReport replay(const GymEnv& prototype, const data::TransitionView& ds, int threads = 0,
                           const std::string& where = "dataset") {
  check_dims(prototype, ds, where);
  const auto n = static_cast<std::ptrdiff_t>(ds.size());
  const int state_dims = prototype.obs_dim() - prototype.spec().contact_dims;
  const auto obs = ds.obs();
  const auto act = ds.act();
  const auto next = ds.next_obs();
  const auto rew = ds.rew();
  const auto term = ds.term();

  std::vector<char> exact(static_cast<std::size_t>(n));
  std::vector<double> state_err(static_cast<std::size_t>(n)), reward0(static_cast<std::size_t>(n)),
      lag(static_cast<std::size_t>(n)), contact(static_cast<std::size_t>(n));
  std::vector<char> pred_terminal(static_cast<std::size_t>(n));

  const int nt = resolve_threads(threads);
  MujocoWarnings warnings;
#pragma omp parallel num_threads(nt)
  {
    GymEnv env(prototype);
    Eigen::VectorXd a(env.act_dim());
#pragma omp for schedule(static)
    for (std::ptrdiff_t i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      exact[k] = env.restore(obs.row(i).transpose().cast<double>()) ? 1 : 0;
      a = act.row(i).transpose().cast<double>();
      const StepResult r = env.step(a);
      double e = 0;
      for (int j = 0; j < state_dims; ++j) e = std::max(e, std::abs(r.obs[j] - static_cast<double>(next(i, j))));
      double c = 0;
      for (int j = state_dims; j < env.obs_dim(); ++j) c = std::max(c, std::abs(r.obs[j]));
      state_err[k] = std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
      contact[k] = c;
      reward0[k] = r.reward;
      lag[k] = env.progress_lag();
      pred_terminal[k] = r.terminal ? 1 : 0;
    }
#pragma omp critical(otdf_replay_warnings)
    warnings += env.mujoco_warnings();
  }

  ReplayReport rep;
  rep.mujoco_warnings = warnings;
  rep.rows = static_cast<std::size_t>(n);
  std::vector<double> serr, rerr;
  const double dt = prototype.dt();
  const bool needs_predecessor = prototype.spec().stale_xpos;
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!exact[k]) {
      ++rep.skipped;
      continue;
    }
    ++rep.used;
    serr.push_back(state_err[k]);
    rep.contact_dims_max = std::max(rep.contact_dims_max, contact[k]);
    if ((term[i] > 0.5f) != (pred_terminal[k] != 0)) ++rep.terminal_mismatches;
    // Ant: the "before" position is the previous row's lag when that row's step leads to
    // this row, 0 at an episode start. Stored next_observations equal to this row's state do
    // not prove it: medium_expert files store next = obs[i + 1] even across episode ends, so
    // the previous row's replayed step must also land here. A step that misses by a lot is
    // such a boundary (this row starts an episode); one that misses a little, or a previous
    // row that could not be restored, leaves "before" unknown. Other robots: always 0.
    const bool linked = needs_predecessor && i > 0 && next.row(i - 1) == obs.row(i);
    const double link_err = linked ? state_err[k - 1] : 0.0;
    if (linked && (!exact[k - 1] || (link_err > kReplayLinkTolerance && link_err < kReplayBoundaryError))) {
      ++rep.reward_skipped;
      continue;
    }
    const bool contiguous = linked && link_err <= kReplayLinkTolerance;
    const double before = contiguous ? lag[k - 1] : 0.0;
    rerr.push_back(std::abs(reward0[k] - before / dt - static_cast<double>(rew[i])));
  }
  rep.reward_rows = rerr.size();
  rep.state_err_median = detail::quantile(serr, 0.5);
  rep.state_err_p90 = detail::quantile(serr, 0.9);
  rep.state_err_max = serr.empty() ? 0.0 : *std::max_element(serr.begin(), serr.end());
  rep.reward_err_median = detail::quantile(rerr, 0.5);
  rep.reward_err_p90 = detail::quantile(rerr, 0.9);
  rep.reward_err_max = rerr.empty() ? 0.0 : *std::max_element(rerr.begin(), rerr.end());
  return rep;
}

}  // namespace otdf::env
