#pragma once
// The IQL actor-weighting choice and its name table, apart from the IQL backbone so that the
// run configuration (io/config.hpp) validates the key without compiling the backbone.
#include <array>

#include "otdf/core/enum_names.hpp"

namespace otdf::rl {

// How the exp-advantage weights enter the actor's behaviour-cloning term (rl/iql.hpp).
enum class ActorWeighting { batch_mean, per_sample };

}  // namespace otdf::rl

template <>
struct otdf::EnumNames<otdf::rl::ActorWeighting> {
  static constexpr const char* parameter = "actor_weighting";
  static constexpr std::array<EnumName<rl::ActorWeighting>, 2> names{
      {{rl::ActorWeighting::batch_mean, "batch_mean"}, {rl::ActorWeighting::per_sample, "per_sample"}}};
};
