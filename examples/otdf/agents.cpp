// The program's agent types, instantiated here once (agents.hpp declares them extern
// template): one per backbone, the preset rule variant selecting otdf / uotdf / iql / iql-star
// at run time.
#include "agents.hpp"

template class otdf::algo::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
template class otdf::algo::OTDF<otdf::rl::TD3BC<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
template class otdf::algo::OTDF<otdf::rl::CQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
