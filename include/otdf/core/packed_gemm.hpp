#pragma once
// The hand-written packed GEMM of the avx512 and avx2-fma kernel paths (core/simd.hpp):
// C (row-major) += A B, blocked like BLIS. A is packed into panels of MR rows and B into
// panels of NR = NV packets of columns, both k-major and zero-padded, so the micro-kernel
// reads both with unit stride; its MR x NR tile of C stays in registers over a k-block.
//
// Every C(i, j) is fma(A(i,k-1), B(k-1,j), ... fma(A(i,0), B(0,j), C(i,j))) in order of k:
// blocking only splits the chain between loads and stores of C. So the result does not depend
// on the tile shape, the vector width, the thread split or the cache sizes, and the avx512 and
// avx2-fma paths give the same bits (tests/nn/test_gemm_isa.cpp checks both against a scalar
// std::fma chain).
#include <algorithm>
#include <type_traits>

#include "otdf/core/eigen.hpp"
#include "otdf/core/simd.hpp"

namespace otdf::linalg::gemm_impl {

// A strided matrix operand (see GemmOperand in gemm.hpp): element (i, j).
template <class Op>
auto element(const Op& x, Index i, Index j) {
  return x.row_major ? x.data[i * x.stride + j] : x.data[i + j * x.stride];
}

template <class T, int Bytes, int MR, int NV, int KC = 256, int MC_PANELS = 10, int NC_PANELS = 96>
struct PackedGemm {
  using P = simd::Packet<T, Bytes>;
  using V = typename P::type;
  static constexpr Index mr = MR, nr = NV * P::size;
  // kc x nr of B (one micro-panel) fits L1; mc x kc of A fits L2 next to it.
  static constexpr Index kc = KC, mc = MR * MC_PANELS, nc = nr * NC_PANELS;

