#pragma once
// Turning OT deviation scores into training-time data selection: per-batch normalization,
// top-fraction filter and exponential weights (OTDF, algorithms.md §1.7), the UOTDF
// threshold rule (§6), the baselines' rules (KeepAll: IQL*, TargetOnly: IQL), a variant of
// rules chosen at run time, and a dataset-level percentile filter.
//
// A filter rule is a policy object of the agent (algo::OTDF<..., Rule>, Config::rule):
//   template <class R> concept BatchFilterRule = requires(const R& r, std::span<const double> s,
//       BatchSelection& out) { r.select(s, out); };
// select() receives the scores of one sampled source batch and fills the kept positions
// (indices into the batch) and one weight per kept sample. Two optional members state which
// data a run uses (uses_source() defaults to true, needs_scores() to uses_source()):
//   bool uses_source() const   : false = the run trains on the target data alone (IQL);
//                                the agent samples no source rows and never calls select()
//   bool needs_scores() const  : false = select() ignores the score values (KeepAll), so the
//                                agent needs no OT scores; such a rule is a baseline, and the
//                                agent then trains the plain backbone (no dataset constraint,
//                                no behavior pre-training)
// Read them through rule_uses_source(r) / rule_needs_scores(r).
#include <algorithm>
#include <cmath>
#include <concepts>
#include <numeric>
#include <type_traits>
#include <utility>
#include <span>
#include <variant>
#include <vector>

#include "otdf/core/error.hpp"

namespace otdf::ot {

struct BatchSelection {
  std::vector<int> kept;        // positions in the sampled batch, in batch order
  std::vector<double> weights;  // one per kept position
  // Work space of the rules; reused across steps so selecting allocates nothing.
  std::vector<double> normalized;
  std::vector<int> order;
  void clear() {
    kept.clear();
    weights.clear();
  }
};

template <class R>
concept BatchFilterRule = std::copy_constructible<R> &&
                          requires(const R& r, std::span<const double> scores, BatchSelection& out) {
                            r.select(scores, out);
                          };

// Whether a run with rule r samples source rows (optional member uses_source(), default true).
template <BatchFilterRule R>
constexpr bool rule_uses_source(const R& r) {
  if constexpr (requires { { r.uses_source() } -> std::convertible_to<bool>; }) return r.uses_source();
  else return true;
}
// Whether rule r reads the OT scores (optional member needs_scores(), default: whether it
// uses source rows at all); a rule
// that reads none is a baseline: no scores, no dataset constraint.
template <BatchFilterRule R>
constexpr bool rule_needs_scores(const R& r) {
  if constexpr (requires { { r.needs_scores() } -> std::convertible_to<bool>; }) return r.needs_scores();
  else return rule_uses_source(r);
}

// Whether rule r's Q loss uses the batch's mean weight on every row (optional member
// uses_batch_mean_weight(), default false): UOTDF's official broadcasting (algo/otdf.hpp).
template <BatchFilterRule R>
constexpr bool rule_batch_mean_weight(const R& r) {
  if constexpr (requires { { r.uses_batch_mean_weight() } -> std::convertible_to<bool>; })
    return r.uses_batch_mean_weight();
  else return false;
}

// c' = (c - max c) / (max c - min c), in [-1, 0]; the closest sample gets 0. A batch whose
// scores are all equal has no ordering: every sample gets 0 (the official code divides by 0).
inline void normalize_batch(std::span<const double> c, std::span<double> out) {
  otdf::detail::require(c.size() == out.size(), "normalize_batch: output size differs from input size");
  if (c.empty()) return;
  const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
  const double range = *hi - *lo;
  if (std::isinf(range)) {  // finite scores whose spread overflows (±1e308): the same ratios in halves
    const double half = *hi / 2 - *lo / 2;
    for (std::size_t i = 0; i < c.size(); ++i) out[i] = (c[i] / 2 - *hi / 2) / half;
    return;
  }
  for (std::size_t i = 0; i < c.size(); ++i) out[i] = range > 0 ? (c[i] - *hi) / range : 0.0;
}

// Positions of the k largest values into `idx`, ties broken by the lower position
// (deterministic), in increasing position order.
inline void top_k(std::span<const double> values, std::size_t k, std::vector<int>& idx) {
  if (k > values.size())
    throw InvalidArgument("top_k: k = " + std::to_string(k) + " exceeds the batch size " +
                          std::to_string(values.size()));
  idx.resize(values.size());
  std::iota(idx.begin(), idx.end(), 0);
  auto better = [&](int a, int b) { return values[a] > values[b] || (values[a] == values[b] && a < b); };
  std::nth_element(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(k), idx.end(), better);
  idx.resize(k);
  std::sort(idx.begin(), idx.end());
}
inline std::vector<int> top_k(std::span<const double> values, std::size_t k) {
  std::vector<int> idx;
  top_k(values, k, idx);
  return idx;
}

// OTDF: normalize the batch, keep the top floor(B * proportion), weight exp(c') when
// weighting is on (else 1).
struct TopFractionFilter {
  double proportion = 0.8;
  bool weighted = true;

  void validate() const {
    otdf::detail::require(proportion > 0.0 && proportion <= 1.0,
                          "proportion must be in (0, 1], got " + std::to_string(proportion));
  }

  [[nodiscard]] std::size_t kept_count(std::size_t batch) const {
    validate();
    // floor(B * xi) computed as the official int(batch_size * proportion)
    return static_cast<std::size_t>(static_cast<double>(batch) * proportion);
  }

