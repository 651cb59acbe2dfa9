// Replay fidelity of the walker2d target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

namespace env_test_replay_data_walker2d {

TEST_CASE("replay: the walker2d OTDF target datasets match their target env and not the source env") {
  replay_data_check::check_target_files(otdf::env::Robot::walker2d);
}

}  // namespace env_test_replay_data_walker2d
