#pragma once
// The program's agent types: one per backbone, with the CVAE behavior model and the preset
// rule variant (otdf, uotdf, iql, iql-star are values of one rule type, algo::PresetRule).
// Each is instantiated once, in agents.cpp (which includes only this header); the
// `extern template` declarations keep every other file from instantiating the agents.
#include "otdf/algo/otdf.hpp"
#include "otdf/algo/presets.hpp"
#include "otdf/behavior/cvae.hpp"
#include "otdf/rl/cql.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/td3bc.hpp"

namespace otdf::cli {

template <class Backbone>
using CliAgent = algo::OTDF<Backbone, behavior::CVAE<float>, algo::PresetRule>;

}  // namespace otdf::cli

extern template class otdf::algo::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
extern template class otdf::algo::OTDF<otdf::rl::TD3BC<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
extern template class otdf::algo::OTDF<otdf::rl::CQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
