#pragma once
// The four Gym MuJoCo robots by name, without MuJoCo: what configs, score references and
// program flags need. Their models and Gym semantics are in env/robots.hpp.
#include <array>
#include <string_view>

#include "otdf/core/enum_names.hpp"

namespace otdf::env {

enum class Robot { halfcheetah, hopper, walker2d, ant };

inline constexpr Robot all_robots[] = {Robot::halfcheetah, Robot::hopper, Robot::walker2d, Robot::ant};

}  // namespace otdf::env

template <>
struct otdf::EnumNames<otdf::env::Robot> {
  using R = otdf::env::Robot;
  static constexpr const char* parameter = "robot";
  static constexpr std::array<EnumName<R>, 5> names{{{R::halfcheetah, "halfcheetah"},
                                                     {R::hopper, "hopper"},
                                                     {R::walker2d, "walker2d"},
                                                     {R::ant, "ant"},
                                                     {R::walker2d, "walker"}}};
};

namespace otdf::env {

inline const char* robot_name(Robot r) { return to_string(r); }
inline Robot robot_from_name(std::string_view name) { return parse_enum<Robot>(name); }

}  // namespace otdf::env
