#pragma once
// MuJoCo harness (component otdf::mujoco): model builder, the four Gym robots, shifts,
// environments, normalized scores, rollouts and one-step replay.
#include "otdf/env/model.hpp"
#include "otdf/env/robots.hpp"
#include "otdf/env/shifts.hpp"
#include "otdf/env/gym_env.hpp"
#include "otdf/env/normalized_score.hpp"
#include "otdf/env/rollout.hpp"
#include "otdf/env/state_replay.hpp"
