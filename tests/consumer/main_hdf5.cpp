// A downstream project using the otdf::hdf5 component: write and read a D4RL file, and its
// NumPy .npz form (zlib comes with the component).
#include <otdf/data/dataset_file.hpp>
#include <otdf/data/hdf5.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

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
  const std::string npz = std::string(argv[1]) + ".npz";
  otdf::data::save_dataset(d, npz);
  if (otdf::data::load_dataset(npz).size() != 4) return 1;
  return 0;
}
