// A downstream project: uses the installed headers through find_package(otdf).
#include <otdf/otdf.hpp>
#include <cstdio>

int main() {
  otdf::Rng rng(1);
  std::printf("otdf %s %f\n", otdf::version_string, rng.uniform());
  return 0;
}
