// Replay fidelity of the walker2d target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

TEST_CASE("replay: the walker2d OTDF target datasets match their target env and not the source env") {
  check_target_files(Robot::walker2d);
}
