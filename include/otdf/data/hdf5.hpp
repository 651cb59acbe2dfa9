#pragma once
// D4RL-layout HDF5 datasets: load (with validation and the qlearning_dataset conversion of
// raw files) and atomic save. Component: otdf::hdf5.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/data/episode_order.hpp"
#include "otdf/data/h5file.hpp"

namespace otdf::data {

struct LoadOptions {
  // Rows per episode used to find time-limit rows of raw files that have no 'timeouts' key
  // (d4rl.qlearning_dataset's max_episode_steps rule).
  std::size_t max_episode_steps = 1000;
  // Reject NaN/Inf values (the error names the key and the first bad row).
  bool require_finite = true;
  // Finite values of observations, actions, rewards or next_observations beyond this
  // magnitude are suspicious (the 36 D4RL-style target datasets stay far below it): a warning
  // names the file, the key, the count and the first such row; the load goes on. 0 = off.
  double warn_magnitude = 1e6;
  // Where such warnings go; empty = stderr ("otdf: warning: ...").
  std::function<void(const std::string&)> warn;
  // Convert like d4rl.qlearning_dataset even when the file has next_observations (the
  // official OTDF code reads its source so: data::TransitionsPlan::official).
  bool qlearning = false;
  // Refuse a file whose stored next_observations show rows out of episode order
  // (data/episode_order.hpp), for a reading that takes s' = observations[i+1]; the qlearning
  // conversion always checks. A file without next_observations has nothing to show.
  bool require_episode_order = false;

  [[nodiscard]] static LoadOptions with_qlearning(bool on) {
    LoadOptions o;
    o.qlearning = on;
    return o;
  }
};

namespace detail {

inline std::string describe_shape(const std::vector<std::size_t>& s) {
  std::string out = "(";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + (s.size() == 1 ? ",)" : ")");
}

inline xt::xtensor<float, 2> read_matrix(const h5::File& f, const std::string& key) {
  const auto shape = f.shape(key);
  if (shape.size() != 2)
    throw DataError("'" + f.path() + "': dataset '" + key + "' must be 2-D (N, d), found shape " + describe_shape(shape));
  auto values = f.read<float>(key);
  xt::xtensor<float, 2> out = xt::empty<float>({shape[0], shape[1]});
  std::copy(values.begin(), values.end(), out.begin());
  return out;
}

// Accepts (N,) or (N, 1); terminals may be float, int or h5py's bool enum.
inline xt::xtensor<float, 1> read_column(const h5::File& f, const std::string& key) {
  const auto shape = f.shape(key);
  if (!(shape.size() == 1 || (shape.size() == 2 && shape[1] == 1)))
    throw DataError("'" + f.path() + "': dataset '" + key + "' must have shape (N,) or (N, 1), found " + describe_shape(shape));
  auto values = f.read<float>(key);
  xt::xtensor<float, 1> out = xt::empty<float>({shape[0]});
  std::copy(values.begin(), values.end(), out.begin());
  return out;
}

template <class Array>
void require_finite(const Array& a, std::size_t row_width, const std::string& file, const std::string& key) {
  const float* p = a.data();
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!std::isfinite(p[k]))
      throw DataError("'" + file + "': dataset '" + key + "' has a non-finite value (" + std::to_string(p[k]) +
                      ") in row " + std::to_string(k / row_width));
}

template <class Array>
void warn_magnitude(const Array& a, std::size_t row_width, const std::string& file, const std::string& key,
                    const LoadOptions& options) {
  if (!(options.warn_magnitude > 0)) return;
  const float* p = a.data();
  std::size_t count = 0, first = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::isfinite(p[k]) && std::fabs(static_cast<double>(p[k])) > options.warn_magnitude && count++ == 0) first = k;
  if (count == 0) return;
  char bound[32], value[32];
  std::snprintf(bound, sizeof bound, "%g", options.warn_magnitude);
  std::snprintf(value, sizeof value, "%g", static_cast<double>(p[first]));
  const std::string m = "'" + file + "': dataset '" + key + "' has " + std::to_string(count) +
                        " value(s) of magnitude beyond " + bound + ", the first in row " +
                        std::to_string(first / std::max<std::size_t>(row_width, 1)) + " (" + value + ")";
  if (options.warn) options.warn(m);
  else std::fprintf(stderr, "otdf: warning: %s\n", m.c_str());
}

