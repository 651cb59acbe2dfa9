// Fuzz harness: the NumPy array-file readers (data/array_file.hpp: npy::parse, load_npy,
// load_npz; data/dataset_file.hpp: load_npz_d4rl) on raw bytes, the same input read as a
// .npy and as a .npz. Beyond "loads or throws otdf::Error": an archive that loads must survive
// its own round trip (save_npz, stored and deflated, then load_npz gives the same arrays).
#include <string>

#include "fuzz_util.hpp"
#include "otdf/data/array_file.hpp"
#include "otdf/data/dataset_file.hpp"

namespace npy = otdf::data::npy;

namespace {

bool same(const npy::Archive& a, const npy::Archive& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [k, x] : a) {
    const auto it = b.find(k);
    if (it == b.end() || it->second.kind != x.kind || it->second.item_size != x.item_size ||
        it->second.shape != x.shape || it->second.bytes != x.bytes)
      return false;
  }
  return true;
}

}  // namespace

OTDF_FUZZ_HARNESS(npz) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  otdf::fuzz::loads_or_refuses("npy::parse", [&] {
    const npy::Array a = npy::parse(bytes, "fuzz.npy");
    if (a.bytes.size() != a.size() * a.item_size) otdf::fuzz::fail("npy::parse", "byte count differs from the shape");
    if (a.kind != 'U') (void)a.values<double>("fuzz.npy");
  });
  const auto npz = otdf::fuzz::scratch().file("fuzz.npz");
  otdf::fuzz::write_bytes(npz, data, size);
  npy::Archive z;
  const bool loaded = otdf::fuzz::loads_or_refuses("load_npz", [&] { z = npy::load_npz(npz); });
  if (loaded) {
    for (bool compress : {false, true}) {
      const auto back_path = otdf::fuzz::scratch().file("back.npz");
      npy::Archive back;
      otdf::fuzz::loads_or_refuses("save_npz", [&] { npy::save_npz(z, back_path, compress); });
      if (!otdf::fuzz::loads_or_refuses("load_npz(save_npz(z))", [&] { back = npy::load_npz(back_path); }) ||
          !same(z, back))
        otdf::fuzz::fail("npz round trip", "save_npz / load_npz changes the archive");
    }
    otdf::fuzz::loads_or_refuses("load_npz_d4rl", [&] { (void)otdf::data::load_npz_d4rl(npz); });
  }
  return loaded;
}
