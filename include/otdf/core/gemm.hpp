#pragma once
// Matrix products with persistent packing buffers: the hand-written packed GEMM of the
// avx512 / avx2-fma kernel paths (core/packed_gemm.hpp, chosen by -march, core/simd.hpp), the
// fixed-order gemm_portable of portable builds, or Eigen's GEMM kernels on other targets.
//
// A plain `c.noalias() = a * b` makes Eigen allocate its packing blocks (hundreds of KB) on
// every call; glibc then grows and trims the heap each time and the page faults cost as much
// as the arithmetic for 256-wide layers. Here each thread keeps its packing buffers in a
// GemmContext that lives in the network's workspace, so a training loop allocates nothing
// after its first step. The product is split over threads by rows (or columns) of C, each
// thread running the path's sequential kernel on its slice: the packed paths sum every C(i, j)
// over k in order, so their results depend on neither the split nor the scheduling.
#include <algorithm>
#include <vector>

#include <omp.h>

#include "otdf/core/eigen.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/simd.hpp"
#include "otdf/core/packed_gemm.hpp"

namespace otdf::linalg {

// A strided view of a matrix operand: element (i, j) = data[i * row_step + j * col_step],
// with one of the steps equal to 1.
template <class T>
struct GemmOperand {
  const T* data;
  Eigen::Index rows, cols;
  Eigen::Index stride;  // outer stride
  bool row_major;

  [[nodiscard]] GemmOperand transposed() const { return {data, cols, rows, stride, !row_major}; }
  [[nodiscard]] GemmOperand row_block(Eigen::Index r0, Eigen::Index n) const {
    return {data + (row_major ? r0 * stride : r0), n, cols, stride, row_major};
  }
  [[nodiscard]] GemmOperand col_block(Eigen::Index c0, Eigen::Index n) const {
    return {data + (row_major ? c0 : c0 * stride), rows, n, stride, row_major};
  }
};

template <class T>
GemmOperand<T> operand(const ConstMatrixRef<T>& m) {
  return {m.data(), m.rows(), m.cols(), m.outerStride(), true};
}

// Packing buffers of one thread, grown on demand and then reused.
template <class T>
class PackingBuffers : public Eigen::internal::level3_blocking<T, T> {
 public:
  // Blocking for a row-major C of rows x cols with inner dimension depth, exactly as Eigen's
  // own gemm_blocking_space computes it (the row-major problem is solved transposed).
  void configure(Eigen::Index rows, Eigen::Index cols, Eigen::Index depth) {
    this->m_mc = cols;
    this->m_nc = rows;
    this->m_kc = depth;
    Eigen::internal::computeProductBlockingSizes<T, T, 1, Eigen::Index>(this->m_kc, this->m_mc, this->m_nc, Eigen::Index{1});
    grow(a_, this->m_mc * this->m_kc);
    grow(b_, this->m_kc * this->m_nc);
    this->m_blockA = a_.data();
    this->m_blockB = b_.data();
  }
  [[nodiscard]] const void* storage() const { return a_.data(); }
  // Room for n elements of packed B (portable mode: B row-major; the ISA paths: B panels).
  T* packed_b(Eigen::Index n) {
    grow(b_, n);
    return b_.data();
  }
  // Room for n elements of packed A (the ISA paths).
  T* packed_a(Eigen::Index n) {
    grow(a_, n);
    return a_.data();
  }

 private:
  static void grow(Vector<T>& v, Eigen::Index n) {
    if (v.size() < n) v.resize(n);
  }
  Vector<T> a_, b_;
};

template <class T>
class GemmContext {
 public:
  PackingBuffers<T>& thread(int t) {
    if (static_cast<int>(buffers_.size()) <= t) buffers_.resize(static_cast<std::size_t>(t) + 1);
    return buffers_[static_cast<std::size_t>(t)];
  }
  void reserve_threads(int n) {
    if (static_cast<int>(buffers_.size()) < n) buffers_.resize(static_cast<std::size_t>(n));
  }
  [[nodiscard]] std::size_t threads() const { return buffers_.size(); }
  // Address of thread t's packing storage (to verify that it is reused).
  [[nodiscard]] const void* storage(std::size_t t) const { return t < buffers_.size() ? buffers_[t].storage() : nullptr; }

