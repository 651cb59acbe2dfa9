#pragma once
// Scoring over MPI (component otdf::mpi): the chunks of a score computation split over the
// ranks of a communicator, for ot::deviation_scores (ot/distribution.hpp).
//
//   otdf::mpi::Session mpi(argc, argv);            // MPI_Init_thread .. MPI_Finalize
//   const otdf::mpi::ScoreChunks ranks(MPI_COMM_WORLD);
//   auto r = otdf::ot::deviation_scores(xs, xt, cost, solver, opt, {}, ranks);
//
// Every rank holds the whole source and target (each reads them itself) and solves one
// consecutive block of chunks with its own thread count; the scores and chunk reports are
// then gathered on every rank, so each returns the same result as a single process, bit for
// bit (a chunk's result depends only on its rows, the target and the settings, never on the
// process or its thread count). The global mode (chunk = 0) is one coupled problem: its
// Sinkhorn column sums run over all rows in a fixed block order, so splitting its rows over
// ranks would change the bits; rank 0 solves it alone.
//
// Failures: a rank that throws (bad input, an OT solve that fails) reports it at the next
// agreement point (ScoreChunks::agree, every rank calls it) and every rank then throws: the
// failing one its own exception, the others the same kind of error naming that rank. A rank
// that dies outright is mpirun's business (it stops the others).
#include <mpi.h>

#include <climits>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/ot/distribution.hpp"

namespace otdf::mpi {

// True when this process was started by an MPI launcher (mpirun / mpiexec of Open MPI, or a
// PMIx / PMI launcher such as srun): only then does a program need MPI at all.
inline bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

// MPI for the lifetime of the object: initialises it (threads: only the main thread calls MPI,
// OpenMP teams compute in between) unless it already is, and finalises what it initialised.
class Session {
 public:
  Session() : Session(nullptr, nullptr) {}
  Session(int* argc, char*** argv) {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (initialised) return;
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
      throw Error("MPI_Init_thread failed");
    owner_ = true;
  }
  ~Session() {
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (owner_ && !finalised) MPI_Finalize();
  }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

 private:
  bool owner_ = false;
};

namespace detail {

// Kinds of failure, so that the other ranks throw what the failing one threw (programs map
// InvalidArgument to exit status 2 and the rest to 1).
enum FailureKind : int { invalid_argument = 1, data_error, io_error, other };

inline FailureKind kind_of(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const InvalidArgument&) {
    return invalid_argument;
  } catch (const DataError&) {
    return data_error;
  } catch (const IoError&) {
    return io_error;
  } catch (...) {
    return other;
  }
}

inline std::string message_of(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "unknown exception";
  }
}

[[noreturn]] inline void throw_kind(int kind, const std::string& message) {
  switch (kind) {
    case invalid_argument: throw InvalidArgument(message);
    case data_error: throw DataError(message);
    case io_error: throw IoError(message);
    default: throw Error(message);
  }
}

inline int count_of(Index n, const char* what) {
  if (n > INT_MAX) throw Error(std::string("MPI gather of ") + what + ": " + std::to_string(n) + " exceeds INT_MAX");
  return static_cast<int>(n);
}

}  // namespace detail

// The ChunkDistribution of ranks of a communicator (consecutive blocks of chunks per rank).
class ScoreChunks {
 public:
  explicit ScoreChunks(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }

  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] bool is_root() const { return rank_ == 0; }
  [[nodiscard]] ot::ChunkRange local_chunks(Index chunks) const { return ot::block_of(chunks, rank_, size_); }

  // Collective. The lowest failing rank's failure is sent to every rank.
  void agree(const std::exception_ptr& failure) const {
    int mine = failure ? rank_ : size_, first = size_;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
    if (first == size_) return;
    int head[2] = {0, 0};  // kind, message length
    std::string message;
    if (rank_ == first) {
      message = detail::message_of(failure);
      head[0] = detail::kind_of(failure);
      head[1] = static_cast<int>(message.size());
    }
    MPI_Bcast(head, 2, MPI_INT, first, comm_);
    message.resize(static_cast<std::size_t>(head[1]));
    MPI_Bcast(message.data(), head[1], MPI_CHAR, first, comm_);
    if (failure) std::rethrow_exception(failure);
    detail::throw_kind(head[0], "rank " + std::to_string(first) + " of " + std::to_string(size_) + " failed: " + message);
  }

  // Collective: a DataError on every rank unless every rank passed rank 0's fingerprint
  // (ranks that read other files, e.g. node-local copies that differ).
  void same_everywhere(std::uint64_t fingerprint, const std::string& what) const {
    std::uint64_t root = fingerprint;
    MPI_Bcast(&root, 1, MPI_UINT64_T, 0, comm_);
    int mine = root == fingerprint ? size_ : rank_, first = size_;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
    if (first < size_)
      throw DataError("rank " + std::to_string(first) + " of " + std::to_string(size_) + " was given other " + what +
                      " than rank 0; every rank must read the same files with the same settings");
  }

  // Collective: each rank's block of scores and chunk reports to every rank.
  void combine(ot::ScoreResult& r, Index chunk) const {
    const Index n = r.score.size(), chunks = ot::chunk_count(n, chunk);
    std::vector<int> rows(static_cast<std::size_t>(size_)), row0(rows.size()), reports(rows.size()), report0(rows.size());
    for (int p = 0; p < size_; ++p) {
      const ot::ChunkRange b = ot::block_of(chunks, p, size_);
      const auto i = static_cast<std::size_t>(p);
      rows[i] = detail::count_of(ot::rows_in(b, n, chunk), "scores");
      row0[i] = detail::count_of(std::min(n, b.first * chunk), "scores");
      reports[i] = detail::count_of((b.last - b.first) * Index{sizeof(ot::ChunkReport)}, "chunk reports");
      report0[i] = detail::count_of(b.first * Index{sizeof(ot::ChunkReport)}, "chunk reports");
    }
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, r.score.data(), rows.data(), row0.data(), MPI_DOUBLE, comm_);
    // Reports travel as bytes: the ranks of one run are one binary on one kind of machine.
    std::vector<ot::ChunkReport> all(static_cast<std::size_t>(chunks));
    std::copy(r.chunks.begin(), r.chunks.end(), all.begin() + local_chunks(chunks).first);
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, all.data(), reports.data(), report0.data(), MPI_BYTE, comm_);
    r.chunks = std::move(all);
  }

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

static_assert(ot::ChunkDistribution<ScoreChunks> && ot::ChecksSameInputs<ScoreChunks>);

}  // namespace otdf::mpi
