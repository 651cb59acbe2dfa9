#pragma once
// Domain shifts as named, composable edits of a model description: the OTDF target domains
// (`kinematic`, `morph`, `gravity`; mujoco.md §4) and generic ones (joint-range, body-mass,
// friction, damping and gravity scaling). Unknown body/joint names throw InvalidArgument
// naming the name and the robot.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/env/model.hpp"
#include "otdf/env/robots.hpp"

namespace otdf::env {

struct Shift {
  std::string name;
  std::function<void(ModelDesc&)> apply;
};

// Apply shifts left to right.
inline ModelDesc apply_shifts(ModelDesc desc, const std::vector<Shift>& shifts) {
  for (const auto& s : shifts)
    if (s.apply) s.apply(desc);
  return desc;
}

// One shift that applies `a`, then `b`.
inline Shift operator+(Shift a, Shift b) {
  std::string name = a.name.empty() ? b.name : b.name.empty() ? a.name : a.name + "+" + b.name;
  return {std::move(name), [a = std::move(a.apply), b = std::move(b.apply)](ModelDesc& d) {
            if (a) a(d);
            if (b) b(d);
          }};
}

namespace shift {

inline Shift none() { return {"none", {}}; }

// Multiply a joint's lower and upper limits (in the description's angle unit, which is how
// OTDF scales the compiled jnt_range up to unit conversion).
inline Shift joint_range_scale(std::string joint, double lower_scale, double upper_scale) {
  std::string name = "joint_range_scale(" + joint + ")";
  return {std::move(name), [=](ModelDesc& d) {
            auto& j = d.joint(joint);
            if (!j.range)
              throw InvalidArgument("robot '" + d.name + "': joint '" + joint + "' has no range to scale");
            (*j.range)[0] *= lower_scale;
            (*j.range)[1] *= upper_scale;
          }};
}
inline Shift joint_range_scale(std::string joint, double scale) {
  return joint_range_scale(std::move(joint), scale, scale);
}

// Multiply one body's mass and inertia (after the inertia rule and settotalmass).
inline Shift body_mass_scale(std::string body, double scale) {
  return {"body_mass_scale(" + body + ")", [=](ModelDesc& d) { d.body(body).mass_scale *= scale; }};
}

// Multiply the friction coefficients of every geom of a body ("*" = all bodies).
inline Shift friction_scale(std::string body, double scale) {
  return {"friction_scale(" + body + ")", [=](ModelDesc& d) {
            constexpr double builtin[3] = {1.0, 0.005, 0.0001};
            auto scale_geoms = [&](BodyDesc& b) {
              for (auto& g : b.geoms) {
                std::vector<double> f(3);
                for (std::size_t k = 0; k < 3; ++k)
                  f[k] = k < g.friction.size() ? g.friction[k]
                         : k < d.defaults.geom.friction.size() ? d.defaults.geom.friction[k]
                                                                : builtin[k];
                for (double& x : f) x *= scale;
                g.friction = f;
              }
            };
            if (body == "*")
              d.for_each_body(scale_geoms);
            else
              scale_geoms(d.body(body));
          }};
}

// Multiply a joint's damping ("*" = all joints).
inline Shift damping_scale(std::string joint, double scale) {
  return {"damping_scale(" + joint + ")", [=](ModelDesc& d) {
            auto scale_joint = [&](JointDesc& j) { j.damping = j.damping.value_or(d.defaults.joint.damping.value_or(0.0)) * scale; };
            if (joint == "*")
              d.for_each_body([&](BodyDesc& b) { for (auto& j : b.joints) scale_joint(j); });
            else
              scale_joint(d.joint(joint));
          }};
}

// Multiply the gravity vector.
inline Shift gravity_scale(double scale) {
  return {"gravity_scale", [=](ModelDesc& d) {
            for (double& g : d.option.gravity) g *= scale;
          }};
}

// ---- the OTDF target domains (mujoco.md §4) -----------------------------------------------

// Official kinematic shifts (OTDF config/otdf/<robot>.yaml): joint-range scalings.
inline Shift kinematic(Robot r) {
  Shift s;
  switch (r) {
    case Robot::halfcheetah: s = joint_range_scale("bthigh", 0.01); break;
    case Robot::hopper: s = joint_range_scale("thigh_joint", 0.001, 1.0) + joint_range_scale("foot_joint", 0.4); break;
    case Robot::walker2d: s = joint_range_scale("foot_joint", 0.01); break;
    case Robot::ant: s = joint_range_scale("hip_1", 0.01) + joint_range_scale("hip_2", 0.01); break;
  }
  s.name = "kinematic";
  return s;
}

// Official morphology shifts (OTDF envs/assets/<robot>_morph.xml).
inline Shift morph(Robot r) {
  std::function<void(ModelDesc&)> edit;
  switch (r) {
    case Robot::halfcheetah:
      edit = [](ModelDesc& d) {
        // Thighs shrunk to points, shins reshaped, back foot shortened; mass redistributed
        // by settotalmass.
        auto set_fromto = [&](const char* geom, std::array<double, 6> ft) {
          auto& g = d.geom(geom);
          g.fromto = ft;
          g.pos.reset();
          g.axisangle.reset();
          g.size = {0.046};
        };
        set_fromto("bthigh", {0, 0, 0, -0.0001, 0, -0.0001});
        d.body("bshin").pos = {-0.0001, 0, -0.0001};
        set_fromto("bshin", {0, 0, 0, -0.13, 0, -0.15});
        d.body("bfoot").pos = {-0.13, 0, -0.15};
        d.geom("bfoot").size = {0.046, 0.07};
        set_fromto("fthigh", {0, 0, 0, 0.0001, 0, 0.0001});
        d.body("fshin").pos = {0.0001, 0, 0.0001};
        set_fromto("fshin", {0, 0, 0, 0.01, 0, -0.16});
        d.body("ffoot").pos = {0.01, 0, -0.16};
      };
      break;
    case Robot::hopper:
      edit = [](ModelDesc& d) {
        d.geom("torso_geom").size = {0.125};
        d.geom("thigh_geom").size = {0.04};
      };
      break;
    case Robot::walker2d:
      edit = [](ModelDesc& d) {  // right leg only: the knee moves up to the hip, foot 0.2 m higher
        d.geom("thigh_geom").fromto = std::array<double, 6>{0, 0, 1.05, 0, 0, 1.045};
        d.joint("leg_joint").pos = Vec3{0, 0, 1.045};
        d.geom("leg_geom").fromto = std::array<double, 6>{0, 0, 1.045, 0, 0, 0.3};
        d.joint("foot_joint").pos = Vec3{0, 0, 0.3};
        d.geom("foot_geom").fromto = std::array<double, 6>{-0.0, 0, 0.3, 0.2, 0, 0.3};
      };
      break;
    case Robot::ant:
      edit = [](ModelDesc& d) {  // the two front lower legs are 4x shorter
        d.geom("left_ankle_geom").fromto = std::array<double, 6>{0, 0, 0, 0.1, 0.1, 0};
        d.geom("right_ankle_geom").fromto = std::array<double, 6>{0, 0, 0, -0.1, 0.1, 0};
      };
      break;
  }
  return {"morph", std::move(edit)};
}

// Official gravity shift: 0.5 x g.
inline Shift gravity(Robot) {
  Shift s = gravity_scale(0.5);
  s.name = "gravity";
  return s;
}

}  // namespace shift

inline constexpr const char* shift_names[] = {"none", "kinematic", "morph", "gravity"};

// A target-domain shift by name: none, kinematic, morph, gravity.
inline Shift named_shift(Robot r, const std::string& name) {
  if (name == "none" || name.empty()) return shift::none();
  if (name == "kinematic") return shift::kinematic(r);
  if (name == "morph") return shift::morph(r);
  if (name == "gravity") return shift::gravity(r);
  throw InvalidArgument("unknown shift '" + name + "' for robot '" + robot_name(r) +
                        "' (expected none, kinematic, morph or gravity)");
}

// The description of robot `r` with the shifts applied.
inline ModelDesc robot_description(Robot r, const std::vector<Shift>& shifts = {}) {
  return apply_shifts(robot_spec(r).description(), shifts);
}

}  // namespace otdf::env