inline void require_flags(const xt::xtensor<float, 1>& a, const std::string& file, const std::string& key) {
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a(k) != 0.0f && a(k) != 1.0f)
      throw DataError("'" + file + "': dataset '" + key + "' must hold 0/1 flags, row " + std::to_string(k) +
                      " holds " + std::to_string(a(k)));
}

inline ExtraArray read_extra(const h5::File& f, const std::string& key) {
  ExtraArray e;
  e.shape = f.shape(key);
  switch (f.type_class(key)) {
    case H5T_STRING:
      e.kind = ExtraArray::Kind::string;
      e.text = f.read_string(key);
      return e;
    case H5T_ENUM: e.kind = ExtraArray::Kind::boolean; break;
    case H5T_INTEGER: e.kind = ExtraArray::Kind::int64; break;
    case H5T_FLOAT:
      e.kind = f.element_size(key) == 4 ? ExtraArray::Kind::float32 : ExtraArray::Kind::float64;
      break;
    default: throw DataError("'" + f.path() + "': dataset '" + key + "' has an unsupported type");
  }
  if (e.kind == ExtraArray::Kind::int64) {  // through int64: doubles would round beyond 2^53 unseen
    const auto ints = f.read<std::int64_t>(key);
    require_exact_integers(ints, "'" + f.path() + "': dataset '" + key + "'");
    e.numbers.assign(ints.begin(), ints.end());
    return e;
  }
  e.numbers = f.read<double>(key);
  return e;
}

inline ExtraArray read_root_attribute(const h5::File& f, const std::string& key) {
  ExtraArray e;
  try {
    e.kind = ExtraArray::Kind::string;
    e.text = f.attribute_string("/", key);
  } catch (const DataError&) {
    e.kind = f.attribute_is_integer("/", key) ? ExtraArray::Kind::int64 : ExtraArray::Kind::float64;
    if (e.kind == ExtraArray::Kind::int64) {
      const auto ints = f.attribute_numbers<std::int64_t>("/", key);
      require_exact_integers(ints, "'" + f.path() + "': attribute '" + key + "'");
      e.numbers.assign(ints.begin(), ints.end());
    } else {
      e.numbers = f.attribute_numbers<double>("/", key);
    }
    e.shape = {e.numbers.size()};
  }
  return e;
}

// d4rl.qlearning_dataset: s' = s[i+1] for i < N-1; rows ending an episode by time limit
// (timeouts[i], or every max_episode_steps-th row without a timeouts key) are dropped.
inline void convert_qlearning(TransitionDataset& d, std::size_t max_episode_steps) {
  const std::size_t n = d.size();
  std::vector<std::size_t> keep;
  keep.reserve(n);
  std::size_t episode_step = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const bool final_timestep = d.timeouts ? (*d.timeouts)(i) != 0.0f : episode_step == max_episode_steps - 1;
    if (final_timestep) {
      episode_step = 0;
      continue;
    }
    if (d.terminals(i) != 0.0f) episode_step = 0;  // as d4rl: reset, then counted: the next row is step 1
    keep.push_back(i);
    ++episode_step;
  }
  const std::size_t k = keep.size(), od = d.obs_dim(), ad = d.act_dim();
  TransitionDataset out;
  out.observations = xt::empty<float>({k, od});
  out.next_observations = xt::empty<float>({k, od});
  out.actions = xt::empty<float>({k, ad});
  out.rewards = xt::empty<float>({k});
  out.terminals = xt::empty<float>({k});
  out.timeouts = xt::xtensor<float, 1>(xt::zeros<float>({k}));
  for (std::size_t r = 0; r < k; ++r) {
    const std::size_t i = keep[r];
    for (std::size_t c = 0; c < od; ++c) {
      out.observations(r, c) = d.observations(i, c);
      out.next_observations(r, c) = d.observations(i + 1, c);
    }
    for (std::size_t c = 0; c < ad; ++c) out.actions(r, c) = d.actions(i, c);
    out.rewards(r) = d.rewards(i);
    out.terminals(r) = d.terminals(i);
  }
  out.root_attributes = std::move(d.root_attributes);
  out.extras = std::move(d.extras);
  // Per-row extras (infos/*) no longer align with the converted rows; keep only the rest.
  for (auto it = out.extras.begin(); it != out.extras.end();)
    it = (!it->second.shape.empty() && it->second.shape[0] == n) ? out.extras.erase(it) : std::next(it);
  d = std::move(out);
}