  void select(std::span<const double> scores, BatchSelection& out) const {
    out.clear();
    out.normalized.resize(scores.size());
    normalize_batch(scores, out.normalized);
    top_k(out.normalized, kept_count(scores.size()), out.kept);
    for (int i : out.kept) out.weights.push_back(weighted ? std::exp(out.normalized[i]) : 1.0);
  }
};

// IQL*: every sampled source row, weight 1, no scores (so no dataset constraint either).
// (The "xi = 1, unweighted" OTDF ablation is TopFractionFilter{1.0, false}: it keeps the
// constraint.)
struct KeepAll {
  [[nodiscard]] static constexpr bool uses_source() { return true; }
  [[nodiscard]] static constexpr bool needs_scores() { return false; }
  void select(std::span<const double> scores, BatchSelection& out) const {
    out.clear();
    for (std::size_t i = 0; i < scores.size(); ++i) {
      out.kept.push_back(static_cast<int>(i));
      out.weights.push_back(1.0);
    }
  }
};

// UOTDF (its algo/OTDF.py train): scores are mean-normalized plan marginals; a sampled source
// row weighs min(score, clamp) when its score exceeds the threshold (1), else 0 (mask, then
// clamp). As there, every row stays in the batch: a rejected row leaves the Q loss but still
// trains the value function and the policy and enters the dataset constraint
// (keep_rejected = false drops it instead, a smaller batch). batch_mean_weight: the official
// Q loss mean(w) * mean(err^2) over the whole batch (its (2B,1,1) weights broadcast against
// (2B,1) errors); false: per sample, mean(w_i err_i^2), the evident intent.
struct ThresholdClampFilter {
  double threshold = 1.0;
  double clamp = 5.0;
  bool keep_rejected = true;
  bool batch_mean_weight = true;

  void validate() const {
    otdf::detail::require(std::isfinite(threshold), "UOTDF threshold must be finite");
    otdf::detail::require(clamp > 0 && std::isfinite(clamp),
                          "UOTDF clamp must be finite and > 0, got " + std::to_string(clamp));
  }
  [[nodiscard]] constexpr bool uses_batch_mean_weight() const { return batch_mean_weight; }
  void select(std::span<const double> scores, BatchSelection& out) const {
    out.clear();
    for (std::size_t i = 0; i < scores.size(); ++i) {
      const bool kept = scores[i] > threshold;
      if (!kept && !keep_rejected) continue;
      out.kept.push_back(static_cast<int>(i));
      out.weights.push_back(kept ? std::min(scores[i], clamp) : 0.0);
    }
  }
};

// IQL: target data only. The agent samples no source rows, so select() is never called.
struct TargetOnly {
  [[nodiscard]] static constexpr bool uses_source() { return false; }
  [[nodiscard]] static constexpr bool needs_scores() { return false; }
  void select(std::span<const double>, BatchSelection& out) const { out.clear(); }
};

// One of several rules, chosen at run time (e.g. by a command-line preset); default: the
// first alternative, default-constructed. select / uses_source / needs_scores forward to the
// held rule, so one agent type serves every alternative.
template <BatchFilterRule... R>
struct FilterRuleVariant {
  std::variant<R...> rule{};

  FilterRuleVariant() = default;
  template <class X>
    requires(std::is_same_v<X, R> || ...)
  FilterRuleVariant(X r) : rule(std::move(r)) {}  // NOLINT(google-explicit-constructor): a rule is a rule

  void select(std::span<const double> scores, BatchSelection& out) const {
    std::visit([&](const auto& r) { r.select(scores, out); }, rule);
  }
  [[nodiscard]] bool uses_source() const {
    return std::visit([](const auto& r) { return rule_uses_source(r); }, rule);
  }
  [[nodiscard]] bool needs_scores() const {
    return std::visit([](const auto& r) { return rule_needs_scores(r); }, rule);
  }
  [[nodiscard]] bool uses_batch_mean_weight() const {
    return std::visit([](const auto& r) { return rule_batch_mean_weight(r); }, rule);
  }
  void validate() const {
    std::visit(
        [](const auto& r) {
          if constexpr (requires { r.validate(); }) r.validate();
        },
        rule);
  }
  template <class X>
  [[nodiscard]] const X* get_if() const {
    return std::get_if<X>(&rule);
  }
};

static_assert(BatchFilterRule<TopFractionFilter>);
static_assert(BatchFilterRule<KeepAll>);
static_assert(BatchFilterRule<ThresholdClampFilter>);
static_assert(BatchFilterRule<TargetOnly>);
static_assert(BatchFilterRule<FilterRuleVariant<TopFractionFilter, KeepAll>>);
static_assert(rule_needs_scores(TopFractionFilter{}) && rule_uses_source(TopFractionFilter{}));
static_assert(!rule_needs_scores(KeepAll{}) && rule_uses_source(KeepAll{}));
static_assert(!rule_needs_scores(TargetOnly{}) && !rule_uses_source(TargetOnly{}));
static_assert(rule_batch_mean_weight(ThresholdClampFilter{}) && !rule_batch_mean_weight(TopFractionFilter{}));

// Dataset-level filter: the rows whose score is at or above the q-th percentile (q in
// [0, 100], linear interpolation between order statistics as numpy's default).
inline std::vector<std::size_t> percentile_filter(std::span<const double> scores, double q) {
  otdf::detail::require(q >= 0.0 && q <= 100.0, "percentile must be in [0, 100], got " + std::to_string(q));
  otdf::detail::require(!scores.empty(), "percentile_filter: no scores");
  std::vector<double> sorted(scores.begin(), scores.end());
  std::sort(sorted.begin(), sorted.end());
  const double pos = q / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double cut = sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < scores.size(); ++i)
    if (scores[i] >= cut) rows.push_back(i);
  return rows;
}

}  // namespace otdf::ot
