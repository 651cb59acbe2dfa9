// Replay fidelity of the ant target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

namespace env_test_replay_data_ant {

TEST_CASE("replay: the ant OTDF target datasets match their target env and not the source env") {
  replay_data_check::check_target_files(otdf::env::Robot::ant);
}

}  // namespace env_test_replay_data_ant
