// Fuzz harness: the D4RL dataset loader (data::load_d4rl) on structure-aware inputs: the
// input is a recipe (h5_recipe.hpp) for a valid HDF5 file whose keys, ranks, shapes, dtypes,
// row counts, layouts, values (NaN, Inf, huge), extra datasets and root attributes vary.
// A file that loads must satisfy the loader's promises (consistent shapes, finite values
// when required, 0/1 flags) and survive save_d4rl -> load_d4rl unchanged.
// Raw-byte mutation of HDF5 files is the separate opt-in harness fuzz_hdf5_raw.
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "h5_recipe.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"

namespace {

using otdf::fuzz::h5r::DT;

const char* const core_keys[6] = {"observations", "actions", "rewards", "terminals", "next_observations", "timeouts"};

void check_loaded(const otdf::data::TransitionDataset& d, const otdf::data::LoadOptions& opt, const std::string& path) {
  using otdf::fuzz::fail;
  d.check_shapes("loaded");
  if (d.size() == 0) fail("load_d4rl", "loaded an empty dataset");
  auto all_finite = [](const auto& a) {
    for (std::size_t k = 0; k < a.size(); ++k)
      if (!std::isfinite(a.data()[k])) return false;
    return true;
  };
  if (opt.require_finite && !(all_finite(d.observations) && all_finite(d.actions) && all_finite(d.rewards) &&
                              all_finite(d.next_observations)))
    fail("load_d4rl", "loaded non-finite values with require_finite");
  for (std::size_t i = 0; i < d.size(); ++i)
    if (d.terminals(i) != 0.0f && d.terminals(i) != 1.0f) fail("load_d4rl", "terminals not 0/1");
  if (d.obs_dim() > 0 && opt.require_finite) {
    const auto x = otdf::data::transition_features(d);
    (void)otdf::data::feature_hash(x);
  }
  // Round trip through the writer.
  const std::string again = path + ".again.hdf5";
  otdf::data::save_d4rl(d, again, 0);
  const auto e = otdf::data::load_d4rl(again, opt);
  auto same = [](const auto& a, const auto& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t k = 0; k < a.size(); ++k)
      if (std::memcmp(&a.data()[k], &b.data()[k], sizeof(float)) != 0) return false;
    return true;
  };
  if (!same(d.observations, e.observations) || !same(d.actions, e.actions) || !same(d.rewards, e.rewards) ||
      !same(d.next_observations, e.next_observations) || !same(d.terminals, e.terminals))
    fail("save_d4rl/load_d4rl", "the round trip changed the transition arrays");
  if (d.extras.size() != e.extras.size()) fail("save_d4rl/load_d4rl", "the round trip changed the extras");
}

}  // namespace

