// MuJoCo warnings counted per environment (env/mujoco_messages.hpp): a rollout whose policy
// returns non-finite actions makes MuJoCo warn "bad ctrl" on every step; evaluate_episodes
// sums the counts of its environment copies into EvalResult::mujoco_warnings, a copy counts
// only its own warnings, and an ordinary rollout counts none. The stderr handler is installed
// here as the otdf program installs it.
#include <doctest/doctest.h>

#include <limits>

#include "otdf/env/env.hpp"
#include "otdf/env/mujoco_messages.hpp"

namespace env_test_mujoco_messages {

using namespace otdf::env;

TEST_CASE("MuJoCo warnings are counted per environment and summed over evaluation episodes") {
  route_mujoco_messages_to_stderr();
  const bool installed = mju_user_warning == &otdf::env::detail::mujoco_warning_to_stderr && mju_user_error == &otdf::env::detail::mujoco_error_exit;
  CHECK(installed);
  const GymEnv proto = make_env("hopper");
  const otdf::Rng rng(3);
  const auto nan_policy = [](const otdf::RowMatrix<double>& obs) {
    return otdf::RowMatrix<double>::Constant(obs.rows(), 3, std::numeric_limits<double>::quiet_NaN());
  };
  const auto zero_policy = [](const otdf::RowMatrix<double>& obs) { return otdf::RowMatrix<double>::Zero(obs.rows(), 3); };

  const EvalResult bad = evaluate_episodes(proto, nan_policy, 3, rng, 1);
  CHECK(bad.mujoco_warnings.number[mjWARN_BADCTRL] > 0);
  CHECK(bad.mujoco_warnings.total() == bad.mujoco_warnings.number[mjWARN_BADCTRL]);
  CHECK(bad.mujoco_warnings.summary().find("bad_ctrl") != std::string::npos);
  CHECK(bad.mujoco_warnings.json().find("\"bad_ctrl\": ") != std::string::npos);

  const EvalResult good = evaluate_episodes(proto, zero_policy, 3, rng, 1);
  CHECK(good.mujoco_warnings.total() == 0);
  CHECK(good.mujoco_warnings.json().rfind("{\"total\": 0, ", 0) == 0);

  // Each step of a warned env adds to its own count; a copy starts at zero.
  GymEnv e = proto;
  otdf::Rng r(1);
  e.reset(r);
  Eigen::VectorXd a = Eigen::VectorXd::Constant(3, std::numeric_limits<double>::quiet_NaN());
  e.step(a);
  const long long one_step = e.mujoco_warnings().number[mjWARN_BADCTRL];
  CHECK(one_step >= e.spec().frame_skip);  // at least one per mj_step
  e.step(a);
  CHECK(e.mujoco_warnings().number[mjWARN_BADCTRL] == 2 * one_step);
  const GymEnv copy = e;
  CHECK(copy.mujoco_warnings().total() == 0);
  e.reset(r);  // MuJoCo zeroes its counters; the env keeps its total
  CHECK(e.mujoco_warnings().number[mjWARN_BADCTRL] == 2 * one_step);

  // A huge qpos makes mj_step warn, reset the data and set the counter back to 1: three such
  // rows replayed on one env are three warnings, not one.
  GymEnv h = proto;
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(h.obs_dim());
  obs[0] = 1e11;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(3);
  for (int row = 0; row < 3; ++row) {
    h.restore(obs);
    h.step(zero);
  }
  CHECK(h.mujoco_warnings().number[mjWARN_BADQPOS] == 3);
}

}  // namespace env_test_mujoco_messages
