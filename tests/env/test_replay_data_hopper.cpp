// Replay fidelity of the hopper target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

namespace env_test_replay_data_hopper {

TEST_CASE("replay: the hopper OTDF target datasets match their target env and not the source env") {
  replay_data_check::check_target_files(otdf::env::Robot::hopper);
}

}  // namespace env_test_replay_data_hopper
