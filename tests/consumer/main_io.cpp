// A downstream project using the otdf::io component: write and read back a run summary, and
// check a train config (io/config.hpp needs no MuJoCo: the robots by name only).
#include <otdf/io/config.hpp>
#include <otdf/io/json.hpp>
#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  otdf::io::TrainConfig c;
  c.robot = "hopper", c.shift = "morph";
  otdf::io::validate(c);
  otdf::io::RunSummary s;
  s.steps = 7;
  otdf::io::write_summary(s, argv[1]);
  std::printf("steps %lld\n", otdf::io::read_summary(argv[1]).steps);
  return 0;
}
