#pragma once
// The chunk distribution of `otdf score`, chosen at run time: this process alone, or the ranks
// of the MPI job the program was started in. Behind a virtual interface so that only
// mpi_score.cpp is compiled against MPI (and the scoring code is instantiated once).
#include <cstdint>
#include <exception>
#include <memory>
#include <string>
#include <utility>

#include "otdf/ot/distribution.hpp"

namespace otdf::cli {

class Distribution {
 public:
  virtual ~Distribution() = default;
  [[nodiscard]] virtual ot::ChunkRange local_chunks(Index chunks) const = 0;
  [[nodiscard]] virtual bool is_root() const = 0;
  virtual void agree(const std::exception_ptr& failure) const = 0;
  virtual void combine(ot::ScoreResult& result, Index chunk) const = 0;
  // ot::ChecksSameInputs: a no-op for a distribution without the check (one process).
  virtual void same_everywhere(std::uint64_t fingerprint, const std::string& what) const = 0;
  [[nodiscard]] virtual int processes() const = 0;
};

// Any library ChunkDistribution as a Distribution.
template <ot::ChunkDistribution D>
class DistributionOf : public Distribution {
 public:
  explicit DistributionOf(D d = {}) : d_(std::move(d)) {}
  [[nodiscard]] ot::ChunkRange local_chunks(Index chunks) const override { return d_.local_chunks(chunks); }
  [[nodiscard]] bool is_root() const override { return d_.is_root(); }
  void agree(const std::exception_ptr& failure) const override { d_.agree(failure); }
  void combine(ot::ScoreResult& result, Index chunk) const override { d_.combine(result, chunk); }
  void same_everywhere(std::uint64_t fingerprint, const std::string& what) const override {
    if constexpr (ot::ChecksSameInputs<D>) d_.same_everywhere(fingerprint, what);
  }
  [[nodiscard]] int processes() const override { return 1; }

 protected:
  D d_;
};

// This process alone (ot::SerialChunks): the default of the scoring functions.
inline const Distribution& serial_distribution() {
  static const DistributionOf<ot::SerialChunks> serial;  // immutable: no state to share
  return serial;
}

// The ranks of the MPI job this process belongs to (MPI initialised for the object's
// lifetime), or nullptr when it was not started by an MPI launcher or otdf was built
// without MPI (mpi_score.cpp).
std::unique_ptr<Distribution> mpi_distribution();

}  // namespace otdf::cli