  // c[0..MR) x [0..nr) = (overwrite ? 0 : c) + A (MR x k) * b_panel (kc x nr), A either a
  // packed panel (k-major) or MR rows of a row-major matrix in place (leading dimension lda).
  // Not inlined: inside run() GCC spilled a B packet of the AVX2 tile to the stack (one more
  // load per FMA pair, 72% -> 50% of the FMA peak); a call per k-block costs nothing.
  template <bool PackedA>
  [[gnu::noinline]] static void micro(Index k, const T* a, Index lda, const T* b, T* c, Index ldc, bool overwrite) {
    V acc[MR][NV];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[r][v] = overwrite ? P::zero() : P::load(c + r * ldc + v * P::size);
    for (Index q = 0; q < k; ++q, a += PackedA ? MR : 1, b += nr) {
      V bv[NV];
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) bv[v] = P::load(b + v * P::size);
#pragma GCC unroll 16
      for (int r = 0; r < MR; ++r) {
        const V ar = P::set1(PackedA ? a[r] : a[r * lda]);
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) acc[r][v] = P::fmadd(ar, bv[v], acc[r][v]);
      }
    }
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) P::store(c + r * ldc + v * P::size, acc[r][v]);
  }

  // A partial tile (rows < MR or cols < nr) goes through a full tile in a local buffer.
  template <bool PackedA>
  static void edge(Index k, const T* a, Index lda, const T* b, T* c, Index ldc, Index rows, Index cols,
                   bool overwrite) {
    alignas(64) T tile[MR * nr] = {};
    for (Index r = 0; r < rows; ++r) std::copy_n(c + r * ldc, cols, tile + r * nr);
    micro<PackedA>(k, a, lda, b, tile, nr, overwrite);
    for (Index r = 0; r < rows; ++r) std::copy_n(tile + r * nr, cols, c + r * ldc);
  }

  // out[q * W + r] = at(r, q) for r < h, q < depth, zero for h <= r < W. Written in order of
  // out (reads follow W or h sequential streams); a full panel has the width as a constant.
  template <Index W, class F>
  static void fill_panel(T* out, Index h, Index depth, F&& at) {
    if (h == W) {
      for (Index q = 0; q < depth; ++q, out += W)
        for (Index r = 0; r < W; ++r) out[r] = at(r, q);
      return;
    }
    std::fill_n(out, W * depth, T(0));
    for (Index q = 0; q < depth; ++q, out += W)
      for (Index r = 0; r < h; ++r) out[r] = at(r, q);
  }
  // rows x depth of A from (i0, q0) into panels of MR rows, k-major (alpha applied).
  template <class Op>
  static void pack_a(const Op& a, Index i0, Index rows, Index q0, Index depth, T alpha, T* out) {
    for (Index p = 0; p < rows; p += MR, out += MR * depth) {
      const Index h = std::min<Index>(MR, rows - p), s = a.stride;
      if (a.row_major) {
        const T* src = a.data + (i0 + p) * s + q0;
        fill_panel<MR>(out, h, depth, [&](Index r, Index q) { return alpha * src[r * s + q]; });
      } else {
        const T* src = a.data + (i0 + p) + q0 * s;
        fill_panel<MR>(out, h, depth, [&](Index r, Index q) { return alpha * src[r + q * s]; });
      }
    }
  }
  // depth x cols of B from (q0, j0) into panels of nr columns, k-major.
  template <class Op>
  static void pack_b(const Op& b, Index q0, Index depth, Index j0, Index cols, T* out) {
    for (Index p = 0; p < cols; p += nr, out += nr * depth) {
      const Index w = std::min<Index>(nr, cols - p), s = b.stride;
      if (b.row_major) {
        const T* src = b.data + q0 * s + j0 + p;
        fill_panel<nr>(out, w, depth, [&](Index l, Index q) { return src[q * s + l]; });
      } else {
        const T* src = b.data + q0 + (j0 + p) * s;
        fill_panel<nr>(out, w, depth, [&](Index l, Index q) { return src[q + l * s]; });
      }
    }
  }

  static constexpr Index round_up(Index x, Index unit) { return (x + unit - 1) / unit * unit; }
  // Packing buffer sizes for an m x n x k product.
  static Index a_size(Index m, Index k) { return round_up(std::min(m, mc), MR) * std::min(k, kc); }
  static Index b_size(Index n, Index k) { return round_up(std::min(n, nc), nr) * std::min(k, kc); }

  // All of B packed as run() reads it, for many products with one B (a frozen layer's
  // weights): the block of columns [j0, j0 + nc) and depth [q0, q0 + kc) starts at
  // whole_b_offset(j0, q0, ...); blocks are numbered j-major, q-minor.
  static Index whole_b_size(Index n, Index k) { return round_up(n, nr) * k; }
  static Index whole_b_blocks(Index n, Index k) { return ((n + nc - 1) / nc) * ((k + kc - 1) / kc); }
  static Index whole_b_offset(Index j0, Index q0, Index ncur, Index k) { return j0 * k + round_up(ncur, nr) * q0; }
  template <class Op>
  static void pack_whole_b_block(const Op& b, Index block, T* out) {
    const Index n = b.cols, k = b.rows, q_blocks = (k + kc - 1) / kc;
    const Index j0 = block / q_blocks * nc, q0 = block % q_blocks * kc;
    const Index ncur = std::min(nc, n - j0);
    pack_b(b, q0, std::min(kc, k - q0), j0, ncur, out + whole_b_offset(j0, q0, ncur, k));
  }

  // C (m x n, leading dimension ldc) = alpha A B (accumulate: +=); pa / pb hold a_size /
  // b_size elements. Overwriting starts the first k-block's chains from +0 instead of loading
  // a zeroed C: the same bits (fma(a, b, +0) = a b rounded, and -0 + +0 = +0), one pass less.
  // With whole_b (B packed by pack_whole_b_block, b then gives only the shape) pb is unused.
  template <class Op>
  static void run(const Op& a, const Op& b, T* c, Index ldc, T alpha, T* pa, T* pb, bool accumulate = true,
                  const T* whole_b = nullptr) {
    const Index m = a.rows, n = b.cols, k = a.cols;
    // Row blocks of equal panel counts (<= mc rows): every row block re-reads the B block
    // from L2, better for 4 blocks of 96 or 108 rows than for 120, 120, 120 and 20.
    const Index panels = (m + MR - 1) / MR, blocks = (panels + MC_PANELS - 1) / MC_PANELS;
    const Index mstep = (panels + blocks - 1) / blocks * MR;
    for (Index j0 = 0; j0 < n; j0 += nc) {
      const Index ncur = std::min(nc, n - j0);
      for (Index q0 = 0; q0 < k; q0 += kc) {
        const Index kcur = std::min(kc, k - q0);
        const T* bblock = whole_b ? whole_b + whole_b_offset(j0, q0, ncur, k) : pb;
        if (!whole_b) pack_b(b, q0, kcur, j0, ncur, pb);
        for (Index i0 = 0; i0 < m; i0 += mstep) {
          const Index mcur = std::min(mstep, m - i0);
          // Full panels of a row-major, unscaled A are read in place (the packing pass was
          // 5-6 % of a product); the rest is packed.
          const Index direct = a.row_major && alpha == T(1) ? mcur / MR * MR : 0;
          if (direct < mcur) pack_a(a, i0 + direct, mcur - direct, q0, kcur, alpha, pa);
          for (Index jr = 0; jr < ncur; jr += nr) {
            const T* bp = bblock + jr * kcur;
            const Index cols = std::min(nr, ncur - jr);
            for (Index ir = 0; ir < mcur; ir += MR) {
              T* cp = c + (i0 + ir) * ldc + j0 + jr;
              const Index rows = std::min<Index>(MR, mcur - ir);
              const bool overwrite = !accumulate && q0 == 0;
              if (ir < direct) {
                const T* ap = a.data + (i0 + ir) * a.stride + q0;
                if (cols == nr) micro<false>(kcur, ap, a.stride, bp, cp, ldc, overwrite);
                else edge<false>(kcur, ap, a.stride, bp, cp, ldc, rows, cols, overwrite);
              } else {
                const T* ap = pa + (ir - direct) * kcur;
                if (rows == MR && cols == nr) micro<true>(kcur, ap, 0, bp, cp, ldc, overwrite);
                else edge<true>(kcur, ap, 0, bp, cp, ldc, rows, cols, overwrite);
              }
            }
          }
        }
      }
    }
  }
};

