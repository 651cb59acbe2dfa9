// A downstream project using the otdf::mpi component: the chunk split of this rank.
#include <otdf/mpi/score_chunks.hpp>
#include <cstdio>

int main(int argc, char** argv) {
  const otdf::mpi::Session session(&argc, &argv);
  const otdf::mpi::ScoreChunks ranks(MPI_COMM_WORLD);
  const otdf::ot::ChunkRange mine = ranks.local_chunks(5);
  std::printf("ranks %d chunks %lld..%lld\n", ranks.size(), static_cast<long long>(mine.first),
              static_cast<long long>(mine.last));
  return 0;
}
