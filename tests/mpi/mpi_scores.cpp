// Library side of scoring over MPI (otdf/mpi/score_chunks.hpp), run by tests/cli/test_mpi.sh
// as `mpirun -np N mpi_scores` for several N: every rank must return exactly (bit for bit)
// what a single process computes, for both rules, the global mode and more ranks than
// chunks, and a failure planted on one rank must make every rank throw the same kind of error.
// Prints one line per check on rank 0 (and every failure with its rank); exits 1 on a failure.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "otdf/core/random.hpp"
#include "otdf/mpi/score_chunks.hpp"
#include "otdf/ot/deviation_scores.hpp"

using namespace otdf;
using Mat = RowMatrix<double>;

namespace {

Mat gaussian(Index n, Index d, std::uint64_t seed, double shift) {
  Rng rng(seed);
  Mat x(n, d);
  for (Index i = 0; i < n; ++i)
    for (Index k = 0; k < d; ++k) x(i, k) = rng.normal() + shift;
  return x;
}

bool same_bits(const ot::ScoreResult& a, const ot::ScoreResult& b) {
  if (a.score.size() != b.score.size() || a.chunks.size() != b.chunks.size()) return false;
  if (std::memcmp(a.score.data(), b.score.data(), sizeof(double) * static_cast<std::size_t>(a.score.size())) != 0)
    return false;
  for (std::size_t k = 0; k < a.chunks.size(); ++k) {
    const ot::ChunkReport &x = a.chunks[k], &y = b.chunks[k];
    if (x.begin != y.begin || x.rows != y.rows || x.iterations != y.iterations || x.converged != y.converged ||
        std::memcmp(&x.error, &y.error, sizeof(double)) != 0 || std::memcmp(&x.epsilon, &y.epsilon, sizeof(double)) != 0)
      return false;
  }
  return true;
}

struct Checks {
  const mpi::ScoreChunks& ranks;
  int failed = 0;
  // Every rank's verdict goes to every rank: rank 0 prints one line per check.
  void operator()(bool ok, const std::string& name) {
    int all_ok = ok ? 1 : 0, mine = all_ok;
    MPI_Allreduce(&mine, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (!ok) std::printf("FAIL - rank %d: %s\n", ranks.rank(), name.c_str());
    if (ranks.is_root() && all_ok) std::printf("ok   - %s (%d ranks)\n", name.c_str(), ranks.size());
    if (!all_ok) failed = 1;
  }
};

// What the failing rank (the last one) and the others throw when that rank fails.
template <class Expected>
void check_failure_agreed(Checks& check, const std::string& name, const std::string& planted, auto&& run) {
  const bool failing_rank = check.ranks.rank() == check.ranks.size() - 1;
  std::string what;
  bool right_kind = false;
  try {
    run(failing_rank);
  } catch (const Expected& e) {
    right_kind = true;
    what = e.what();
  } catch (const std::exception& e) {
    what = e.what();
  }
  const std::string from = "rank " + std::to_string(check.ranks.size() - 1) + " of " + std::to_string(check.ranks.size());
  const bool named = what.find(planted) != std::string::npos &&
                     (failing_rank || what.find(from + " failed: ") == 0);
  check(right_kind && named, name + " (got: " + what + ")");
}

}  // namespace

int main(int argc, char** argv) {
  const mpi::Session session(&argc, &argv);
  const mpi::ScoreChunks ranks(MPI_COMM_WORLD);
  Checks check{ranks};
  const Mat xs = gaussian(530, 6, 1, 0.0), xt = gaussian(120, 6, 2, 0.4);
  ot::ScoreOptions opt;
  opt.chunk = 100;  // 6 chunks, the last one of 30 rows
  opt.threads = 1 + ranks.rank() % 2;  // each rank its own thread count

  const ot::ScoreResult serial = ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, opt);
  check(same_bits(ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, opt, {}, ranks), serial),
        "otdf rule: every rank returns the single-process scores and chunk reports, bit for bit");

  ot::ScoreOptions few = opt;
  few.chunk = 400;  // 2 chunks: with 3 ranks one has none
  check(same_bits(ot::deviation_scores(xs, xt, ot::SqEuclidean{}, ot::NetworkSimplex{}, few, {}, ranks),
                  ot::deviation_scores(xs, xt, ot::SqEuclidean{}, ot::NetworkSimplex{}, few)),
        "exact solver, 2 chunks: bit-identical (ranks without a chunk included)");

  ot::ScoreOptions global = opt;
  global.chunk = 0;
  check(same_bits(ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, global, {}, ranks),
                  ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, global)),
        "global mode (one solve, on rank 0): bit-identical");

  ot::ScoreOptions u = ot::ScoreOptions::uotdf_defaults();
  u.chunk = 100;
  check(same_bits(ot::uotdf_scores(xs, xt, ot::uotdf_cost(), ot::uotdf_solver(), u, {}, ranks),
                  ot::uotdf_scores(xs, xt, ot::uotdf_cost(), ot::uotdf_solver(), u)),
        "uotdf rule (global mean over every rank's chunks): bit-identical");

  long long progressed = 0;
  ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, opt, [&](long long rows) { progressed = rows; }, ranks);
  check(progressed == ot::rows_in(ranks.local_chunks(6), 530, 100), "progress counts this rank's rows");

  // A failure inside one rank's chunk loop (here: its progress callback) fails every rank.
  check_failure_agreed<DataError>(check, "a rank failing in its chunks fails every rank with the same kind",
                                  "planted chunk failure", [&](bool fail) {
                                    ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, opt,
                                                         [&](long long) {
                                                           if (fail) throw DataError("planted chunk failure");
                                                         },
                                                         ranks);
                                  });
  // A rank given other options fails in validation; the others must not wait for it.
  check_failure_agreed<InvalidArgument>(check, "a rank with invalid options fails every rank", "threads must be >= 0",
                                        [&](bool fail) {
                                          ot::ScoreOptions bad = opt;
                                          if (fail) bad.threads = -1;
                                          ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, bad, {}, ranks);
                                        });
  // A rank given other data or settings (node-local copies that differ, an MPMD launch) is
  // found before any chunk is solved: every rank throws a DataError naming it.
  const std::string other = "rank " + std::to_string(ranks.size() - 1) + " of " + std::to_string(ranks.size()) +
                            " was given other source and target data or score options";
  auto check_other_inputs = [&](const std::string& name, auto&& run) {
    std::string what;
    bool data_error = false;
    try {
      run(ranks.rank() == ranks.size() - 1);
    } catch (const DataError& e) {
      data_error = true;
      what = e.what();
    } catch (const std::exception& e) {
      what = e.what();
    }
    check(ranks.size() == 1 || (data_error && what.find(other) == 0), name + " (got: " + what + ")");
  };
  if (ranks.size() > 1) {
    check_other_inputs("a rank with one other source value fails every rank", [&](bool mine) {
      Mat ys = xs;
      if (mine) ys(417, 3) = std::nextafter(ys(417, 3), 1e9);  // one ulp
      ot::deviation_scores(ys, xt, ot::Cosine{}, ot::Sinkhorn{}, opt, {}, ranks);
    });
    check_other_inputs("a rank with fewer source rows fails every rank", [&](bool mine) {
      const Mat ys = mine ? Mat(xs.topRows(529)) : xs;
      ot::deviation_scores(ys, xt, ot::Cosine{}, ot::Sinkhorn{}, opt, {}, ranks);
    });
    check_other_inputs("a rank with another chunk size fails every rank", [&](bool mine) {
      ot::ScoreOptions o = opt;
      if (mine) o.chunk = 101;
      ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, o, {}, ranks);
    });
    check_other_inputs("a rank with another target fails every rank (uotdf rule)", [&](bool mine) {
      Mat yt = xt;
      if (mine) yt(0, 0) += 1.0;
      ot::uotdf_scores(xs, yt, ot::uotdf_cost(), ot::uotdf_solver(), u, {}, ranks);
    });
  }
  // The thread count is each rank's own: it is no difference (checked above, 1 + rank % 2).

  // After the agreed failures the ranks are still in step: one more collective scoring works.
  check(same_bits(ot::deviation_scores(xs, xt, ot::Cosine{}, ot::Sinkhorn{}, opt, {}, ranks), serial),
        "ranks stay in step after agreed failures");
  return check.failed;
}
