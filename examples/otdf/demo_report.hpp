#pragma once
// The numbers `otdf demo` reports about the OT filter on a mixed source (rows of the target
// dynamics = positives, rows of other dynamics = negatives):
//  * roc_auc: the exact ROC AUC of the scores, i.e. the Mann-Whitney U statistic over
//    n_pos * n_neg (a tie between a positive and a negative counts one half): the
//    probability that a random matching row scores above a random other row;
//  * simulate_batch_filter: the per-batch rule exactly as training applies it (batches drawn
//    uniformly with replacement through rl::sample_rows, the batch's scores handed to the
//    filter rule, e.g. ot::TopFractionFilter), counting sampled and kept rows per group.
// No I/O here (tests/algo/test_demo_report.cpp checks both on analytic cases).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/ot/filtering.hpp"
#include "otdf/rl/transition_buffer.hpp"

namespace otdf::cli::demo {

// ROC AUC of `scores` for the rows whose label is 1 against the rows whose label is 0
// (higher score = ranked first). Other labels are ignored (so one call can compare the
// positives with a subset of the negatives by relabelling the rest, e.g. to -1).
inline double roc_auc(std::span<const double> scores, std::span<const int> labels) {
  if (scores.size() != labels.size())
    throw InvalidArgument("roc_auc: " + std::to_string(scores.size()) + " scores but " + std::to_string(labels.size()) +
                          " labels");
  std::vector<std::size_t> idx;
  idx.reserve(scores.size());
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (labels[i] != 0 && labels[i] != 1) continue;
    if (!std::isfinite(scores[i]))
      throw InvalidArgument("roc_auc: score of row " + std::to_string(i) + " is not finite");
    idx.push_back(i);
  }
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return scores[a] < scores[b]; });
  // Twice U, in integers: each positive gains 2 per negative strictly below it and 1 per
  // negative tied with it. Exact while 2 * n_pos * n_neg < 2^64.
  std::uint64_t n_pos = 0, n_neg = 0, twice_u = 0;
  for (std::size_t g = 0; g < idx.size();) {
    std::size_t e = g;
    std::uint64_t p = 0, q = 0;
    for (; e < idx.size() && scores[idx[e]] == scores[idx[g]]; ++e) (labels[idx[e]] == 1 ? p : q) += 1;
    twice_u += p * (2 * n_neg + q);
    n_pos += p;
    n_neg += q;
    g = e;
  }
  if (n_pos == 0 || n_neg == 0)
    throw InvalidArgument("roc_auc: needs rows of both labels (" + std::to_string(n_pos) + " with label 1, " +
                          std::to_string(n_neg) + " with label 0)");
  return static_cast<double>(twice_u) / (2.0 * static_cast<double>(n_pos) * static_cast<double>(n_neg));
}

// Sampled and kept rows (and the summed weights of the kept rows) per group over `batches`
// simulated source batches.
struct FilterStats {
  long long batch = 0, batches = 0;
  std::vector<long long> sampled, kept;
  std::vector<double> weight_sum;
  [[nodiscard]] double kept_fraction(std::size_t g) const {
    return sampled.at(g) > 0 ? static_cast<double>(kept.at(g)) / static_cast<double>(sampled.at(g)) : std::nan("");
  }
  // Mean weight of the kept rows of group g (exp(normalized score) under OTDF's rule).
  [[nodiscard]] double mean_weight(std::size_t g) const {
    return kept.at(g) > 0 ? weight_sum.at(g) / static_cast<double>(kept.at(g)) : std::nan("");
  }
};

// `group[i]` in [0, groups) is the group of row i. Draws each batch as training does
// (rl::sample_rows: one rng.below(N) per row), gives the batch's scores to `rule`.
template <ot::BatchFilterRule Rule>
FilterStats simulate_batch_filter(std::span<const double> scores, std::span<const int> group, int groups,
                                  const Rule& rule, long long batch, long long batches, Rng& rng) {
  if (scores.size() != group.size())
    throw InvalidArgument("simulate_batch_filter: " + std::to_string(scores.size()) + " scores but " +
                          std::to_string(group.size()) + " group labels");
  if (scores.empty()) throw InvalidArgument("simulate_batch_filter: no rows");
  if (groups < 1) throw InvalidArgument("simulate_batch_filter: groups must be >= 1");
  if (batch < 1 || batches < 1)
    throw InvalidArgument("simulate_batch_filter: batch (" + std::to_string(batch) + ") and batches (" +
                          std::to_string(batches) + ") must be >= 1");
  for (std::size_t i = 0; i < group.size(); ++i)
    if (group[i] < 0 || group[i] >= groups)
      throw InvalidArgument("simulate_batch_filter: row " + std::to_string(i) + " has group " +
                            std::to_string(group[i]) + ", expected 0.." + std::to_string(groups - 1));
  FilterStats s;
  s.batch = batch;
  s.batches = batches;
  const auto G = static_cast<std::size_t>(groups);
  s.sampled.assign(G, 0);
  s.kept.assign(G, 0);
  s.weight_sum.assign(G, 0.0);
  std::vector<otdf::Index> rows;
  std::vector<double> batch_scores(static_cast<std::size_t>(batch));
  ot::BatchSelection selection;
  for (long long b = 0; b < batches; ++b) {
    rl::sample_rows(rng, static_cast<otdf::Index>(scores.size()), static_cast<otdf::Index>(batch), rows);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto r = static_cast<std::size_t>(rows[i]);
      batch_scores[i] = scores[r];
      ++s.sampled[static_cast<std::size_t>(group[r])];
    }
    rule.select(batch_scores, selection);
    for (std::size_t j = 0; j < selection.kept.size(); ++j) {
      const auto g = static_cast<std::size_t>(group[static_cast<std::size_t>(rows[static_cast<std::size_t>(selection.kept[j])])]);
      ++s.kept[g];
      s.weight_sum[g] += selection.weights[j];
    }
  }
  return s;
}

}  // namespace otdf::cli::demo
