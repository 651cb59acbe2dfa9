#pragma once
// Gym MuJoCo environments (-v2 == -v3 with defaults) on the MuJoCo C API; GymEnv satisfies
// env::RestorableEnvironment (env/environment.hpp).
#include "otdf/core/eigen.hpp"
#include <algorithm>
#include <cmath>
#include <concepts>
#include <new>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/env/environment.hpp"
#include "otdf/env/model.hpp"
#include "otdf/env/mujoco_messages.hpp"
#include "otdf/env/robots.hpp"
#include "otdf/env/shifts.hpp"

namespace otdf::env {

struct EnvOptions {
  std::vector<Shift> shifts;
  Inertia inertia = Inertia::legacy;
  int max_episode_steps = 1000;
};

class GymEnv {
 public:
  // Builds the (shifted) model; copies of the env share it.
  explicit GymEnv(Robot robot, const EnvOptions& opt = {})
      : GymEnv(robot, build_model(robot_description(robot, opt.shifts), opt.inertia), opt.max_episode_steps) {}

  // Shares an already compiled model (must be the robot's layout).
  GymEnv(Robot robot, ModelPtr model, int max_episode_steps = 1000)
      : spec_(&robot_spec(robot)), model_(std::move(model)), data_(mj_makeData(model_.get())),
        max_steps_(max_episode_steps), obs_(spec_->obs_dim) {
    const mjModel* m = model_.get();
    if (m->nu != spec_->act_dim || m->nq - spec_->qpos_skip + m->nv + spec_->contact_dims != spec_->obs_dim)
      throw InvalidArgument(std::string("model does not have the layout of robot '") + spec_->name + "'");
    torso_ = mj_name2id(m, mjOBJ_BODY, "torso");
    mj_forward(m, data_.get());
    last_x_ = progress_x();
    observe();
  }

  GymEnv(const GymEnv& o)
      : spec_(o.spec_), model_(o.model_), data_(mj_copyData(nullptr, o.model_.get(), o.data_.get())),
        max_steps_(o.max_steps_), torso_(o.torso_), steps_(o.steps_), last_x_(o.last_x_), obs_(o.obs_) {
    warnings_.restart_from(data_.get());  // a copy counts only its own warnings
  }
  GymEnv& operator=(const GymEnv& o) {
    if (this != &o) {
      GymEnv tmp(o);
      swap(tmp);
    }
    return *this;
  }
  GymEnv(GymEnv&&) noexcept = default;
  GymEnv& operator=(GymEnv&&) noexcept = default;

  void swap(GymEnv& o) noexcept {
    std::swap(spec_, o.spec_);
    std::swap(model_, o.model_);
    std::swap(data_, o.data_);
    std::swap(max_steps_, o.max_steps_);
    std::swap(torso_, o.torso_);
    std::swap(steps_, o.steps_);
    std::swap(last_x_, o.last_x_);
    obs_.swap(o.obs_);
    std::swap(warnings_, o.warnings_);
  }

  [[nodiscard]] int obs_dim() const { return spec_->obs_dim; }
  [[nodiscard]] int act_dim() const { return spec_->act_dim; }
  [[nodiscard]] Eigen::VectorXd action_low() const { return ctrl_bound(0); }
  [[nodiscard]] Eigen::VectorXd action_high() const { return ctrl_bound(1); }
  [[nodiscard]] double dt() const { return model_->opt.timestep * spec_->frame_skip; }
  [[nodiscard]] const RobotSpec& spec() const { return *spec_; }
  [[nodiscard]] Robot robot() const { return spec_->id; }
  [[nodiscard]] const mjModel* model() const { return model_.get(); }
  [[nodiscard]] const ModelPtr& shared_model() const { return model_; }
  [[nodiscard]] mjData* data() { return data_.get(); }
  [[nodiscard]] const mjData* data() const { return data_.get(); }
  [[nodiscard]] int elapsed_steps() const { return steps_; }
  [[nodiscard]] int max_episode_steps() const { return max_steps_; }
  // MuJoCo warnings of this environment's simulation since it was made (or copied), over
  // every reset (mjData's counters restart at each reset; env/mujoco_messages.hpp).
  [[nodiscard]] const MujocoWarnings& mujoco_warnings() const { return warnings_.counts(); }
  [[nodiscard]] Eigen::Map<const Eigen::VectorXd> observation() const { return {obs_.data(), obs_.size()}; }

  // Gym reset: qpos0 + noise, qvel noise, then forward (normalises the Ant's quaternion).
  Eigen::Map<const Eigen::VectorXd> reset(Rng& rng) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    mj_resetData(m, d);
    for (int i = 0; i < m->nq; ++i) d->qpos[i] = m->qpos0[i] + rng.uniform(-spec_->qpos_noise, spec_->qpos_noise);
    for (int i = 0; i < m->nv; ++i)
      d->qvel[i] = spec_->vel_noise_kind == VelocityNoise::uniform ? rng.uniform(-spec_->vel_noise, spec_->vel_noise)
                                                                   : spec_->vel_noise * rng.normal();
    return settle();
  }

  // Set qpos/qvel directly (Gym's set_state), then forward.
  Eigen::Map<const Eigen::VectorXd> set_state(const Eigen::Ref<const Eigen::VectorXd>& qpos,
                                              const Eigen::Ref<const Eigen::VectorXd>& qvel) {
    const mjModel* m = model_.get();
    if (qpos.size() != m->nq) throw_dims("qpos", qpos.size(), m->nq);
    if (qvel.size() != m->nv) throw_dims("qvel", qvel.size(), m->nv);
    Eigen::Map<Eigen::VectorXd>(data_->qpos, m->nq) = qpos;
    Eigen::Map<Eigen::VectorXd>(data_->qvel, m->nv) = qvel;
    return settle();
  }

