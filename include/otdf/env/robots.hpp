#pragma once
// The four Gym MuJoCo robots of D4RL / OTDF (gym 0.23.1 -v2 == -v3 with default arguments),
// as typed descriptions plus the data that fixes their Gym semantics (mujoco.md §1-2).
#include <cmath>
#include <limits>
#include <string>

#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/env/model.hpp"
#include "otdf/env/robot.hpp"

namespace otdf::env {

// ---- descriptions ------------------------------------------------------------------------
namespace detail {

inline GeomDesc floor_geom(Vec3 size) {
  GeomDesc g;
  g.name = "floor";
  g.type = GeomType::plane;
  g.pos = Vec3{0, 0, 0};
  g.size = {size[0], size[1], size[2]};
  g.conaffinity = 1;
  g.condim = 3;
  return g;
}

inline GeomDesc capsule(std::string name, std::array<double, 6> fromto, double radius,
                        std::optional<double> friction = {}) {
  GeomDesc g;
  g.name = std::move(name);
  g.type = GeomType::capsule;
  g.fromto = fromto;
  g.size = {radius};
  if (friction) g.friction = {*friction};
  return g;
}

// Capsule placed by position + axis-angle (HalfCheetah style).
inline GeomDesc capsule_at(std::string name, Vec3 pos, double angle_y, double radius, double half_length) {
  GeomDesc g;
  g.name = std::move(name);
  g.type = GeomType::capsule;
  g.pos = pos;
  g.axisangle = std::array<double, 4>{0, 1, 0, angle_y};
  g.size = {radius, half_length};
  return g;
}

// Unactuated, unlimited, undamped root joint.
inline JointDesc root_joint(std::string name, JointType type, Vec3 axis, Vec3 pos = {0, 0, 0},
                            std::optional<double> ref = {}) {
  JointDesc j;
  j.name = std::move(name);
  j.type = type;
  j.axis = axis;
  j.pos = pos;
  j.armature = 0;
  j.damping = 0;
  j.stiffness = 0;
  j.limited = false;
  j.ref = ref;
  return j;
}

inline JointDesc hinge(std::string name, Vec3 axis, Vec3 pos, std::array<double, 2> range) {
  JointDesc j;
  j.name = std::move(name);
  j.type = JointType::hinge;
  j.axis = axis;
  j.pos = pos;
  j.range = range;
  return j;
}

inline MotorDesc motor(std::string joint, double gear, bool explicit_range = true) {
  MotorDesc a;
  a.joint = std::move(joint);
  a.gear = gear;
  if (explicit_range) {
    a.ctrllimited = true;
    a.ctrlrange = std::array<double, 2>{-1.0, 1.0};
  }
  return a;
}

inline BodyDesc body(std::string name, Vec3 pos) {
  BodyDesc b;
  b.name = std::move(name);
  b.pos = pos;
  return b;
}

}  // namespace detail

inline ModelDesc halfcheetah_description() {
  using namespace detail;
  ModelDesc m;
  m.name = "halfcheetah";
  m.compiler = {.angle_degree = false, .coordinate_global = false, .settotalmass = 14.0};
  m.option = {.timestep = 0.01, .gravity = {0, 0, -9.81}, .integrator = Integrator::euler};
  auto& dj = m.defaults.joint;
  dj.armature = 0.1;
  dj.damping = 0.01;
  dj.limited = true;
  dj.solimplimit = {0, 0.8, 0.03};
  dj.solreflimit = {0.02, 1};
  dj.stiffness = 8;
  auto& dg = m.defaults.geom;
  dg.conaffinity = 0;
  dg.condim = 3;
  dg.contype = 1;
  dg.friction = {0.4, 0.1, 0.1};
  dg.solimp = {0.0, 0.8, 0.01};
  dg.solref = {0.02, 1};
  m.defaults.motor.ctrllimited = true;
  m.defaults.motor.ctrlrange = std::array<double, 2>{-1, 1};
  m.world_geoms.push_back(floor_geom({40, 40, 40}));

  // Leg segment: hinge about y with its own stiffness and damping, one capsule.
  auto segment = [](std::string name, Vec3 pos, std::array<double, 2> range, double stiffness, double damping,
                    GeomDesc geom) {
    BodyDesc b = body(name, pos);
    JointDesc j = hinge(name, {0, 1, 0}, {0, 0, 0}, range);
    j.stiffness = stiffness;
    j.damping = damping;
    b.joints.push_back(j);
    b.geoms.push_back(std::move(geom));
    return b;
  };
  BodyDesc torso = body("torso", {0, 0, 0.7});
  torso.joints = {root_joint("rootx", JointType::slide, {1, 0, 0}), root_joint("rootz", JointType::slide, {0, 0, 1}),
                  root_joint("rooty", JointType::hinge, {0, 1, 0})};
  GeomDesc torso_geom = capsule("torso", {-0.5, 0, 0, 0.5, 0, 0}, 0.046);
  torso.geoms = {torso_geom, capsule_at("head", {0.6, 0, 0.1}, 0.87, 0.046, 0.15)};

  BodyDesc bthigh = segment("bthigh", {-0.5, 0, 0}, {-0.52, 1.05}, 240, 6, capsule_at("bthigh", {0.1, 0, -0.13}, -3.8, 0.046, 0.145));
  BodyDesc bshin = segment("bshin", {0.16, 0, -0.25}, {-0.785, 0.785}, 180, 4.5, capsule_at("bshin", {-0.14, 0, -0.07}, -2.03, 0.046, 0.15));
  BodyDesc bfoot = segment("bfoot", {-0.28, 0, -0.14}, {-0.4, 0.785}, 120, 3, capsule_at("bfoot", {0.03, 0, -0.097}, -0.27, 0.046, 0.094));
  bshin.children.push_back(std::move(bfoot));
  bthigh.children.push_back(std::move(bshin));

  BodyDesc fthigh = segment("fthigh", {0.5, 0, 0}, {-1, 0.7}, 180, 4.5, capsule_at("fthigh", {-0.07, 0, -0.12}, 0.52, 0.046, 0.133));
  BodyDesc fshin = segment("fshin", {-0.14, 0, -0.24}, {-1.2, 0.87}, 120, 3, capsule_at("fshin", {0.065, 0, -0.09}, -0.6, 0.046, 0.106));
  BodyDesc ffoot = segment("ffoot", {0.13, 0, -0.18}, {-0.5, 0.5}, 60, 1.5, capsule_at("ffoot", {0.045, 0, -0.07}, -0.6, 0.046, 0.07));
  fshin.children.push_back(std::move(ffoot));
  fthigh.children.push_back(std::move(fshin));

  torso.children.push_back(std::move(bthigh));
  torso.children.push_back(std::move(fthigh));
  m.bodies.push_back(std::move(torso));

  const std::pair<const char*, double> motors[] = {{"bthigh", 120}, {"bshin", 90}, {"bfoot", 60},
                                                   {"fthigh", 120}, {"fshin", 60}, {"ffoot", 30}};
  for (auto [joint, gear] : motors) {
    MotorDesc a = motor(joint, gear, false);
    a.name = joint;
    m.motors.push_back(a);
  }
  return m;
}

namespace detail {

// Hopper and Walker2d share the torso and leg layout (global coordinates, degrees).
inline BodyDesc planar_torso() {
  BodyDesc torso = body("torso", {0, 0, 1.25});
  torso.joints = {root_joint("rootx", JointType::slide, {1, 0, 0}),
                  root_joint("rootz", JointType::slide, {0, 0, 1}, {0, 0, 0}, 1.25),
                  root_joint("rooty", JointType::hinge, {0, 1, 0}, {0, 0, 1.25})};
  torso.geoms.push_back(capsule("torso_geom", {0, 0, 1.45, 0, 0, 1.05}, 0.05, 0.9));
  return torso;
}

// thigh -> leg -> foot chain; `suffix` distinguishes Walker2d's left leg.
inline BodyDesc planar_leg(const std::string& suffix, std::array<double, 6> foot_fromto, double foot_x,
                           double foot_friction) {
  BodyDesc thigh = body("thigh" + suffix, {0, 0, 1.05});
  thigh.joints.push_back(hinge("thigh" + suffix + "_joint", {0, -1, 0}, {0, 0, 1.05}, {-150, 0}));
  thigh.geoms.push_back(capsule("thigh" + suffix + "_geom", {0, 0, 1.05, 0, 0, 0.6}, 0.05, 0.9));
  BodyDesc leg = body("leg" + suffix, {0, 0, 0.35});
  leg.joints.push_back(hinge("leg" + suffix + "_joint", {0, -1, 0}, {0, 0, 0.6}, {-150, 0}));
  leg.geoms.push_back(capsule("leg" + suffix + "_geom", {0, 0, 0.6, 0, 0, 0.1}, 0.04, 0.9));
  // Gym's pos="0.13/2 0 0.1" was read as "0.13 0 0" by old MuJoCo; with global coordinates
  // the body frame origin has no physical effect (mujoco.md §3.2).
  BodyDesc foot = body("foot" + suffix, {foot_x, 0, 0});
  foot.joints.push_back(hinge("foot" + suffix + "_joint", {0, -1, 0}, {0, 0, 0.1}, {-45, 45}));
  foot.geoms.push_back(capsule("foot" + suffix + "_geom", foot_fromto, 0.06, foot_friction));
  leg.children.push_back(std::move(foot));
  thigh.children.push_back(std::move(leg));
  return thigh;
}

}  // namespace detail

inline ModelDesc hopper_description() {
  using namespace detail;
  ModelDesc m;
  m.name = "hopper";
  m.compiler = {.angle_degree = true, .coordinate_global = true, .settotalmass = {}};
  m.option = {.timestep = 0.002, .gravity = {0, 0, -9.81}, .integrator = Integrator::rk4};
  m.defaults.joint.armature = 1;
  m.defaults.joint.damping = 1;
  m.defaults.joint.limited = true;
  auto& dg = m.defaults.geom;
  dg.conaffinity = 1;
  dg.condim = 1;
  dg.contype = 1;
  dg.margin = 0.001;
  dg.solimp = {0.8, 0.8, 0.01};
  dg.solref = {0.02, 1};
  m.defaults.motor.ctrllimited = true;
  m.defaults.motor.ctrlrange = std::array<double, 2>{-0.4, 0.4};
  m.world_geoms.push_back(floor_geom({20, 20, 0.125}));
  BodyDesc torso = planar_torso();
  torso.children.push_back(planar_leg("", {-0.13, 0, 0.1, 0.26, 0, 0.1}, 0.13, 2.0));
  m.bodies.push_back(std::move(torso));
  for (const char* j : {"thigh_joint", "leg_joint", "foot_joint"}) m.motors.push_back(motor(j, 200));
  return m;
}

inline ModelDesc walker2d_description() {
  using namespace detail;
  ModelDesc m;
  m.name = "walker2d";
  m.compiler = {.angle_degree = true, .coordinate_global = true, .settotalmass = {}};
  m.option = {.timestep = 0.002, .gravity = {0, 0, -9.81}, .integrator = Integrator::rk4};
  m.defaults.joint.armature = 0.01;
  m.defaults.joint.damping = 0.1;
  m.defaults.joint.limited = true;
  auto& dg = m.defaults.geom;
  dg.conaffinity = 0;
  dg.condim = 3;
  dg.contype = 1;
  dg.density = 1000;
  dg.friction = {0.7, 0.1, 0.1};
  m.world_geoms.push_back(floor_geom({40, 40, 40}));
  BodyDesc torso = planar_torso();
  // The left foot's friction 1.9 (vs 0.9) is in Gym's original XML.
  torso.children.push_back(planar_leg("", {-0.0, 0, 0.1, 0.2, 0, 0.1}, 0.2, 0.9));
  torso.children.push_back(planar_leg("_left", {-0.0, 0, 0.1, 0.2, 0, 0.1}, 0.2, 1.9));
  m.bodies.push_back(std::move(torso));
  for (const char* j : {"thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint", "foot_left_joint"})
    m.motors.push_back(motor(j, 100));
  return m;
}

inline ModelDesc ant_description() {
  using namespace detail;
  ModelDesc m;
  m.name = "ant";
  m.compiler = {.angle_degree = true, .coordinate_global = false, .settotalmass = {}};
  m.option = {.timestep = 0.01, .gravity = {0, 0, -9.81}, .integrator = Integrator::rk4};
  m.defaults.joint.armature = 1;
  m.defaults.joint.damping = 1;
  m.defaults.joint.limited = true;
  auto& dg = m.defaults.geom;
  dg.conaffinity = 0;
  dg.condim = 3;
  dg.density = 5.0;
  dg.friction = {1, 0.5, 0.5};
  dg.margin = 0.01;
  m.world_geoms.push_back(floor_geom({40, 40, 40}));

  BodyDesc torso = body("torso", {0, 0, 0.75});
  GeomDesc ball;
  ball.name = "torso_geom";
  ball.type = GeomType::sphere;
  ball.pos = Vec3{0, 0, 0};
  ball.size = {0.25};
  torso.geoms.push_back(ball);
  JointDesc root = root_joint("root", JointType::free, {0, 0, 1});
  root.axis.reset();
  root.stiffness.reset();
  root.margin = 0.01;
  torso.joints.push_back(root);

  // One leg: hip segment (aux_k) and lower leg (foot_k) in the direction (dx, dy).
  struct Leg {
    const char* body;
    const char* aux_geom;
    const char* leg_geom;
    const char* ankle_geom;
    double dx, dy;
    Vec3 ankle_axis;
    std::array<double, 2> ankle_range;
  };
  const Leg legs[] = {{"front_left_leg", "aux_1_geom", "left_leg_geom", "left_ankle_geom", 1, 1, {-1, 1, 0}, {30, 70}},
                      {"front_right_leg", "aux_2_geom", "right_leg_geom", "right_ankle_geom", -1, 1, {1, 1, 0}, {-70, -30}},
                      {"back_leg", "aux_3_geom", "back_leg_geom", "third_ankle_geom", -1, -1, {-1, 1, 0}, {-70, -30}},
                      {"right_back_leg", "aux_4_geom", "rightback_leg_geom", "fourth_ankle_geom", 1, -1, {1, 1, 0}, {30, 70}}};
  int k = 1;
  for (const auto& L : legs) {
    const std::string n = std::to_string(k++);
    const double x = 0.2 * L.dx, y = 0.2 * L.dy;
    BodyDesc upper = body(L.body, {0, 0, 0});
    upper.geoms.push_back(capsule(L.aux_geom, {0, 0, 0, x, y, 0}, 0.08));
    BodyDesc aux = body("aux_" + n, {x, y, 0});
    aux.joints.push_back(hinge("hip_" + n, {0, 0, 1}, {0, 0, 0}, {-30, 30}));
    aux.geoms.push_back(capsule(L.leg_geom, {0, 0, 0, x, y, 0}, 0.08));
    // Unnamed in Gym's XML; named here so shifts can address it.
    BodyDesc foot = body("foot_" + n, {x, y, 0});
    foot.joints.push_back(hinge("ankle_" + n, L.ankle_axis, {0, 0, 0}, L.ankle_range));
    foot.geoms.push_back(capsule(L.ankle_geom, {0, 0, 0, 2 * x, 2 * y, 0}, 0.08));
    aux.children.push_back(std::move(foot));
    upper.children.push_back(std::move(aux));
    torso.children.push_back(std::move(upper));
  }
  m.bodies.push_back(std::move(torso));
  // Action order differs from joint order (Gym's ant.xml).
  for (const char* j : {"hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3"})
    m.motors.push_back(motor(j, 150));
  return m;
}

// ---- Gym semantics as data ---------------------------------------------------------------
enum class VelocityNoise { uniform, normal };

struct RobotSpec {
  Robot id;
  const char* name;
  int obs_dim, act_dim, frame_skip;
  int qpos_skip;          // leading qpos entries left out of the observation (x, or x and y)
  double vel_clip;        // observation clip of qvel (infinity = none)
  int contact_dims;       // clip(cfrc_ext, -1, 1) dims at the end of the observation (Ant)
  double ctrl_cost, contact_cost, healthy_reward;
  bool stale_xpos;        // forward progress from data.xpos of the torso (Ant) instead of qpos[0]
  double qpos_noise;      // U(-s, s) added to qpos0
  VelocityNoise vel_noise_kind;
  double vel_noise;       // U(-s, s) or s * N(0, 1)
  bool (*unhealthy)(const mjData* d, int nq, int nv);
  ModelDesc (*description)();
};

namespace detail {
inline bool never_unhealthy(const mjData*, int, int) { return false; }
inline bool all_finite(const mjData* d, int nq, int nv) {
  for (int i = 0; i < nq; ++i)
    if (!std::isfinite(d->qpos[i])) return false;
  for (int i = 0; i < nv; ++i)
    if (!std::isfinite(d->qvel[i])) return false;
  return true;
}
inline bool hopper_unhealthy(const mjData* d, int nq, int nv) {
  if (!all_finite(d, nq, nv)) return true;
  for (int i = 2; i < nq + nv; ++i) {  // state_vector()[2:], qvel unclipped
    const double s = i < nq ? d->qpos[i] : d->qvel[i - nq];
    if (!(std::abs(s) < 100)) return true;
  }
  return !(d->qpos[1] > 0.7 && std::abs(d->qpos[2]) < 0.2);
}
inline bool walker2d_unhealthy(const mjData* d, int, int) {
  const double z = d->qpos[1], a = d->qpos[2];
  return !(z > 0.8 && z < 2.0 && a > -1.0 && a < 1.0);
}
inline bool ant_unhealthy(const mjData* d, int nq, int nv) {
  return !(all_finite(d, nq, nv) && d->qpos[2] >= 0.2 && d->qpos[2] <= 1.0);
}
}  // namespace detail

inline const RobotSpec& robot_spec(Robot r) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  static const RobotSpec specs[] = {
      {Robot::halfcheetah, "halfcheetah", 17, 6, 5, 1, inf, 0, 0.1, 0.0, 0.0, false, 0.1, VelocityNoise::normal, 0.1,
       detail::never_unhealthy, halfcheetah_description},
      {Robot::hopper, "hopper", 11, 3, 4, 1, 10.0, 0, 1e-3, 0.0, 1.0, false, 0.005, VelocityNoise::uniform, 0.005,
       detail::hopper_unhealthy, hopper_description},
      {Robot::walker2d, "walker2d", 17, 6, 4, 1, 10.0, 0, 1e-3, 0.0, 1.0, false, 0.005, VelocityNoise::uniform, 0.005,
       detail::walker2d_unhealthy, walker2d_description},
      {Robot::ant, "ant", 111, 8, 5, 2, inf, 84, 0.5, 5e-4, 1.0, true, 0.1, VelocityNoise::normal, 0.1,
       detail::ant_unhealthy, ant_description},
  };
  return specs[static_cast<int>(r)];
}

}  // namespace otdf::env
