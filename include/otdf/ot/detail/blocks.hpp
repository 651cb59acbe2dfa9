#pragma once
// Fixed-size row blocks: every blockwise computation in otdf::ot cuts the rows into blocks of
// a size that depends only on the problem (never on the thread count), computes one result
// per block, and combines block results in block order. That makes every result
// independent of the number of threads and of the OpenMP schedule.
#include <algorithm>
#include <vector>

#include "otdf/core/eigen.hpp"
#include <omp.h>

#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"

namespace otdf::ot::detail {
using otdf::detail::require;

// Rows per block: small enough that a block of a 5000-column double matrix stays in cache.
inline constexpr Index kBlockRows = 64;

inline Index block_count(Index n, Index block = kBlockRows) { return (n + block - 1) / block; }

// fn(block_index, first_row, row_count) for every block, in parallel over blocks. Blocks are
// handed out dynamically: when a core is shared with another process, the thread that runs
// takes the blocks of the one that waits for its core (a static split would make every pass
// as slow as its most descheduled thread). Block results do not depend on which thread
// computes them.
template <class F>
void for_each_block(Index n, int threads, F&& fn, Index block = kBlockRows) {
  const Index nb = block_count(n, block);
  const int t = static_cast<int>(std::min<Index>(resolve_threads(threads), std::max<Index>(nb, 1)));
  // One thread: Eigen products inside fn stay sequential too (Eigen would otherwise start its
  // own team of omp_get_max_threads() on them).
  const ThreadScope nested(t == 1 ? 1 : omp_get_max_threads());
#pragma omp parallel for num_threads(t) schedule(dynamic, 1) if (t > 1)
  for (Index b = 0; b < nb; ++b) {
    const Index r0 = b * block;
    fn(b, r0, std::min(block, n - r0));
  }
}

// Scratch matrices for blockwise passes, one per OpenMP thread, reused from block to block:
// a fresh multi-MB buffer per block makes glibc map (or grow) and trim memory every time,
// and those page faults cost as much as the arithmetic of the pass.
template <class M>
class ThreadScratch {
 public:
  explicit ThreadScratch(int threads) : bufs_(static_cast<std::size_t>(std::max(1, resolve_threads(threads)))) {}
  M& local() { return bufs_[static_cast<std::size_t>(omp_get_thread_num())]; }

 private:
  std::vector<M> bufs_;
};

// Columns per chunk of for_each_column_chunk (a per-chunk buffer of this many scalars fits L1).
inline constexpr Index kColumnChunk = 512;

// fn(first_col, col_count) over fixed column chunks, in parallel (for per-column reductions).
template <class F>
void for_each_column_chunk(Index m, int threads, F&& fn, Index chunk = kColumnChunk) {
  const Index nc = block_count(m, chunk);
  const int t = static_cast<int>(std::min<Index>(resolve_threads(threads), std::max<Index>(nc, 1)));
  const ThreadScope nested(t == 1 ? 1 : omp_get_max_threads());
#pragma omp parallel for num_threads(t) schedule(dynamic, 1) if (t > 1)
  for (Index c = 0; c < nc; ++c) {
    const Index c0 = c * chunk;
    fn(c0, std::min(chunk, m - c0));
  }
}

}  // namespace otdf::ot::detail