  // State from an observation: the left-out x (and y) positions are 0. `x_lag` is the
  // Ant's stale-xpos offset of the previous step (see progress_lag); 0 at an episode start.
  // Returns false if a velocity sits at the observation clip (true state unknown).
  template <class Derived>
  bool restore(const Eigen::MatrixBase<Derived>& obs, double x_lag = 0.0) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    if (obs.size() != spec_->obs_dim) throw_dims("observation", obs.size(), spec_->obs_dim);
    clear_carried_state();
    const int k = spec_->qpos_skip, npos = m->nq - k;
    for (int i = 0; i < k; ++i) d->qpos[i] = 0.0;
    bool exact = true;
    for (int i = 0; i < npos; ++i) d->qpos[k + i] = static_cast<double>(obs[i]);
    for (int i = 0; i < m->nv; ++i) {
      const double v = static_cast<double>(obs[npos + i]);
      if (std::abs(v) >= spec_->vel_clip) exact = false;
      d->qvel[i] = v;
    }
    settle();
    last_x_ += x_lag;
    return exact;
  }

  // One env step: ctrl = action (MuJoCo clamps it to ctrlrange internally), frame_skip x
  // mj_step, then Gym's reward and termination.
  template <class Derived>
  StepResult step(const Eigen::MatrixBase<Derived>& action) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    if (action.size() != spec_->act_dim) throw_dims("action", action.size(), spec_->act_dim);
    double ctrl_sq = 0;
    for (int i = 0; i < m->nu; ++i) {
      const double a = static_cast<double>(action[i]);
      d->ctrl[i] = a;
      ctrl_sq += a * a;
    }
    const double x_before = last_x_;
    for (int k = 0; k < spec_->frame_skip; ++k) mj_step(m, d);
    warnings_.update(d);
    last_x_ = progress_x();
    const double contact_sq = observe();
    const double reward = (last_x_ - x_before) / dt() + spec_->healthy_reward - spec_->ctrl_cost * ctrl_sq -
                          spec_->contact_cost * contact_sq;
    const bool terminal = spec_->unhealthy(d, m->nq, m->nv);
    ++steps_;
    const bool timeout = !terminal && steps_ >= max_steps_;
    return {observation(), reward, terminal, timeout};
  }

  // The Ant's "before" position for the next step minus the true x: after an RK4 mj_step,
  // data.xpos holds the last Runge-Kutta stage, not the final state (mujoco.md, Ant).
  [[nodiscard]] double progress_lag() const { return last_x_ - data_->qpos[0]; }

 private:
  // Out of line so the hot path builds no message.
  [[noreturn]] void throw_dims(const char* what, Eigen::Index got, int expected) const {
    throw InvalidArgument(std::string(spec_->name) + ": " + what + " has " + std::to_string(got) +
                          " values, expected " + std::to_string(expected));
  }

  // Everything mj_step carries from one step to the next besides qpos/qvel; zeroing it
  // makes a restored step equal to one from mj_resetData, without mj_resetData's memset of
  // the whole mjData buffer (a tenth of a replay row's cost).
  void clear_carried_state() {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    d->time = 0;
    mju_zero(d->qacc_warmstart, m->nv);
    mju_zero(d->ctrl, m->nu);
    mju_zero(d->act, m->na);
    mju_zero(d->qfrc_applied, m->nv);
    mju_zero(d->xfrc_applied, 6 * m->nbody);
  }

  Eigen::Map<const Eigen::VectorXd> settle() {
    mj_forward(model_.get(), data_.get());
    warnings_.update(data_.get());
    steps_ = 0;
    last_x_ = progress_x();
    observe();
    return observation();
  }

  [[nodiscard]] double progress_x() const {
    return spec_->stale_xpos ? data_->xpos[3 * torso_] : data_->qpos[0];
  }

  // Fills obs_; returns Σ clip(cfrc_ext)² for the Ant's contact cost.
  double observe() {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    const int k = spec_->qpos_skip, npos = m->nq - k;
    double* o = obs_.data();
    for (int i = 0; i < npos; ++i) o[i] = d->qpos[k + i];
    const double c = spec_->vel_clip;
    for (int i = 0; i < m->nv; ++i) o[npos + i] = std::clamp(d->qvel[i], -c, c);
    double contact_sq = 0;
    for (int i = 0; i < spec_->contact_dims; ++i) {
      const double f = std::clamp(d->cfrc_ext[i], -1.0, 1.0);
      o[npos + m->nv + i] = f;
      contact_sq += f * f;
    }
    return contact_sq;
  }

  [[nodiscard]] Eigen::VectorXd ctrl_bound(int side) const {
    Eigen::VectorXd b(spec_->act_dim);
    for (int i = 0; i < spec_->act_dim; ++i) b[i] = model_->actuator_ctrlrange[2 * i + side];
    return b;
  }

  const RobotSpec* spec_;
  ModelPtr model_;
  DataPtr data_;
  int max_steps_;
  int torso_ = 1;
  int steps_ = 0;
  double last_x_ = 0;
  Eigen::VectorXd obs_;
  WarningTally warnings_;
};

static_assert(RestorableEnvironment<GymEnv>);

// Convenience: the robot in a named OTDF target domain ("none", "kinematic", "morph", "gravity").
inline GymEnv make_env(Robot robot, const std::string& shift = "none", Inertia inertia = Inertia::legacy) {
  return GymEnv(robot, EnvOptions{{named_shift(robot, shift)}, inertia, 1000});
}
inline GymEnv make_env(const std::string& robot, const std::string& shift = "none", Inertia inertia = Inertia::legacy) {
  return make_env(robot_from_name(robot), shift, inertia);
}

}  // namespace otdf::env
