// `mpirun -np N otdf score`: the ranks of the MPI job as the chunk distribution. The only
// file of the program compiled against MPI (component otdf::mpi; OTDF_HAVE_MPI).
#include "score_distribution.hpp"

#ifdef OTDF_HAVE_MPI
#include "otdf/mpi/score_chunks.hpp"

namespace otdf::cli {

namespace {

struct SessionHolder {  // a base, so that MPI is initialised before ScoreChunks asks for the rank
  mpi::Session session;
};

class MpiRanks : private SessionHolder, public DistributionOf<mpi::ScoreChunks> {
 public:
  MpiRanks() : DistributionOf<mpi::ScoreChunks>(mpi::ScoreChunks(MPI_COMM_WORLD)) {}
  [[nodiscard]] int processes() const override { return d_.size(); }
};

}  // namespace

std::unique_ptr<Distribution> mpi_distribution() {
  if (!mpi::launched_by_mpi()) return nullptr;
  return std::make_unique<MpiRanks>();
}

}  // namespace otdf::cli

#else
#include <cstdio>
#include <cstdlib>

// Started by mpirun anyway: every rank would score every chunk, so say so.
std::unique_ptr<otdf::cli::Distribution> otdf::cli::mpi_distribution() {
  if (std::getenv("OMPI_COMM_WORLD_SIZE"))
    std::fprintf(stderr, "otdf score: warning: started by mpirun, but this otdf was built without MPI "
                         "(libopenmpi-dev): every rank scores every chunk\n");
  return nullptr;
}

#endif
