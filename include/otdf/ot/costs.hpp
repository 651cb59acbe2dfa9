#pragma once
// Ground costs c(x, y) between points (rows of row-major matrices).
//
// A cost is a small policy object. Every cost provides the per-pair form (CostFunction);
// costs that can be evaluated with one GEMM per block of rows also provide the block form
// (BlockCostFunction): `row_stats` computes per-row statistics once per cloud (norms,
// squared norms) and validates the rows, `block` fills a block of the cost matrix. Costs
// without the block form are evaluated pair by pair (see cost_block below). A block cost that
// is a function of <x, y> and the row statistics may also say so (InnerProductCost: `finish`),
// so that a geometry computes X_b Yᵀ itself, with Y packed once for all blocks.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <string>
#include <string_view>

#include "otdf/core/eigen.hpp"

#include "otdf/core/error.hpp"

namespace otdf::ot {

// Map a whole row-major matrix (no copy).
template <class S>
ConstRowMap<S> as_map(const RowMatrix<S>& m) {
  return ConstRowMap<S>(m.data(), m.rows(), m.cols(), Eigen::OuterStride<>(m.cols()));
}
template <class S>
RowMap<S> as_map(RowMatrix<S>& m) {
  return RowMap<S>(m.data(), m.rows(), m.cols(), Eigen::OuterStride<>(m.cols()));
}

// Rows r0 .. r0 + rows − 1 of a row-major matrix (or a view of one, e.g. of numpy memory) as
// a view (e.g. one chunk of the source).
template <class S>
ConstRowMap<S> row_block(const ConstMatrixRef<S>& m, Index r0, Index rows) {
  if (r0 < 0 || rows < 0 || r0 + rows > m.rows())
    throw InvalidArgument("row_block: rows [" + std::to_string(r0) + ", " + std::to_string(r0 + rows) +
                          ") outside a matrix of " + std::to_string(m.rows()) + " rows");
  return ConstRowMap<S>(m.data() + r0 * m.outerStride(), rows, m.cols(), Eigen::OuterStride<>(m.outerStride()));
}
template <class S>
ConstRowMap<S> row_block(const RowMatrix<S>& m, Index r0, Index rows) {
  return row_block<S>(ConstMatrixRef<S>(m), r0, rows);
}

// Per-pair form: c(x, y) for two rows of equal length.
template <class C, class S>
concept CostFunction = std::copy_constructible<C> && requires(const C& c, const ConstRowRef<S>& x) {
  { c(x, x) } -> std::convertible_to<S>;
};

// Block form: row_stats(X, cloud, row_offset) returns one statistic per row (validating the
// rows; `cloud` and `row_offset` only make error messages precise), and
// block(Xb, sx, Y, sy, out) sets out(i, j) = c(Xb.row(i), Y.row(j)) for the given statistics.
template <class C, class S>
concept BlockCostFunction =
    CostFunction<C, S> &&
    requires(const C& c, const ConstRowMap<S>& x, const Vector<S>& s, RowMap<S> out, std::string_view cloud,
             Index offset) {
      { c.template row_stats<S>(x, cloud, offset) } -> std::same_as<Vector<S>>;
      c.template block<S>(x, s, x, s, out);
    };

// Inner-product form: finish(sx, sy, out) turns out(i, j) = <x_i, y_j> into c(x_i, y_j) in
// place, given the statistics of the block's rows (sx) and of Y (sy); block() must equal
// out = X_b Yᵀ followed by finish(). PointCloud then computes the products with the packed
// GEMM of core/gemm.hpp and Yᵀ packed once (the per-block packing of Y and the zeroing pass of
// Eigen's product were ≈ 30 % of a cost pass).
template <class C, class S>
concept InnerProductCost = BlockCostFunction<C, S> && requires(const C& c, const Vector<S>& s, RowMap<S> out) {
  c.template finish<S>(s, s, out);
};

// c(x, y) = 1 − <x, y> / (‖x‖‖y‖ + ridge), ott-jax's Cosine (ridge added to the product of
// the norms). A zero-norm row is an error rather than a silent c = 1.
struct Cosine {
  double ridge = 1e-8;

  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return S(1) - x.dot(y) / (x.norm() * y.norm() + static_cast<S>(ridge));
  }

