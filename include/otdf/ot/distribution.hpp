#pragma once
// Distribution of the chunk loop of a score computation over processes (algorithms.md §1.6:
// chunks are independent problems, so any split of them gives the same scores bit for bit).
//
// A ChunkDistribution says which consecutive chunks this process solves, makes every process
// agree on a failure (so none waits forever for one that failed), and completes the result
// from every process's part. SerialChunks (the default of deviation_scores) is one process
// solving everything; otdf/mpi/score_chunks.hpp (component otdf::mpi) splits the chunks over
// the ranks of an MPI communicator.
#include <algorithm>
#include <concepts>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "otdf/core/eigen.hpp"
#include "otdf/ot/chunk_report.hpp"

namespace otdf::ot {

struct ScoreResult {
  Eigen::VectorXd score;            // one per source row
  std::vector<ChunkReport> chunks;  // one per solve
};

// Chunks [first, last) of a computation, by index.
struct ChunkRange {
  Index first = 0, last = 0;
};

// Rows per solve for ScoreOptions::chunk over n rows: `chunk`, at most n; 0 = all n (the
// global mode).
inline Index chunk_rows(Index n, long long chunk) { return chunk > 0 ? std::min(static_cast<Index>(chunk), n) : n; }

// Chunks of `chunk` rows (the last one shorter, never an empty one) covering n rows.
inline Index chunk_count(Index n, Index chunk) { return chunk > 0 ? n / chunk + (n % chunk != 0 ? 1 : 0) : 0; }

// Source rows covered by the chunks of `r`.
inline Index rows_in(ChunkRange r, Index n, Index chunk) {
  return std::max<Index>(0, std::min(n, r.last * chunk) - std::min(n, r.first * chunk));
}

// Consecutive blocks of chunks for process `rank` of `size`: the first (chunks % size)
// processes take one more. One chunk (the global mode) goes to process 0.
inline ChunkRange block_of(Index chunks, int rank, int size) {
  const Index base = chunks / size, extra = chunks % size, r = rank;
  const Index first = r * base + std::min(r, extra);
  return {first, first + base + (r < extra ? 1 : 0)};
}

// local_chunks(K): the chunks of K this process solves (a consecutive block).
// is_root(): the process that writes outputs.
// agree(failure): collective; returns when no process failed, otherwise throws on every
//   process (the failing one rethrows its own exception).
// combine(result, chunk): collective; with chunks of `chunk` rows, every process's scores and
//   chunk reports into `result` on every process (each comes with its own block filled).
template <class D>
concept ChunkDistribution = requires(const D& d, Index count, std::exception_ptr failure, ScoreResult& r) {
  { d.local_chunks(count) } -> std::same_as<ChunkRange>;
  { d.is_root() } -> std::convertible_to<bool>;
  d.agree(failure);
  d.combine(r, count);
};

// Optional, for processes that each read their own inputs (MPI ranks): same_everywhere(v,
// what) is collective and throws DataError on every process unless all passed the same v (a
// fingerprint of `what`). Without it, ranks given different files would gather mismatched
// blocks, or mix scores of other data silently.
template <class D>
concept ChecksSameInputs = requires(const D& d, std::uint64_t fingerprint, const std::string& what) {
  d.same_everywhere(fingerprint, what);
};

// One process: every chunk, nothing to combine.
struct SerialChunks {
  [[nodiscard]] ChunkRange local_chunks(Index chunks) const { return {0, chunks}; }
  [[nodiscard]] bool is_root() const { return true; }
  void agree(const std::exception_ptr& failure) const {
    if (failure) std::rethrow_exception(failure);
  }
  void combine(ScoreResult&, Index) const {}
};
static_assert(ChunkDistribution<SerialChunks>);

// Runs fn() on this process and agrees on the outcome with the others: returns fn's result
// when no process failed, otherwise throws on every process. Every process must call it.
template <ChunkDistribution D, class F>
auto agreed(const D& dist, F&& fn) {
  using R = std::invoke_result_t<F&>;
  std::exception_ptr failure;
  if constexpr (std::is_void_v<R>) {
    try {
      fn();
    } catch (...) {
      failure = std::current_exception();
    }
    dist.agree(failure);
  } else {
    std::optional<R> result;
    try {
      result.emplace(fn());
    } catch (...) {
      failure = std::current_exception();
    }
    dist.agree(failure);
    return std::move(*result);
  }
}

}  // namespace otdf::ot
