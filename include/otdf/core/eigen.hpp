#pragma once
// The one entry point to Eigen and the one set of matrix aliases of the library.
// Rows are samples: every batch, point cloud and dataset view is a row-major matrix, so one
// sample is one contiguous row.
//
// GCC 12 reports false -Wmaybe-uninitialized warnings inside its own AVX-512 intrinsics
// (_mm512_undefined_*, GCC PR 105593) whenever Eigen's kernels are inlined with
// -march=native. The warning is location-based, so silencing it where Eigen (and with it
// <immintrin.h>) is first included removes exactly those reports and nothing else.
// Portable mode (CMake OTDF_PORTABLE, docs/architecture.md "Reproducibility") needs Eigen's
// scalar paths and fixed GEMM blocking in every translation unit, so the macros come from the
// build, not from here; a TU that defines OTDF_PORTABLE without them is refused.
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE && \
    (!defined(EIGEN_DONT_VECTORIZE) || !defined(EIGEN_TEST_SPECIFIC_BLOCKING_SIZES))
#error "OTDF_PORTABLE needs -DEIGEN_DONT_VECTORIZE and -DEIGEN_TEST_SPECIFIC_BLOCKING_SIZES=1 (see CMakeLists.txt)"
#endif
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace otdf {

using Index = Eigen::Index;

template <class T>
using RowMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <class T>
using RowVector = Eigen::Matrix<T, 1, Eigen::Dynamic>;

// Views of any row-major batch: an owned matrix, a Map over foreign memory, a block.
template <class T>
using MatrixRef = Eigen::Ref<RowMatrix<T>>;
template <class T>
using ConstMatrixRef = Eigen::Ref<const RowMatrix<T>>;
template <class T>
using ConstRowRef = Eigen::Ref<const RowVector<T>>;
template <class T>
using ConstVectorRef = Eigen::Ref<const Vector<T>>;

// Maps over foreign memory: contiguous rows, or rows `stride` scalars apart (a block of
// rows of a wider matrix, a chunk of a kernel buffer).
template <class T>
using MatrixMap = Eigen::Map<RowMatrix<T>>;
template <class T>
using ConstMatrixMap = Eigen::Map<const RowMatrix<T>>;
template <class T>
using RowMap = Eigen::Map<RowMatrix<T>, 0, Eigen::OuterStride<>>;
template <class T>
using ConstRowMap = Eigen::Map<const RowMatrix<T>, 0, Eigen::OuterStride<>>;
template <class T>
using ConstVectorMap = Eigen::Map<const Vector<T>>;

// Resize without touching the allocation when the shape is unchanged (Eigen reallocates only
// when the element count changes), so workspaces are allocated once per batch shape.
template <class M>
inline void ensure_shape(M& m, Index rows, Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

}  // namespace otdf
