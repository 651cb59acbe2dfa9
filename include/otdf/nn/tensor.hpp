#pragma once
// Matrix aliases of the network layer. Rows are samples, so every batch is a row-major
// matrix and one sample is one contiguous row.
// GCC 12 reports false -Wmaybe-uninitialized warnings inside its own AVX-512 intrinsics
// (_mm512_undefined_*, GCC PR 105593) whenever Eigen's GEMM kernels are inlined with
// -march=native. The warning is location-based, so silencing it where Eigen (and with it
// <immintrin.h>) is first included removes exactly those reports.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace otdf::nn {

template <class T = float>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T = float>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T = float>
using RowVector = Eigen::Matrix<T, 1, Eigen::Dynamic>;

// Read-only view of any row-major batch (an owned Matrix, a Map over foreign memory, a block).
template <class T = float>
using ConstMatrixRef = Eigen::Ref<const Matrix<T>>;
template <class T = float>
using MatrixRef = Eigen::Ref<Matrix<T>>;
template <class T = float>
using ConstMatrixMap = Eigen::Map<const Matrix<T>>;

// Resize without touching the allocation when the shape is unchanged (Eigen reallocates only
// when the element count changes), so workspaces are allocated once per batch shape.
template <class M>
inline void ensure_shape(M& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

}  // namespace otdf::nn
