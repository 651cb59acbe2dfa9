// A downstream project using the otdf::hdf5 component: write and read a D4RL file.
#include <otdf/data/hdf5.hpp>
#include <cstdio>
#include <filesystem>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  otdf::data::TransitionDataset d;
  d.observations = xt::ones<float>({4, 3});
  d.next_observations = xt::ones<float>({4, 3});
  d.actions = xt::zeros<float>({4, 2});
  d.rewards = xt::zeros<float>({4});
  d.terminals = xt::zeros<float>({4});
  otdf::data::save_d4rl(d, argv[1]);
  std::printf("rows %zu\n", otdf::data::load_d4rl(argv[1]).size());
  return 0;
}
