#pragma once
// The paper's algorithms as presets of one agent: a name (Algo, the `otdf train --algo`
// values) for each filter rule, and the per-task dataset-constraint weight. The agent itself
// knows no names: which data a run uses follows from its rule object (ot/filtering.hpp).
//
//   otdf     : TopFractionFilter{proportion, weighted}  source + target, OT scores, constraint
//   uotdf    : ThresholdClampFilter{1, 5}                the UOTDF rule on UOTDF scores
//   iql      : TargetOnly                                target data only, no constraint (IQL)
//   iql-star : KeepAll                                   source + target, weights 1 (IQL*)
//
//   using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
//   Agent::Config cfg;
//   cfg.rule = otdf::algo::preset_rule(otdf::parse_enum<otdf::algo::Algo>("iql-star"));
#include <array>
#include <string_view>

#include "otdf/core/enum_names.hpp"
#include "otdf/ot/filtering.hpp"

namespace otdf::algo {

enum class Algo { otdf, uotdf, iql, iql_star };

// The offline RL backbone under the filter (rl/iql.hpp, rl/td3bc.hpp, rl/cql.hpp).
enum class Backbone { iql, td3bc, cql };

}  // namespace otdf::algo

template <>
struct otdf::EnumNames<otdf::algo::Backbone> {
  static constexpr const char* parameter = "backbone";
  static constexpr std::array<EnumName<algo::Backbone>, 3> names{
      {{algo::Backbone::iql, "iql"}, {algo::Backbone::td3bc, "td3bc"}, {algo::Backbone::cql, "cql"}}};
};

template <>
struct otdf::EnumNames<otdf::algo::Algo> {
  static constexpr const char* parameter = "algo";
  static constexpr std::array<EnumName<algo::Algo>, 5> names{{{algo::Algo::otdf, "otdf"},
                                                               {algo::Algo::uotdf, "uotdf"},
                                                               {algo::Algo::iql, "iql"},
                                                               {algo::Algo::iql_star, "iql-star"},
                                                               {algo::Algo::iql_star, "iql_star"}}};
};

namespace otdf::algo {

using otdf::to_string;

// One rule type for every preset, so a program needs one agent type per backbone.
using PresetRule = ot::FilterRuleVariant<ot::TopFractionFilter, ot::ThresholdClampFilter, ot::KeepAll, ot::TargetOnly>;

// The rule of a preset; `otdf` and `uotdf` take their settings from the given rules.
inline PresetRule preset_rule(Algo a, ot::TopFractionFilter otdf = {}, ot::ThresholdClampFilter uotdf = {}) {
  switch (a) {
    case Algo::otdf: return otdf;
    case Algo::uotdf: return uotdf;
    case Algo::iql: return ot::TargetOnly{};
    case Algo::iql_star: return ot::KeepAll{};
  }
  return otdf;
}

// What a preset's rule reads: the source data (all but iql) and OT scores (otdf, uotdf).
inline bool preset_uses_source(Algo a) { return ot::rule_uses_source(preset_rule(a)); }
inline bool preset_needs_scores(Algo a) { return ot::rule_needs_scores(preset_rule(a)); }

// The name of a preset in plots and reports.
inline const char* preset_label(Algo a) {
  switch (a) {
    case Algo::otdf: return "OTDF";
    case Algo::uotdf: return "UOTDF";
    case Algo::iql: return "IQL (target only)";
    case Algo::iql_star: return "IQL*";
  }
  return "?";
}

// The policy coefficient lambda per task: 0.1 for the HalfCheetah kinematic task (official
// run.sh), 0.5 otherwise (official default; other per-task values are unpublished in code).
inline double default_reg_weight(std::string_view robot, std::string_view shift) {
  return robot == "halfcheetah" && shift == "kinematic" ? 0.1 : 0.5;
}

}  // namespace otdf::algo
