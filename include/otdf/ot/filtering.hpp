#pragma once
// Turning OT deviation scores into training-time data selection: per-batch normalization,
// top-fraction filter and exponential weights (OTDF, algorithms.md §1.7), the UOTDF
// threshold rule (§6), and a dataset-level percentile filter.
//
// A filter rule is a policy for the trainer:
//   template <class R> concept BatchFilterRule = requires(const R& r, std::span<const double> s,
//       BatchSelection& out) { r.select(s, out); };
// select() receives the scores of one sampled source batch and fills the kept positions
// (indices into the batch) and one weight per kept sample.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <numeric>
#include <span>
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
concept BatchFilterRule = requires(const R& r, std::span<const double> scores, BatchSelection& out) {
  r.select(scores, out);
};

// c' = (c - max c) / (max c - min c), in [-1, 0]; the closest sample gets 0. A batch whose
// scores are all equal has no ordering: every sample gets 0 (the official code divides by 0).
inline void normalize_batch(std::span<const double> c, std::span<double> out) {
  otdf::detail::require(c.size() == out.size(), "normalize_batch: output size differs from input size");
  if (c.empty()) return;
  const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
  const double range = *hi - *lo;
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

  [[nodiscard]] std::size_t kept_count(std::size_t batch) const {
    otdf::detail::require(proportion > 0.0 && proportion <= 1.0,
            "proportion must be in (0, 1], got " + std::to_string(proportion));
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

// No filter, weight 1 (IQL* and the xi = 1 ablation without weights).
struct KeepAll {
  void select(std::span<const double> scores, BatchSelection& out) const {
    out.clear();
    for (std::size_t i = 0; i < scores.size(); ++i) {
      out.kept.push_back(static_cast<int>(i));
      out.weights.push_back(1.0);
    }
  }
};

// UOTDF: scores are mean-normalized plan marginals; keep samples whose weight exceeds the
// threshold (1), weight = min(score, clamp) per sample (the intended per-sample weighting).
struct ThresholdClampFilter {
  double threshold = 1.0;
  double clamp = 5.0;
  void select(std::span<const double> scores, BatchSelection& out) const {
    out.clear();
    for (std::size_t i = 0; i < scores.size(); ++i)
      if (scores[i] > threshold) {
        out.kept.push_back(static_cast<int>(i));
        out.weights.push_back(std::min(scores[i], clamp));
      }
  }
};

static_assert(BatchFilterRule<TopFractionFilter>);
static_assert(BatchFilterRule<KeepAll>);
static_assert(BatchFilterRule<ThresholdClampFilter>);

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
