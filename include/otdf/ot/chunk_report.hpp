#pragma once
// What one OT solve of a score computation did (recorded per chunk in score files).
#include <cstdint>

namespace otdf::ot {

struct ChunkReport {
  std::int64_t begin = 0;       // first source row of the chunk
  std::int64_t rows = 0;        // source rows in the chunk
  std::int64_t iterations = 0;  // Sinkhorn iterations or network-simplex pivots
  double error = 0.0;           // final marginal error (L1, target marginal)
  bool converged = false;
  double epsilon = 0.0;         // epsilon used (Sinkhorn)
};

}  // namespace otdf::ot