 private:
  std::vector<PackingBuffers<T>> buffers_;
};

namespace gemm_impl {

template <class T, int LhsOrder, int RhsOrder>
void gemm_kernel(const GemmOperand<T>& a, const GemmOperand<T>& b, T* c, Eigen::Index ldc, T alpha,
                 PackingBuffers<T>& buf) {
  buf.configure(a.rows, b.cols, a.cols);
  Eigen::internal::general_matrix_matrix_product<Eigen::Index, T, LhsOrder, false, T, RhsOrder, false, Eigen::RowMajor,
                                                 1>::run(a.rows, b.cols, a.cols, a.data, a.stride, b.data, b.stride, c, 1,
                                                         ldc, alpha, buf, nullptr);
}

// Portable mode (OTDF_PORTABLE, docs/architecture.md "Reproducibility"): every C(i, j) is
// C(i, j) + A(i,0) B(0,j) + A(i,1) B(1,j) + ... in this order, whatever the vector width, the
// cache sizes or the thread split. Tiles of 4 rows x W columns stay in registers over the whole
// inner dimension; the compiler vectorises only across columns (independent sums), so SSE2,
// AVX2 and AVX-512 give the same bits. B is packed row-major first when it is column-major.
template <class T>
void gemm_portable(const GemmOperand<T>& a, const GemmOperand<T>& b, T* c, Eigen::Index ldc, T alpha,
                   PackingBuffers<T>& buf) {
  using Eigen::Index;
  const Index m = a.rows, n = b.cols, k = a.cols;
  const T* bp = b.data;
  Index ldb = b.stride;
  if (!b.row_major) {
    T* packed = buf.packed_b(k * n);
    for (Index q = 0; q < k; ++q)
      for (Index j = 0; j < n; ++j) packed[q * n + j] = b.data[q + j * b.stride];
    bp = packed;
    ldb = n;
  }
  const auto a_at = [&](Index i, Index q) { return alpha * (a.row_major ? a.data[i * a.stride + q] : a.data[i + q * a.stride]); };
  constexpr Index R = 4, W = 16;
  for (Index i0 = 0; i0 < m; i0 += R) {
    const Index rows = std::min(R, m - i0);
    Index j0 = 0;
    if (rows == R) {
      for (; j0 + W <= n; j0 += W) {
        T acc[R][W];
        for (Index r = 0; r < R; ++r)
          for (Index l = 0; l < W; ++l) acc[r][l] = c[(i0 + r) * ldc + j0 + l];
        for (Index q = 0; q < k; ++q) {
          const T* bq = bp + q * ldb + j0;
          for (Index r = 0; r < R; ++r) {
            const T ar = a_at(i0 + r, q);
            for (Index l = 0; l < W; ++l) acc[r][l] += ar * bq[l];
          }
        }
        for (Index r = 0; r < R; ++r)
          for (Index l = 0; l < W; ++l) c[(i0 + r) * ldc + j0 + l] = acc[r][l];
      }
    }
    // Edge rows / columns: the same order, element by element.
    for (Index r = 0; r < rows; ++r)
      for (Index j = (rows == R ? j0 : 0); j < n; ++j) {
        T sum = c[(i0 + r) * ldc + j];
        for (Index q = 0; q < k; ++q) sum += a_at(i0 + r, q) * bp[q * ldb + j];
        c[(i0 + r) * ldc + j] = sum;
      }
  }
}

// The ISA paths overwrite C themselves (no zeroing pass); the others accumulate onto zeros.
inline constexpr bool kGemmOverwrites = simd::kernel_isa != simd::KernelIsa::portable;

// C (m x n, row-major, leading dimension ldc) += alpha * A B (accumulate = false and
// kGemmOverwrites: C = alpha * A B), one thread.
// whole_b: B already packed whole (PackedOperand; the packed kernels only), b gives its shape.
template <class T>
void gemm_sequential(const GemmOperand<T>& a, const GemmOperand<T>& b, T* c, Eigen::Index ldc, T alpha,
                     PackingBuffers<T>& buf, bool accumulate = true, const T* whole_b = nullptr) {
  if (a.rows == 0 || b.cols == 0 || a.cols == 0) return;
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
  (void)accumulate;
  (void)whole_b;
  gemm_portable(a, b, c, ldc, alpha, buf);
#elif defined(OTDF_SIMD_KERNELS)
  using G = IsaGemm<T>;
  T* pb = whole_b ? nullptr : buf.packed_b(G::b_size(b.cols, a.cols));
  T* pa = buf.packed_a(G::a_size(a.rows, a.cols));
  G::run(a, b, c, ldc, alpha, pa, pb, accumulate, whole_b);
#else
  (void)accumulate;
  (void)whole_b;
  constexpr int R = Eigen::RowMajor, C = Eigen::ColMajor;
  if (a.row_major && b.row_major) gemm_kernel<T, R, R>(a, b, c, ldc, alpha, buf);
  else if (a.row_major) gemm_kernel<T, R, C>(a, b, c, ldc, alpha, buf);
  else if (b.row_major) gemm_kernel<T, C, R>(a, b, c, ldc, alpha, buf);
  else gemm_kernel<T, C, C>(a, b, c, ldc, alpha, buf);
#endif
}

// All of B packed up front for a PackedOperand (packed kernels only; other builds multiply
// from B itself and pack nothing).
template <class T>
struct WholeB {
#if defined(OTDF_SIMD_KERNELS)
  static Eigen::Index size(const GemmOperand<T>& b) { return IsaGemm<T>::whole_b_size(b.cols, b.rows); }
  static Eigen::Index blocks(const GemmOperand<T>& b) { return IsaGemm<T>::whole_b_blocks(b.cols, b.rows); }
  static void pack_block(const GemmOperand<T>& b, Eigen::Index i, T* out) { IsaGemm<T>::pack_whole_b_block(b, i, out); }
#else
  static Eigen::Index size(const GemmOperand<T>&) { return 0; }
  static Eigen::Index blocks(const GemmOperand<T>&) { return 0; }
  static void pack_block(const GemmOperand<T>&, Eigen::Index, T*) {}
#endif
};

}  // namespace gemm_impl

// The B operand of many products packed once: a frozen layer's weights, shared by the row
// tiles and threads that multiply with them (each product would otherwise pack its own copy,
// 10 % of the CVAE path's time). Products with it give the same bits as with the plain operand.
// It reads B when packed, not later: pack again after B changes. Packing goes in blocks
// (pack_block(0 .. blocks())), so several operands can be packed by a team of threads.
template <class T>
class PackedOperand {
 public:
  // Shapes the storage for b and keeps a view of it; then pack_block(i) for every i < blocks().
  void prepare(const GemmOperand<T>& b) {
    view_ = b;
    const Eigen::Index n = gemm_impl::WholeB<T>::size(b);
    if (panels_.size() < n) panels_.resize(n);
  }
  [[nodiscard]] Eigen::Index blocks() const { return gemm_impl::WholeB<T>::blocks(view_); }
  void pack_block(Eigen::Index i) { gemm_impl::WholeB<T>::pack_block(view_, i, panels_.data()); }
  void pack(const GemmOperand<T>& b) {
    prepare(b);
    for (Eigen::Index i = 0; i < blocks(); ++i) pack_block(i);
  }
  [[nodiscard]] const GemmOperand<T>& view() const { return view_; }
  // The packed panels (null in builds without packed kernels: products then read view()).
  [[nodiscard]] const T* panels() const { return panels_.size() ? panels_.data() : nullptr; }

