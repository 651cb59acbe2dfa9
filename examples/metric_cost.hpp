#pragma once
// A cost with state, for the examples: c(x, y) = ||L (x - y)||^2 = (x - y)^T M (x - y) with
// M = L^T L fixed at construction (in practice a learned metric). Per-pair form (CostFunction)
// and block form (BlockCostFunction: one GEMM per block of rows), so the scorer evaluates it as
// fast as the built-in costs. Used by custom_cost.cpp (which explains it) and user_data.cpp.
#include <string>
#include <string_view>

#include "otdf/core/eigen.hpp"
#include "otdf/core/error.hpp"
#include "otdf/ot/costs.hpp"

class MetricSqEuclidean {
 public:
  explicit MetricSqEuclidean(const otdf::RowMatrix<double>& l) : m_(l.transpose() * l) {
    if (!l.allFinite()) throw otdf::InvalidArgument("MetricSqEuclidean: L must be finite");
  }

  // Per-pair form (CostFunction).
  template <class S>
  S operator()(const otdf::ConstRowRef<S>& x, const otdf::ConstRowRef<S>& y) const {
    const otdf::RowVector<S> d = x - y;
    return d.dot(d * m_.cast<S>());
  }

  // Block form (BlockCostFunction): sx_i = x_i M x_i^T once per cloud, then
  // C_ij = sx_i + sy_j - 2 (X M Y^T)_ij, one GEMM per block of rows.
  template <class S>
  otdf::Vector<S> row_stats(const otdf::ConstRowMap<S>& x, std::string_view cloud, otdf::Index) const {
    if (x.cols() != m_.cols())
      throw otdf::DataError(std::string(cloud) + " rows have " + std::to_string(x.cols()) + " features, the metric " +
                            std::to_string(m_.cols()));
    return (x * m_.cast<S>()).cwiseProduct(x).rowwise().sum();
  }
  template <class S>
  void block(const otdf::ConstRowMap<S>& xb, const otdf::Vector<S>& sx, const otdf::ConstRowMap<S>& y,
             const otdf::Vector<S>& sy, otdf::RowMap<S> out) const {
    const otdf::RowMatrix<S> xm = xb * m_.cast<S>();
    out.noalias() = xm * y.transpose();
    for (otdf::Index i = 0; i < out.rows(); ++i)
      out.row(i).array() = (sx[i] + sy.transpose().array() - S(2) * out.row(i).array()).max(S(0));
  }

 private:
  otdf::RowMatrix<double> m_;
};
static_assert(otdf::ot::BlockCostFunction<MetricSqEuclidean, double>);
