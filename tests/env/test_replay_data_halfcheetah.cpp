// Replay fidelity of the halfcheetah target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

namespace env_test_replay_data_halfcheetah {

TEST_CASE("replay: the halfcheetah OTDF target datasets match their target env and not the source env") {
  replay_data_check::check_target_files(otdf::env::Robot::halfcheetah);
}

}  // namespace env_test_replay_data_halfcheetah