  template <class S>
  Vector<S> row_stats(const ConstRowMap<S>& x, std::string_view cloud, Index offset) const {
    Vector<S> norms = x.rowwise().norm();
    for (Index i = 0; i < norms.size(); ++i)
      if (!(norms[i] > S(0)))
        throw DataError(std::string(cloud) + " row " + std::to_string(i + offset) +
                        " has zero norm (cosine cost undefined)");
    return norms;
  }
  template <class S>
  void block(const ConstRowMap<S>& xb, const Vector<S>& nx, const ConstRowMap<S>& y, const Vector<S>& ny,
             RowMap<S> out) const {
    out.noalias() = xb * y.transpose();
    finish<S>(nx, ny, out);
  }
  template <class S>
  void finish(const Vector<S>& nx, const Vector<S>& ny, RowMap<S> out) const {
    const S r = static_cast<S>(ridge);
    for (Index i = 0; i < out.rows(); ++i)
      out.row(i).array() = S(1) - out.row(i).array() / (nx[i] * ny.transpose().array() + r);
  }
};

// c(x, y) = ‖x − y‖², blockwise as ‖x‖² + ‖y‖² − 2<x, y> (clamped at 0 against round-off).
struct SqEuclidean {
  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return (x - y).squaredNorm();
  }
  template <class S>
  Vector<S> row_stats(const ConstRowMap<S>& x, std::string_view, Index) const {
    return x.rowwise().squaredNorm();
  }
  template <class S>
  void block(const ConstRowMap<S>& xb, const Vector<S>& sx, const ConstRowMap<S>& y, const Vector<S>& sy,
             RowMap<S> out) const {
    out.noalias() = xb * y.transpose();
    finish<S>(sx, sy, out);
  }
  template <class S>
  void finish(const Vector<S>& sx, const Vector<S>& sy, RowMap<S> out) const {
    for (Index i = 0; i < out.rows(); ++i)
      out.row(i).array() = (sx[i] + sy.transpose().array() - S(2) * out.row(i).array()).max(S(0));
  }
};

// c(x, y) = ‖x − y‖₂ (not squared; UOTDF's "euclidean"). Blockwise via the squared form, so
// for nearly identical points the absolute error is ~sqrt(machine eps)·‖x‖.
struct Euclidean {
  template <class S>
  S operator()(const ConstRowRef<S>& x, const ConstRowRef<S>& y) const {
    return (x - y).norm();
  }
  template <class S>
  Vector<S> row_stats(const ConstRowMap<S>& x, std::string_view c, Index o) const {
    return SqEuclidean{}.row_stats<S>(x, c, o);
  }
  template <class S>
  void block(const ConstRowMap<S>& xb, const Vector<S>& sx, const ConstRowMap<S>& y, const Vector<S>& sy,
             RowMap<S> out) const {
    SqEuclidean{}.block<S>(xb, sx, y, sy, out);
    out.array() = out.array().sqrt();
  }
  template <class S>
  void finish(const Vector<S>& sx, const Vector<S>& sy, RowMap<S> out) const {
    SqEuclidean{}.finish<S>(sx, sy, out);
    out.array() = out.array().sqrt();
  }
};

// Per-row statistics of a cloud for `cost` (empty for per-pair-only costs).
template <class S, class C>
  requires CostFunction<C, S>
Vector<S> cost_row_stats(const C& cost, const ConstRowMap<S>& x, std::string_view cloud, Index offset) {
  if constexpr (BlockCostFunction<C, S>)
    return cost.template row_stats<S>(x, cloud, offset);
  else
    return Vector<S>();
}

// out(i, j) = c(xb.row(i), y.row(j)): GEMM-based block form when the cost has one, otherwise
// the per-pair fallback.
template <class S, class C>
  requires CostFunction<C, S>
void cost_block(const C& cost, const ConstRowMap<S>& xb, const Vector<S>& sx, const ConstRowMap<S>& y,
                const Vector<S>& sy, RowMap<S> out) {
  if constexpr (BlockCostFunction<C, S>) {
    cost.template block<S>(xb, sx, y, sy, out);
  } else {
    for (Index i = 0; i < xb.rows(); ++i) {
      const ConstRowRef<S> xi = xb.row(i);
      for (Index j = 0; j < y.rows(); ++j) out(i, j) = static_cast<S>(cost(xi, ConstRowRef<S>(y.row(j))));
    }
  }
}

}  // namespace otdf::ot
