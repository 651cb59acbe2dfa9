// The ISA path of linalg::gemm (core/gemm.hpp: the products of nn/ and ot::PointCloud; core/
// simd.hpp) against the portable kernel and a scalar std::fma chain. This file is built twice
// (tests/CMakeLists.txt): with the build's -march (avx512 on an AVX-512 host) and with
// -mno-avx512f (avx2-fma), so both vector paths are checked on one machine. The packed kernel sums every C(i, j) over k in order with FMA, so it must equal the
// scalar chain bit for bit (any packing, edge-tile or blocking slip breaks that); the portable
// kernel (separate multiply and add) agrees to rounding.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "otdf/core/random.hpp"
#include "otdf/core/simd.hpp"
#include "otdf/core/gemm.hpp"

namespace nn_test_gemm_isa {

using namespace otdf;
using namespace otdf::linalg;

namespace {

template <class T>
RowMatrix<T> uniform_matrix(Index r, Index c, Rng& rng) {
  RowMatrix<T> m(r, c);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.uniform(-1, 1));
  return m;
}

// C(i, j) = fma(A(i,k-1), B(k-1,j), ... fma(A(i,0), B(0,j), C(i,j))).
template <class T>
RowMatrix<T> fma_chain(const GemmOperand<T>& a, const GemmOperand<T>& b, RowMatrix<T> c) {
  for (Index i = 0; i < a.rows; ++i)
    for (Index j = 0; j < b.cols; ++j) {
      T s = c(i, j);
      for (Index q = 0; q < a.cols; ++q) s = std::fma(gemm_impl::element(a, i, q), gemm_impl::element(b, q, j), s);
      c(i, j) = s;
    }
  return c;
}

// Rounding bound of a k-term dot product: |error| <= k u sum |a||b| (plus the initial C term).
template <class T>
RowMatrix<T> abs_product(const GemmOperand<T>& a, const GemmOperand<T>& b, const RowMatrix<T>& c) {
  RowMatrix<T> r = c.cwiseAbs();
  for (Index i = 0; i < a.rows; ++i)
    for (Index j = 0; j < b.cols; ++j)
      for (Index q = 0; q < a.cols; ++q)
        r(i, j) += std::abs(gemm_impl::element(a, i, q) * gemm_impl::element(b, q, j));
  return r;
}

// Shapes around the tile (12 x 32 / 6 x 16) and block (k 256, m 120 / 60) edges.
struct Shape {
  Index m, n, k;
};
// (5, 3100, 20) spans two column blocks of B (nc: 3072 floats / 2304 doubles on avx512, 1536 / 1152 on avx2-fma).
constexpr Shape kShapes[] = {{1, 1, 1},       {5, 7, 3},       {12, 32, 256},  {13, 33, 257},  {37, 70, 530},
                             {130, 45, 17},   {250, 100, 300}, {5, 3100, 20},  {264, 40, 30}};

template <class T>
void check_isa_path() {
  Rng rng(21);
  for (const Shape sh : kShapes)
    for (int layout = 0; layout < 8; ++layout) {
      CAPTURE(sh.m);
      CAPTURE(sh.n);
      CAPTURE(sh.k);
      CAPTURE(layout);
      // layout bit 4: A and B are blocks of wider matrices (leading dimension > width), so
      // the in-place reading of A's rows must follow the stride
      const Index pad = layout & 4 ? 3 : 0;
      const RowMatrix<T> a_store = uniform_matrix<T>(sh.m, sh.k + pad, rng), at_store = uniform_matrix<T>(sh.k, sh.m + pad, rng);
      const RowMatrix<T> b_store = uniform_matrix<T>(sh.k, sh.n + pad, rng), bt_store = uniform_matrix<T>(sh.n, sh.k + pad, rng);
      const auto A = layout & 1 ? operand<T>(at_store.leftCols(sh.m)).transposed() : operand<T>(a_store.leftCols(sh.k));
      const auto B = layout & 2 ? operand<T>(bt_store.leftCols(sh.k)).transposed() : operand<T>(b_store.leftCols(sh.n));
      const RowMatrix<T> c0 = uniform_matrix<T>(sh.m, sh.n, rng);

      GemmContext<T> ctx;
      RowMatrix<T> c = c0;
      gemm(ctx, A, B, c, true, 1);
      RowMatrix<T> portable = c0;
      PackingBuffers<T> buf;
      gemm_impl::gemm_portable(A, B, portable.data(), portable.cols(), T(1), buf);

      const double u = std::numeric_limits<T>::epsilon();
      const RowMatrix<T> bound = abs_product(A, B, c0) * static_cast<T>(2 * (sh.k + 1) * u);
      CHECK(((c - portable).cwiseAbs().array() <= bound.array()).all());
      if constexpr (simd::kernel_isa != simd::KernelIsa::portable) {
        CHECK(c == fma_chain(A, B, c0));
        // the thread split does not change a bit (each thread packs its own slice)
        RowMatrix<T> split = c0;
        gemm(ctx, A, B, split, true, 3, 0.0);
        CHECK(split == c);
        // C = A B overwrites whatever C held (the kernel starts from +0, no zeroing pass)
        RowMatrix<T> over = RowMatrix<T>::Constant(sh.m, sh.n, std::numeric_limits<T>::quiet_NaN());
        gemm(ctx, A, B, over, false, 1);
        CHECK(over == fma_chain(A, B, RowMatrix<T>::Zero(sh.m, sh.n).eval()));
        // B packed once (PackedOperand): the same bits, on one thread and split over three
        PackedOperand<T> packed;
        packed.pack(B);
        RowMatrix<T> from_packed = c0;
        gemm(ctx, A, packed, from_packed, true, 1);
        CHECK(from_packed == c);
        from_packed = over;
        gemm(ctx, A, packed, from_packed, false, 3, 0.0);
        CHECK(from_packed == over);
      }
    }
}

}  // namespace