// The tile of each path: 12 x 32 floats in 24 of the 32 zmm registers (AVX-512), 6 x 16 in
// 12 of the 16 ymm registers (AVX2): enough independent FMA chains to cover latency x 2 ports,
// with room for the B packets and the broadcast of A. Doubles: 8 x 24 (AVX-512) and 4 x 12
// (AVX2), so that the 64-row blocks of ot::PointCloud's cost products are whole panels (with
// 12-row panels the last 4 rows cost a full panel) and fewer loads of B per FMA: a 10000 x 5000
// x 40 cost pass took 38 ms instead of 44 (AVX-512) and 70 instead of 79 (AVX2, same Zen 5).
// The tile does not change a bit of C (every entry is the in-order chain).
#if defined(OTDF_SIMD_KERNELS) && defined(__AVX512F__)
template <class T>
using IsaGemm = std::conditional_t<std::is_same_v<T, double>, PackedGemm<double, 64, 8, 3>, PackedGemm<T, 64, 12, 2>>;
#elif defined(OTDF_SIMD_KERNELS)
template <class T>
using IsaGemm = std::conditional_t<std::is_same_v<T, double>, PackedGemm<double, 32, 4, 3>, PackedGemm<T, 32, 6, 2>>;
#endif

}  // namespace otdf::linalg::gemm_impl