OTDF_FUZZ_HARNESS(d4rl) {
  using namespace otdf::fuzz::h5r;
  otdf::fuzz::ByteReader r(data, size);
  const std::uint8_t head = r.u8();
  otdf::data::LoadOptions opt;
  opt.warn = [](const std::string& m) {  // magnitude warnings: exercised, not printed
    if (m.find("beyond") == std::string::npos) otdf::fuzz::fail("load_d4rl", "warning without its bound: " + m);
  };
  if (head & 0x40) opt.max_episode_steps = r.u8();
  if (head & 0x20) opt.require_finite = false;
  const std::size_t n = (head & 0x80) ? r.u16() % 4097 : r.u8() % 48;
  const std::size_t obs_dim = r.u8() % 7, act_dim = r.u8() % 5;
  const std::uint8_t present = r.u8();

  const std::string path = otdf::fuzz::scratch().file("d4rl.hdf5").string();
  {
    Writer w(path);
    for (int k = 0; k < 6; ++k) {
      if (!(present & (1u << k))) continue;
      const std::uint8_t spec = r.u8();
      const bool matrix = k == 0 || k == 1 || k == 4;
      const bool flags = k == 3 || k == 5;
      static constexpr DT dt_table[8] = {DT::f32, DT::f64, DT::f32, DT::i64, DT::boolean, DT::string, DT::compound, DT::i32};
      DT dt = dt_table[spec & 7];
      if (flags && dt == DT::f32 && (spec & 8)) dt = DT::boolean;  // the D4RL encoding of flags
      const std::size_t width = k == 1 ? act_dim : obs_dim;
      hsize_t rows = n;
      int layout = (spec >> 6) % 3;
      switch (r.u8() % 8) {
        case 0: rows = n + static_cast<std::int8_t>(r.u8()); break;          // row-count mismatch (may wrap)
        case 1: rows = (hsize_t{1} << 31) + r.u8(); layout = 3; break;   // declared huge, never written
        default: break;
      }
      if (rows > (hsize_t{1} << 40)) rows = 0;
      std::vector<hsize_t> dims;
      bool scalar = false;
      switch ((spec >> 3) & 7) {
        case 5: dims = {rows, static_cast<hsize_t>(width), 2}; break;  // one rank too many
        case 6: scalar = true; break;
        case 7: dims = matrix ? std::vector<hsize_t>{rows} : std::vector<hsize_t>{rows, 2}; break;
        case 4: if (!matrix) { dims = {rows, 1}; break; } [[fallthrough]];
        default: dims = matrix ? std::vector<hsize_t>{rows, static_cast<hsize_t>(width)} : std::vector<hsize_t>{rows};
      }
      hsize_t total = scalar ? 1 : 1;
      for (auto d : dims) total *= d;
      std::vector<double> values(static_cast<std::size_t>(std::min<hsize_t>(total, 1u << 20)));
      const std::uint8_t s = r.u8();
      for (std::size_t i = 0; i < values.size(); ++i)
        values[i] = flags ? static_cast<double>(((i + s) % 7) == 0) : static_cast<double>((i * 31 + s) % 17) * 0.25 - 2.0;
      const int inject = r.u8() % 4;
      for (int j = 0; j < inject && !values.empty(); ++j) {
        const std::size_t pos = r.u16() % values.size();
        const std::uint8_t code = r.u8();
        values[pos] = special_value(code, r.u8());
      }
      w.dataset(core_keys[k], dt, dims, values, layout, scalar);
    }
    // Extra datasets (kept verbatim by the loader) of every kind.
    static const char* const extra_names[8] = {"infos/qpos", "metadata/algorithm", "infos/action_log_probs", "extra",
                                               "a/b/c/d", "metadata/policy/fc0/weight", "rewards_extra", "timeouts2"};
    const int extras = r.u8() % 4;
    for (int j = 0; j < extras; ++j) {
      const std::uint8_t kind = r.u8();
      const DT dt = static_cast<DT>(kind % n_dtypes);
      std::vector<hsize_t> dims;
      bool scalar = false;
      switch ((kind >> 3) % 4) {
        case 0: scalar = true; break;
        case 1: dims = {static_cast<hsize_t>(r.u8() % 2 ? n : r.u8() % 5)}; break;
        case 2: dims = {n, 3}; break;
        default: dims = {2, 2, 2}; break;
      }
      int layout = (kind >> 5) % 4;
      if (layout == 3 && (kind & 0x80)) dims = {hsize_t{1} << 34};  // huge declared extra, never written
      std::vector<double> values{static_cast<double>(kind), 1.5, -2.0};
      w.dataset(extra_names[r.u8() % 8], dt, dims, values, layout, scalar);
    }
    // Root attributes of every kind.
    static const char* const attr_names[5] = {"env", "seed", "algorithm", "source_rows", "x"};
    const int attrs = r.u8() % 4;
    for (int j = 0; j < attrs; ++j) {
      const std::uint8_t kind = r.u8();
      std::vector<double> values{static_cast<double>(kind), 0.25};
      w.attribute(attr_names[r.u8() % 5], static_cast<DT>(kind % n_dtypes), (kind >> 4) % 5, values, (kind >> 3) & 1);
    }
  }
  return otdf::fuzz::loads_or_refuses("load_d4rl", [&] { check_loaded(otdf::data::load_d4rl(path, opt), opt, path); });
}
