// Opt-in fuzz harness (not run by ctest): raw byte mutation of whole HDF5 files through the
// dataset and score-file loaders. libhdf5 1.10.8 (Debian 12) is not robust against corrupted
// files and crashes inside the library on some of them (docs/reliability.md, "Fuzzing"), so
// the CI run uses the structure-aware harnesses fuzz_d4rl and fuzz_score_file instead.
//   build-asan/fuzz/fuzz_hdf5_raw --iterations 2000 tests/fuzz/seeds/hdf5_raw
#include "fuzz_util.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/data/score_file.hpp"

OTDF_FUZZ_HARNESS(hdf5_raw) {
  const auto path = otdf::fuzz::scratch().file("raw.hdf5");
  otdf::fuzz::write_bytes(path, data, size);
  bool loaded = otdf::fuzz::loads_or_refuses("load_d4rl", [&] { (void)otdf::data::load_d4rl(path); });
  loaded |= otdf::fuzz::loads_or_refuses("read_score_file", [&] { (void)otdf::data::read_score_file(path); });
  return loaded;
}
