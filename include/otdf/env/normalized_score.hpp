#pragma once
// D4RL normalized scores: 100 * (R - min) / (max - min). The source envs use D4RL's
// references (infos.py, -v2 reuses -random-v0); the OTDF target domains use OTDF's info.py,
// whose minimum differs from D4RL's for hopper and walker2d (algorithms.md §4.1).
#include <string>

#include "otdf/core/enum_names.hpp"
#include "otdf/env/robot.hpp"

namespace otdf::env {

enum class Domain { source, kinematic, morph, gravity };

struct ReferenceScores {
  double min;
  double max;
};

}  // namespace otdf::env

template <>
struct otdf::EnumNames<otdf::env::Domain> {
  using D = otdf::env::Domain;
  static constexpr const char* parameter = "domain";
  static constexpr std::array<EnumName<D>, 6> names{{{D::source, "none"},
                                                     {D::kinematic, "kinematic"},
                                                     {D::morph, "morph"},
                                                     {D::gravity, "gravity"},
                                                     {D::source, "source"},
                                                     {D::source, ""}}};
};

namespace otdf::env {

inline Domain domain_from_name(std::string_view s) { return parse_enum<Domain>(s); }

inline ReferenceScores reference_scores(Robot r, Domain dom) {
  // rows: robot; columns: D4RL min, D4RL max, OTDF min, kinematic max, morph max, gravity max
  static constexpr double table[4][6] = {
      {-280.178953, 12135.0, -280.178953, 7065.03, 9713.59, 9509.15},
      {-20.272305, 3234.3, -26.3360015397715, 2842.73, 3152.75, 3234.3},
      {1.629008, 4592.3, 10.079455055289959, 3257.51, 4398.43, 5194.713},
      {-325.6, 3879.7, -325.6, 5122.57, 5722.01, 4317.065},
  };
  const auto& t = table[static_cast<int>(r)];
  switch (dom) {
    case Domain::source: return {t[0], t[1]};
    case Domain::kinematic: return {t[2], t[3]};
    case Domain::morph: return {t[2], t[4]};
    case Domain::gravity: return {t[2], t[5]};
  }
  return {t[0], t[1]};
}

// Normalized score in percent (D4RL's get_normalized_score x 100).
inline double normalized_score(Robot r, Domain dom, double episode_return) {
  const auto ref = reference_scores(r, dom);
  return 100.0 * (episode_return - ref.min) / (ref.max - ref.min);
}

}  // namespace otdf::env
