#pragma once
// Transition features for optimal transport: rows x = [s, a, s'] (OTDF's order), in double.
#include "otdf/core/eigen.hpp"
#include <array>
#include <string>
#include <string_view>

#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/data/transitions.hpp"

namespace otdf::data {

// Where s' comes from. `stored`: the file's next_observations, every row. `shifted`: the
// official OTDF target loader, s' = observations[i+1] with the last row dropped.
enum class NextObs { stored, shifted };

}  // namespace otdf::data

template <>
struct otdf::EnumNames<otdf::data::NextObs> {
  static constexpr const char* parameter = "next_obs";
  static constexpr std::array<EnumName<data::NextObs>, 2> names{
      {{data::NextObs::stored, "stored"}, {data::NextObs::shifted, "shifted"}}};
};

namespace otdf::data {

// How both domains' transitions are read: the config key `next_obs` and `otdf score
// --next-obs`. `stored` / `shifted`: that NextObs for both files. `qlearning`: both files
// converted as d4rl.qlearning_dataset (s' = observations[i+1]; time-limit rows and the last
// row dropped), even when they have next_observations. `official`: the official OTDF code's
// loaders, the source through d4rl.qlearning_dataset and the target shifted
// (utils.call_tar_dataset), which also bootstraps across the target's episode ends.
enum class TransitionsPlan { stored, shifted, qlearning, official };

// The programs' default (`otdf train`'s next_obs, `otdf score --next-obs`, otdf.score): the
// official code's loaders, as the project's rule for official code against paper asks (the
// paper's s' is the true next state everywhere: `stored`, an option; docs/algorithms.md).
inline constexpr TransitionsPlan default_transitions_plan = TransitionsPlan::official;

}  // namespace otdf::data

template <>
struct otdf::EnumNames<otdf::data::TransitionsPlan> {
  using P = otdf::data::TransitionsPlan;
  static constexpr const char* parameter = "next_obs";
  static constexpr std::array<EnumName<P>, 4> names{
      {{P::stored, "stored"}, {P::shifted, "shifted"}, {P::qlearning, "qlearning"}, {P::official, "official"}}};
};

namespace otdf::data {

using otdf::to_string;

// One domain's reading under a plan: convert at load (LoadOptions::qlearning), then s' by `mode`.
struct DomainReading {
  bool qlearning = false;
  NextObs mode = NextObs::stored;
};
inline DomainReading source_reading(TransitionsPlan p) {
  if (p == TransitionsPlan::qlearning || p == TransitionsPlan::official) return {true, NextObs::stored};
  return {false, p == TransitionsPlan::shifted ? NextObs::shifted : NextObs::stored};
}
inline DomainReading target_reading(TransitionsPlan p) {
  if (p == TransitionsPlan::official) return {false, NextObs::shifted};
  return source_reading(p);
}
// "unknown next_obs 'x' (expected stored, shifted, qlearning or official)" otherwise.
inline TransitionsPlan parse_transitions_plan(std::string_view s) { return parse_enum<TransitionsPlan>(s); }

// Number of feature rows the dataset yields under `mode`.
inline std::size_t feature_rows(const TransitionView& d, NextObs mode) {
  return mode == NextObs::stored ? d.size() : (d.size() > 0 ? d.size() - 1 : 0);
}

// N x (2 obs_dim + act_dim) feature matrix [s, a, s'].
inline RowMatrix<double> transition_features(const TransitionView& d, NextObs mode = NextObs::stored) {
  const auto n = static_cast<Eigen::Index>(feature_rows(d, mode));
  if (n == 0) throw DataError("cannot build transition features: the dataset has too few rows");
  const auto od = static_cast<Eigen::Index>(d.obs_dim()), ad = static_cast<Eigen::Index>(d.act_dim());
  RowMatrix<double> x(n, 2 * od + ad);
  x.leftCols(od) = d.obs().topRows(n).cast<double>();
  x.middleCols(od, ad) = d.act().topRows(n).cast<double>();
  if (mode == NextObs::stored) x.rightCols(od) = d.next_obs().cast<double>();
  else x.rightCols(od) = d.obs().bottomRows(n).cast<double>();
  return x;
}

// Content hash of a feature matrix (shape + values); ties a score file to its data.
inline std::string feature_hash(const RowMatrix<double>& x) {
  Fnv1a64 h;
  const auto rows = static_cast<std::int64_t>(x.rows()), cols = static_cast<std::int64_t>(x.cols());
  h.update_value(rows);
  h.update_value(cols);
  h.update(x.data(), sizeof(double) * static_cast<std::size_t>(x.size()));
  return h.hex();
}

}  // namespace otdf::data