// The checks every loaded dataset passes, whatever its file format: not empty, consistent
// shapes, finite values, 0/1 flags; warnings for suspicious magnitudes.
inline void check_loaded(TransitionDataset& d, bool has_next, const std::string& file, const LoadOptions& options) {
  if (d.size() == 0) throw DataError("'" + file + "': dataset 'observations' is empty");
  if (!has_next) d.next_observations = d.observations;  // placeholder for the shape check
  d.check_shapes("'" + file + "'");

  if (options.require_finite) {
    detail::require_finite(d.observations, d.obs_dim(), file, "observations");
    detail::require_finite(d.actions, d.act_dim(), file, "actions");
    detail::require_finite(d.rewards, 1, file, "rewards");
    if (has_next) detail::require_finite(d.next_observations, d.obs_dim(), file, "next_observations");
  }
  detail::warn_magnitude(d.observations, d.obs_dim(), file, "observations", options);
  detail::warn_magnitude(d.actions, d.act_dim(), file, "actions", options);
  detail::warn_magnitude(d.rewards, 1, file, "rewards", options);
  if (has_next) detail::warn_magnitude(d.next_observations, d.obs_dim(), file, "next_observations", options);
  detail::require_flags(d.terminals, file, "terminals");
  if (d.timeouts) detail::require_flags(*d.timeouts, file, "timeouts");
}

// A file without next_observations (or any, with LoadOptions::qlearning) becomes
// transitions like d4rl.qlearning_dataset.
inline void convert_loaded(TransitionDataset& d, const std::string& file, const LoadOptions& options) {
  if (d.size() < 2)
    throw DataError("'" + file + "': the qlearning conversion (s' = observations[i+1]) needs at least 2 rows");
  convert_qlearning(d, options.max_episode_steps);
  if (d.size() == 0) throw DataError("'" + file + "': no transitions left after the qlearning conversion");
}

// What every loader does once the arrays passed check_loaded: the episode-order check of the
// stored next_observations where a reading replaces them, then the conversion.
inline void finish_loaded(TransitionDataset& d, bool has_next, const std::string& file, const LoadOptions& options) {
  if (has_next && (options.qlearning || options.require_episode_order))
    require_episode_order(d, d.timeouts ? d.timeouts->data() : nullptr, "'" + file + "'");
  if (!has_next || options.qlearning) convert_loaded(d, file, options);
}

}  // namespace detail

