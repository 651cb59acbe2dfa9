#pragma once
// The environment concept: what SAC data collection (collect::SacRun) and evaluation
// (env::evaluate_episodes, env/episodes.hpp) need from a simulator. GymEnv satisfies it; so does
// any small task written for a test. This header and episodes.hpp need no MuJoCo; the collector
// includes the MuJoCo harness, so SAC collection with your own environment still needs the
// mujoco component. RestorableEnvironment adds restore(obs): GymEnv's, which one-step replay
// (env::replay, env/state_replay.hpp, GymEnv only) uses.
#include <concepts>
#include <new>

#include "otdf/core/eigen.hpp"
#include "otdf/core/random.hpp"

namespace otdf::env {

// Result of one environment step. `obs` views the environment's own buffer and stays valid
// until the next reset/step/restore.
struct StepResult {
  Eigen::Map<const Eigen::VectorXd> obs;
  double reward;
  bool terminal;  // the MDP ended (unhealthy state)
  bool timeout;   // the time limit was reached without a terminal state

  StepResult(Eigen::Map<const Eigen::VectorXd> o, double r, bool term, bool tout)
      : obs(o), reward(r), terminal(term), timeout(tout) {}
  StepResult(const StepResult&) = default;
  StepResult& operator=(const StepResult& o) {
    new (&obs) Eigen::Map<const Eigen::VectorXd>(o.obs.data(), o.obs.size());  // re-seat the view (Eigen idiom)
    reward = o.reward;
    terminal = o.terminal;
    timeout = o.timeout;
    return *this;
  }
  [[nodiscard]] bool done() const { return terminal || timeout; }
};

// reset(rng) -> first observation; step(action) -> {obs, reward, terminal, timeout} (any type
// with those members, StepResult above for GymEnv). Episodes must end (terminal or time
// limit). Copies are independent environments (evaluation runs one copy per episode).
template <class E>
concept Environment = std::copy_constructible<E> && requires(E e, const E ce, Rng& rng, const Eigen::VectorXd& a) {
  { ce.obs_dim() } -> std::convertible_to<int>;
  { ce.act_dim() } -> std::convertible_to<int>;
  { ce.action_low() } -> std::convertible_to<Eigen::VectorXd>;
  { ce.action_high() } -> std::convertible_to<Eigen::VectorXd>;
  { e.reset(rng) } -> std::convertible_to<Eigen::VectorXd>;
  { e.step(a).obs } -> std::convertible_to<Eigen::VectorXd>;
  { e.step(a).reward } -> std::convertible_to<double>;
  { e.step(a).terminal } -> std::convertible_to<bool>;
  { e.step(a).timeout } -> std::convertible_to<bool>;
};

// The one refinement, for one-step replay: restore(obs) sets the simulator state from an
// observation (positions left out of the observation set to 0) and returns false when the
// observation does not determine the state exactly.
template <class E>
concept RestorableEnvironment = Environment<E> && requires(E e, const Eigen::VectorXd& obs) {
  { e.restore(obs) } -> std::convertible_to<bool>;
};

// Simulators exposing MuJoCo's model/data: SAC's replay buffer then also records qpos/qvel.
template <class E>
concept HasMujocoState = requires(E e) {
  e.model()->nq;
  e.model()->nv;
  e.data()->qpos[0];
  e.data()->qvel[0];
};

}  // namespace otdf::env