TEST_CASE("the kernel path of this build is the one its -march implies") {
  std::printf("gemm kernel path: %s\n", simd::name(simd::kernel_isa));
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
  CHECK(simd::kernel_isa == simd::KernelIsa::portable);
#elif defined(__AVX512F__)
  CHECK(simd::kernel_isa == simd::KernelIsa::avx512);
#elif defined(__AVX2__) && defined(__FMA__)
  CHECK(simd::kernel_isa == simd::KernelIsa::avx2_fma);
#else
  CHECK(simd::kernel_isa == simd::KernelIsa::portable);
#endif
#if defined(OTDF_EXPECT_KERNEL_ISA) && defined(__AVX2__) && defined(__FMA__)
  // the native build takes the path of the host's CPU flags; the -mno-avx512f copy of this
  // file takes avx2-fma (OTDF_EXPECT_KERNEL_ISA, tests/CMakeLists.txt)
  CHECK(std::string(simd::name(simd::kernel_isa)) == OTDF_EXPECT_KERNEL_ISA);
#endif
}

TEST_CASE("gemm (float): the ISA path is the in-order FMA chain and agrees with the portable kernel") {
  check_isa_path<float>();
}

TEST_CASE("gemm (double): the ISA path is the in-order FMA chain and agrees with the portable kernel") {
  check_isa_path<double>();
}

TEST_CASE("gemm: non-finite inputs propagate as in the scalar chain") {
  Rng rng(5);
  RowMatrix<float> a = uniform_matrix<float>(20, 40, rng), b = uniform_matrix<float>(40, 35, rng);
  a(3, 7) = std::numeric_limits<float>::infinity();
  b(11, 30) = std::numeric_limits<float>::quiet_NaN();
  RowMatrix<float> c = RowMatrix<float>::Zero(20, 35);
  GemmContext<float> ctx;
  gemm(ctx, operand<float>(a), operand<float>(b), c, false, 1);
  const RowMatrix<float> ref = fma_chain<float>(operand<float>(a), operand<float>(b), RowMatrix<float>::Zero(20, 35));
  for (Index i = 0; i < 20; ++i)
    for (Index j = 0; j < 35; ++j) {
      CAPTURE(i);
      CAPTURE(j);
      CHECK(std::isnan(c(i, j)) == std::isnan(ref(i, j)));
      if (simd::kernel_isa != simd::KernelIsa::portable && !std::isnan(ref(i, j))) CHECK(c(i, j) == ref(i, j));
    }
}

}  // namespace nn_test_gemm_isa
