#pragma once
// Dataset files of either format a user passes: D4RL HDF5 (data/hdf5.hpp) or a NumPy .npz
// archive with the D4RL key names (observations, actions, rewards, terminals, optional
// timeouts and next_observations; what numpy.savez(path, **d4rl_dict) writes). The extension
// decides: .npz is NumPy, everything else HDF5. Both pass the same checks and the same
// qlearning conversion when next_observations is absent.
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "otdf/data/array_file.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"

namespace otdf::data {

namespace detail {

inline xt::xtensor<float, 2> npz_matrix(const npy::Array& a, const std::string& file, const std::string& key) {
  const std::string where = "'" + file + "': array '" + key + "'";
  if (a.shape.size() != 2) throw DataError(where + " must be 2-D (N, d), found shape " + describe_shape(a.shape));
  const auto v = a.values<float>(where);
  xt::xtensor<float, 2> out = xt::empty<float>({a.shape[0], a.shape[1]});
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

inline xt::xtensor<float, 1> npz_column(const npy::Array& a, const std::string& file, const std::string& key) {
  const std::string where = "'" + file + "': array '" + key + "'";
  if (!(a.shape.size() == 1 || (a.shape.size() == 2 && a.shape[1] == 1)))
    throw DataError(where + " must have shape (N,) or (N, 1), found " + describe_shape(a.shape));
  const auto v = a.values<float>(where);
  xt::xtensor<float, 1> out = xt::empty<float>({a.shape[0]});
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

inline ExtraArray npz_extra(const npy::Array& a, const std::string& where) {
  ExtraArray e;
  e.shape = a.shape;
  if (a.kind == 'U') {
    e.kind = ExtraArray::Kind::string;
    e.text = a.text(where);
    return e;
  }
  e.kind = a.kind == 'b'   ? ExtraArray::Kind::boolean
           : a.kind == 'f' ? (a.item_size == 4 ? ExtraArray::Kind::float32 : ExtraArray::Kind::float64)
                           : ExtraArray::Kind::int64;
  if (e.kind == ExtraArray::Kind::int64) {  // through int64: doubles would round beyond 2^53 unseen
    const auto ints = a.integers(where);
    require_exact_integers(ints, where);
    e.numbers.assign(ints.begin(), ints.end());
    return e;
  }
  e.numbers = a.values<double>(where);
  return e;
}

// An extra array as a .npy member of its own dtype (float32, float64, int64, bool), as
// save_d4rl writes it to HDF5: the file format does not change the arrays.
inline npy::Array npz_member(const ExtraArray& e) {
  auto as = [&e](auto zero) {
    std::vector<decltype(zero)> v(e.numbers.begin(), e.numbers.end());
    return npy::make_array(v.data(), e.shape);
  };
  switch (e.kind) {
    case ExtraArray::Kind::string: return npy::make_text(e.text);
    case ExtraArray::Kind::float32: return as(float{});
    case ExtraArray::Kind::int64: return as(std::int64_t{});
    case ExtraArray::Kind::boolean: {
      npy::Array a = as(std::uint8_t{});
      a.kind = 'b';  // numpy's bool: one byte, 0 or 1
      return a;
    }
    case ExtraArray::Kind::float64: break;
  }
  return npy::make_array(e.numbers.data(), e.shape);
}

}  // namespace detail

// Loads a .npz archive with the D4RL key names; other arrays are kept in `extras`.
inline TransitionDataset load_npz_d4rl(const std::filesystem::path& path, const LoadOptions& options = {}) {
  const std::string file = path.string();
  const npy::Archive z = npy::load_npz(path);
  for (const char* key : {"observations", "actions", "rewards", "terminals"})
    if (!z.count(key)) (void)npy::member(z, key, path);  // throws, listing the archive's keys
  TransitionDataset d;
  d.observations = detail::npz_matrix(z.at("observations"), file, "observations");
  d.actions = detail::npz_matrix(z.at("actions"), file, "actions");
  d.rewards = detail::npz_column(z.at("rewards"), file, "rewards");
  d.terminals = detail::npz_column(z.at("terminals"), file, "terminals");
  if (z.count("timeouts")) d.timeouts = detail::npz_column(z.at("timeouts"), file, "timeouts");
  const bool has_next = z.count("next_observations") > 0;
  if (has_next) d.next_observations = detail::npz_matrix(z.at("next_observations"), file, "next_observations");
  detail::check_loaded(d, has_next, file, options);
  static const std::set<std::string> core = {"observations", "actions", "rewards", "terminals", "timeouts",
                                             "next_observations"};
  for (const auto& [key, a] : z)
    if (!core.count(key)) d.extras[key] = detail::npz_extra(a, "'" + file + "': array '" + key + "'");
  detail::finish_loaded(d, has_next, file, options);
  return d;
}

// Writes the D4RL arrays (float32; terminals/timeouts as bool) and numeric extras to .npz.
inline void save_npz_d4rl(const TransitionDataset& d, const std::filesystem::path& path, bool compress = true) {
  d.check_shapes("dataset for '" + path.string() + "'");
  const std::size_t n = d.size();
  auto flags = [n](const xt::xtensor<float, 1>& a) {
    npy::Array f;
    f.kind = 'b';
    f.item_size = 1;
    f.shape = {n};
    for (std::size_t i = 0; i < n; ++i) f.bytes.push_back(a(i) != 0.0f ? 1 : 0);
    return f;
  };
  npy::Archive z;
  z["observations"] = npy::make_array(d.observations.data(), {n, d.obs_dim()});
  z["actions"] = npy::make_array(d.actions.data(), {n, d.act_dim()});
  z["next_observations"] = npy::make_array(d.next_observations.data(), {n, d.obs_dim()});
  z["rewards"] = npy::make_array(d.rewards.data(), {n});
  z["terminals"] = flags(d.terminals);
  if (d.timeouts) z["timeouts"] = flags(*d.timeouts);
  for (const auto& [key, e] : d.extras) z[key] = detail::npz_member(e);
  npy::save_npz(z, path, compress);
}

// Dataset files by extension: .npz = NumPy archive, anything else = D4RL HDF5.
inline TransitionDataset load_dataset(const std::filesystem::path& path, const LoadOptions& options = {}) {
  return npy::is_npz(path) ? load_npz_d4rl(path, options) : load_d4rl(path, options);
}
// A dataset file read as one domain of a TransitionsPlan (features.hpp): converted at load for
// the qlearning readings, and, for every reading that takes s' = observations[i+1], checked to
// follow its episodes first (LoadOptions::require_episode_order). What the programs load with;
// a library user who pairs load_dataset with NextObs::shifted skips the check.
inline TransitionDataset load_for_reading(const std::filesystem::path& path, const DomainReading& reading,
                                          LoadOptions options = {}) {
  options.qlearning = reading.qlearning;
  options.require_episode_order = reading.qlearning || reading.mode == NextObs::shifted;
  return load_dataset(path, options);
}

inline void save_dataset(const TransitionDataset& d, const std::filesystem::path& path) {
  if (npy::is_npz(path)) save_npz_d4rl(d, path);
  else save_d4rl(d, path);
}

}  // namespace otdf::data
