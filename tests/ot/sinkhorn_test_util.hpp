#pragma once
// Shared helpers of the Sinkhorn tests: random clouds, a table-lookup cost (to pose a problem
// by its cost matrix) and an independent log-domain Sinkhorn written with plain loops.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "otdf/core/random.hpp"
#include "otdf/ot/sinkhorn.hpp"

namespace sinkhorn_test {

using namespace otdf;
using namespace otdf::ot;
using Mat = RowMatrix<double>;
using Vec = Vector<double>;

inline Mat gaussian(Index rows, Index cols, otdf::Rng& rng) {
  Mat x(rows, cols);
  for (Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
  return x;
}

// Seeded form: x_ik = N(0, 1) + shift, drawn row by row from Rng(seed).
inline Mat gaussian(Index rows, Index cols, std::uint64_t seed, double shift = 0.0) {
  otdf::Rng rng(seed);
  Mat x = gaussian(rows, cols, rng);
  x.array() += shift;
  return x;
}

inline Vec random_weights(Index n, otdf::Rng& rng, double total = 1.0) {
  Vec w(n);
  for (Index i = 0; i < n; ++i) w[i] = rng.uniform(0.2, 1.0);
  return w * (total / w.sum());
}

// Points are indices (1-D), the cost is a lookup into a given matrix.
struct TableCost {
  const Mat* table = nullptr;
  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return static_cast<S>((*table)(static_cast<Index>(x[0]), static_cast<Index>(y[0])));
  }
};

// Owns everything a table geometry references. ε is absolute and no scaling is applied,
// so the problem is exactly (C, ε).
struct TableGeometry {
  Mat c, xi, yi;
  PointCloud<TableCost> geom;
  TableGeometry(const Mat& cost, double eps, Storage storage = Storage::dense)
      : c(cost), xi(index_points(cost.rows())), yi(index_points(cost.cols())),
        geom(xi, yi, {.scale = CostScale::none(), .epsilon = Epsilon::absolute(eps), .storage = storage},
             TableCost{&c}) {}
  static Mat index_points(Index k) {
    Mat p(k, 1);
    for (Index i = 0; i < k; ++i) p(i, 0) = static_cast<double>(i);
    return p;
  }
};

inline double lse(const std::vector<double>& z) {
  double mx = -std::numeric_limits<double>::infinity();
  for (double v : z) mx = std::max(mx, v);
  double s = 0;
  for (double v : z) s += std::exp(v - mx);
  return mx + std::log(s);
}

struct RefResult {
  Vec f, g;
};

// ott's lse_step written out: g from f, then f from the new g (or f first when g_first is
// false, to show the order matters), each multiplied by tau.
inline RefResult reference_sinkhorn(const Mat& c, const Vec& a, const Vec& b, double eps, int iterations,
                                    double tau_a = 1.0, double tau_b = 1.0, bool g_first = true) {
  const Index n = c.rows(), m = c.cols();
  RefResult r{Vec::Zero(n), Vec::Zero(m)};
  auto update_g = [&] {
    for (Index j = 0; j < m; ++j) {
      std::vector<double> z(static_cast<std::size_t>(n));
      for (Index i = 0; i < n; ++i) z[static_cast<std::size_t>(i)] = (r.f[i] - c(i, j)) / eps;
      r.g[j] = tau_b * (eps * std::log(b[j]) - eps * lse(z));
    }
  };
  auto update_f = [&] {
    for (Index i = 0; i < n; ++i) {
      std::vector<double> z(static_cast<std::size_t>(m));
      for (Index j = 0; j < m; ++j) z[static_cast<std::size_t>(j)] = (r.g[j] - c(i, j)) / eps;
      r.f[i] = tau_a * (eps * std::log(a[i]) - eps * lse(z));
    }
  };
  for (int it = 0; it < iterations; ++it) {
    if (g_first) {
      update_g();
      update_f();
    } else {
      update_f();
      update_g();
    }
  }
  return r;
}

inline Mat reference_plan(const Mat& c, const RefResult& r, double eps) {
  Mat p(c.rows(), c.cols());
  for (Index i = 0; i < c.rows(); ++i)
    for (Index j = 0; j < c.cols(); ++j) p(i, j) = std::exp((r.f[i] + r.g[j] - c(i, j)) / eps);
  return p;
}

// max |A − B| / max |B|
inline double rel_diff(const Mat& a, const Mat& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}
inline double rel_diff(const Vec& a, const Vec& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), 1e-300);
}

}  // namespace sinkhorn_test
