#pragma once
// Central finite differences for gradient checks (double precision).
#include <algorithm>
#include <cmath>
#include <functional>

#include "otdf/core/random.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::nn::testing {

using Mat = RowMatrix<double>;

inline Mat random_matrix(Eigen::Index r, Eigen::Index c, Rng& rng, double scale = 1.0) {
  Mat m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng.normal();
  return m;
}

// Largest |analytic - numeric| / (1 + |numeric|) over `n` entries of `x` (every entry when
// n >= size, else a deterministic spread of n entries). `loss` is re-evaluated at x +- h.
inline double max_grad_error(double* x, Eigen::Index size, const double* analytic, const std::function<double()>& loss,
                             Eigen::Index n = 1 << 30, double h = 1e-6) {
  double worst = 0;
  const Eigen::Index step = std::max<Eigen::Index>(1, size / std::min(size, n));
  for (Eigen::Index i = 0; i < size; i += step) {
    const double keep = x[i];
    x[i] = keep + h;
    const double fp = loss();
    x[i] = keep - h;
    const double fm = loss();
    x[i] = keep;
    const double num = (fp - fm) / (2 * h);
    worst = std::max(worst, std::abs(analytic[i] - num) / (1.0 + std::abs(num)));
  }
  return worst;
}

}  // namespace otdf::nn::testing
