// A downstream project using the otdf::io component: write and read back a run summary.
#include <otdf/io/json.hpp>
#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  otdf::io::RunSummary s;
  s.steps = 7;
  otdf::io::write_summary(s, argv[1]);
  std::printf("steps %lld\n", otdf::io::read_summary(argv[1]).steps);
  return 0;
}