 private:
  GemmOperand<T> view_{nullptr, 0, 0, 0, true};
  Vector<T> panels_;
};

// Threads a product may use: all OpenMP threads outside a parallel region, one inside any, a
// one-thread region included (omp_in_parallel() is false there).
inline int gemm_threads() { return omp_get_level() > 0 ? 1 : std::max(1, omp_get_max_threads()); }

// Multiply-adds (m·n·k) each thread of a split product must get: 3.2e7 is ≈ 0.5 ms of one
// core at the kernel's single-thread rate, against 5-50 µs for a fork/join with passive
// waiting. Below it the product runs on one thread: every product of a 256-batch SAC or
// 230-row IQL update with 256-wide layers (≤ 256³ ≈ 1.7e7) is sequential, the CVAE's
// 230 x 750 x 750 encoder products (1.3e8) use up to 4 threads.
inline constexpr double kGemmMinWorkPerThread = 3.2e7;

namespace gemm_impl {

// Runs part(lo, hi, t) on thread t's slice [lo, hi) of the rows (split_rows) or columns of an
// m x n product with `work` multiply-adds: threads_for_work(threads, work, min_work_per_thread)
// threads, so the split depends only on the shapes and the requested count.
template <class T, class Part>
void split_product(GemmContext<T>& ctx, Eigen::Index m, Eigen::Index n, double work, bool split_rows, int threads,
                   double min_work_per_thread, Part&& part) {
  const int nt = threads_for_work(threads, work, min_work_per_thread);
  ctx.reserve_threads(nt);
  if (nt == 1) {
    part(Eigen::Index{0}, split_rows ? m : n, 0);
    return;
  }
  const Eigen::Index extent = split_rows ? m : n;
  // Slices in multiples of 16 (a SIMD register of floats) keep the kernels on full panels.
  const Eigen::Index unit = 16;
  const Eigen::Index units = (extent + unit - 1) / unit;
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int used = omp_get_num_threads();
    const Eigen::Index u0 = units * t / used, u1 = units * (t + 1) / used;
    const Eigen::Index lo = std::min(extent, u0 * unit), hi = std::min(extent, u1 * unit);
    if (hi > lo) part(lo, hi, t);
  }
}

template <class T, class DC>
double prepare_product(const GemmOperand<T>& a, const GemmOperand<T>& b, DC& c, bool accumulate) {
  static_assert(DC::IsRowMajor, "gemm: C must be row-major");
  eigen_assert(a.cols == b.rows && c.rows() == a.rows && c.cols() == b.cols);
  if (!accumulate && (!kGemmOverwrites || a.cols == 0)) c.setZero();
  return static_cast<double>(a.rows) * static_cast<double>(b.cols) * static_cast<double>(a.cols);
}

}  // namespace gemm_impl

