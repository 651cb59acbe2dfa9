// Replay fidelity of the hopper target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

TEST_CASE("replay: the hopper OTDF target datasets match their target env and not the source env") {
  check_target_files(Robot::hopper);
}