// Loads a D4RL-layout HDF5 file. Required: observations, actions, rewards, terminals;
// next_observations when present (else the file is converted like d4rl.qlearning_dataset);
// timeouts optional. Everything else in the file is kept in `extras` / `root_attributes`.
inline TransitionDataset load_d4rl(const std::filesystem::path& path, const LoadOptions& options = {}) {
  const h5::File f(path, h5::File::Mode::read);
  const std::string file = path.string();
  for (const char* key : {"observations", "actions", "rewards", "terminals"})
    if (!f.has(key)) throw DataError("'" + file + "': missing dataset '" + std::string(key) + "'");

  TransitionDataset d;
  d.observations = detail::read_matrix(f, "observations");
  d.actions = detail::read_matrix(f, "actions");
  d.rewards = detail::read_column(f, "rewards");
  d.terminals = detail::read_column(f, "terminals");
  if (f.has("timeouts")) d.timeouts = detail::read_column(f, "timeouts");
  const bool has_next = f.has("next_observations");
  if (has_next) d.next_observations = detail::read_matrix(f, "next_observations");

  detail::check_loaded(d, has_next, file, options);
  static const std::set<std::string> core = {"observations", "actions", "rewards", "terminals", "timeouts",
                                             "next_observations"};
  for (const auto& key : f.dataset_paths())
    if (!core.count(key)) d.extras[key] = detail::read_extra(f, key);
  for (const auto& key : f.attribute_names("/")) d.root_attributes[key] = detail::read_root_attribute(f, key);

  detail::finish_loaded(d, has_next, file, options);
  return d;
}

// Writes `d` in the D4RL layout (float32 arrays, rewards (N,), terminals/timeouts as
// h5py bool enums, gzip), extras and root attributes included. Atomic: temp file + rename.
inline void save_d4rl(const TransitionDataset& d, const std::filesystem::path& path, int gzip = 4) {
  d.check_shapes("dataset for '" + path.string() + "'");
  h5::write_file(path, [&](h5::File& f) {
    const std::size_t n = d.size();
    f.write("observations", d.observations.data(), {n, d.obs_dim()}, gzip);
    f.write("actions", d.actions.data(), {n, d.act_dim()}, gzip);
    f.write("next_observations", d.next_observations.data(), {n, d.obs_dim()}, gzip);
    f.write("rewards", d.rewards.data(), {n}, gzip);
    auto flags = [](const xt::xtensor<float, 1>& a) {
      std::vector<std::uint8_t> v(a.size());
      for (std::size_t i = 0; i < a.size(); ++i) v[i] = a(i) != 0.0f;
      return v;
    };
    f.write_bool("terminals", flags(d.terminals), gzip);
    if (d.timeouts) f.write_bool("timeouts", flags(*d.timeouts), gzip);
    for (const auto& [key, e] : d.extras) {
      switch (e.kind) {
        case ExtraArray::Kind::string: f.write_string(key, e.text); break;
        case ExtraArray::Kind::boolean: {
          std::vector<std::uint8_t> v(e.numbers.begin(), e.numbers.end());
          f.write_bool(key, v, gzip);
          break;
        }
        case ExtraArray::Kind::int64: {
          std::vector<std::int64_t> v(e.numbers.begin(), e.numbers.end());
          f.write(key, v.data(), e.shape, gzip);
          break;
        }
        case ExtraArray::Kind::float32: {
          std::vector<float> v(e.numbers.begin(), e.numbers.end());
          f.write(key, v.data(), e.shape, gzip);
          break;
        }
        case ExtraArray::Kind::float64: f.write(key, e.numbers.data(), e.shape, gzip); break;
      }
    }
    for (const auto& [key, e] : d.root_attributes) {
      if (e.kind == ExtraArray::Kind::string) {
        f.set_attribute("/", key, e.text);
      } else if (e.kind == ExtraArray::Kind::int64) {  // integers stay integers (seeds, counts)
        const std::vector<std::int64_t> v(e.numbers.begin(), e.numbers.end());
        if (v.size() == 1) f.set_attribute("/", key, v[0]);
        else f.set_attribute_array("/", key, v);
      } else if (e.numbers.size() == 1) {
        f.set_attribute("/", key, e.numbers[0]);
      } else {
        f.set_attribute_array("/", key, e.numbers);
      }
    }
  });
}

}  // namespace otdf::data