// C = A B (accumulate = false) or C += A B, C row-major with C's shape = (A.rows, B.cols).
// Threads used: threads_for_work(threads, m·n·k, min_work_per_thread) — a function of the
// shapes and the requested count only, so results depend only on these.
template <class T, class DC>
void gemm(GemmContext<T>& ctx, const GemmOperand<T>& a, const GemmOperand<T>& b, DC& c, bool accumulate,
          int threads = gemm_threads(), double min_work_per_thread = kGemmMinWorkPerThread) {
  const double work = gemm_impl::prepare_product(a, b, c, accumulate);
  T* cdata = c.data();
  const Eigen::Index ldc = c.outerStride();
  const bool split_rows = a.rows >= b.cols;
  gemm_impl::split_product(ctx, a.rows, b.cols, work, split_rows, threads, min_work_per_thread,
                           [&](Eigen::Index lo, Eigen::Index hi, int t) {
                             if (split_rows)
                               gemm_impl::gemm_sequential(a.row_block(lo, hi - lo), b, cdata + lo * ldc, ldc, T(1),
                                                          ctx.thread(t), accumulate);
                             else
                               gemm_impl::gemm_sequential(a, b.col_block(lo, hi - lo), cdata + lo, ldc, T(1),
                                                          ctx.thread(t), accumulate);
                           });
}

// The same with B packed once (PackedOperand): threads split the rows of C and share the panels.
template <class T, class DC>
void gemm(GemmContext<T>& ctx, const GemmOperand<T>& a, const PackedOperand<T>& b, DC& c, bool accumulate,
          int threads = gemm_threads(), double min_work_per_thread = kGemmMinWorkPerThread) {
  const double work = gemm_impl::prepare_product(a, b.view(), c, accumulate);
  T* cdata = c.data();
  const Eigen::Index ldc = c.outerStride();
  gemm_impl::split_product(ctx, a.rows, b.view().cols, work, true, threads, min_work_per_thread,
                           [&](Eigen::Index lo, Eigen::Index hi, int t) {
                             gemm_impl::gemm_sequential(a.row_block(lo, hi - lo), b.view(), cdata + lo * ldc, ldc,
                                                        T(1), ctx.thread(t), accumulate, b.panels());
                           });
}

}  // namespace otdf::linalg
