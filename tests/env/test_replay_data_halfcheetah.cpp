// Replay fidelity of the halfcheetah target datasets (see replay_data_check.hpp).
#include "replay_data_check.hpp"

TEST_CASE("replay: the halfcheetah OTDF target datasets match their target env and not the source env") {
  check_target_files(Robot::halfcheetah);
}
