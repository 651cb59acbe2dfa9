#pragma once
// The instruction-set path of otdf's hand-written kernels (the packed GEMM of core/gemm.hpp, the
// stored-kernel Sinkhorn sweeps of ot/sinkhorn.hpp), chosen at build time by -march through
// the compiler's predefined macros:
//   avx512    __AVX512F__               (32 zmm registers, 16 floats / 8 doubles)
//   avx2-fma  __AVX2__ and __FMA__      (16 ymm registers, 8 floats / 4 doubles)
//   portable  OTDF_PORTABLE builds (fixed-order arithmetic whatever the ISA, docs/architecture.md
//             "Reproducibility") and targets with neither (SSE2, non-x86): the plain C++ loops.
// Packet<T, Bytes> wraps the few intrinsics the kernels need, so one kernel template serves
// both vector widths and both scalar types.
#include <cstddef>

#include "otdf/core/eigen.hpp"  // first: it includes <immintrin.h> under the GCC 12 pragma

#if defined(__AVX2__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

// Defined when this translation unit takes a packet path (avx512 or avx2-fma): the kernels'
// intrinsics code is compiled only then.
#if !(defined(OTDF_PORTABLE) && OTDF_PORTABLE) && (defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__)))
#define OTDF_SIMD_KERNELS 1
#endif

namespace otdf::simd {

enum class KernelIsa { portable, avx2_fma, avx512 };

// The path of this translation unit.
inline constexpr KernelIsa kernel_isa =
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
    KernelIsa::portable;
#elif defined(__AVX512F__)
    KernelIsa::avx512;
#elif defined(__AVX2__) && defined(__FMA__)
    KernelIsa::avx2_fma;
#else
    KernelIsa::portable;
#endif

[[nodiscard]] constexpr const char* name(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::avx512: return "avx512";
    case KernelIsa::avx2_fma: return "avx2-fma";
    case KernelIsa::portable: break;
  }
  return "portable";
}

// Vector registers of T, Bytes wide (32: AVX2, 64: AVX-512). Only the specialisations the
// target supports exist.
template <class T, int Bytes>
struct Packet;

#if defined(__AVX2__) && defined(__FMA__)
template <>
struct Packet<float, 32> {
  using type = __m256;
  static constexpr int size = 8;
  static type load(const float* p) { return _mm256_loadu_ps(p); }
  static void store(float* p, type v) { _mm256_storeu_ps(p, v); }
  static type set1(float x) { return _mm256_set1_ps(x); }
  static type zero() { return _mm256_setzero_ps(); }
  static type fmadd(type a, type b, type c) { return _mm256_fmadd_ps(a, b, c); }
  static type add(type a, type b) { return _mm256_add_ps(a, b); }
};
template <>
struct Packet<double, 32> {
  using type = __m256d;
  static constexpr int size = 4;
  static type load(const double* p) { return _mm256_loadu_pd(p); }
  static type load(const float* p) { return _mm256_cvtps_pd(_mm_loadu_ps(p)); }  // widened, exact
  // The low / high half of a float packet (8 floats), widened exactly.
  static type widen_lo(__m256 x) { return _mm256_cvtps_pd(_mm256_castps256_ps128(x)); }
  static type widen_hi(__m256 x) { return _mm256_cvtps_pd(_mm256_extractf128_ps(x, 1)); }
  static void store(double* p, type v) { _mm256_storeu_pd(p, v); }
  static type set1(double x) { return _mm256_set1_pd(x); }
  static type zero() { return _mm256_setzero_pd(); }
  static type fmadd(type a, type b, type c) { return _mm256_fmadd_pd(a, b, c); }
  static type add(type a, type b) { return _mm256_add_pd(a, b); }
  static double sum(type v) {  // ((v0 + v2) + (v1 + v3))
    const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
    return _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
  }
};
#endif

#if defined(__AVX512F__)
template <>
struct Packet<float, 64> {
  using type = __m512;
  static constexpr int size = 16;
  static type load(const float* p) { return _mm512_loadu_ps(p); }
  static void store(float* p, type v) { _mm512_storeu_ps(p, v); }
  static type set1(float x) { return _mm512_set1_ps(x); }
  static type zero() { return _mm512_setzero_ps(); }
  static type fmadd(type a, type b, type c) { return _mm512_fmadd_ps(a, b, c); }
  static type add(type a, type b) { return _mm512_add_ps(a, b); }
};
template <>
struct Packet<double, 64> {
  using type = __m512d;
  static constexpr int size = 8;
  static type load(const double* p) { return _mm512_loadu_pd(p); }
  static type load(const float* p) { return _mm512_cvtps_pd(_mm256_loadu_ps(p)); }  // widened, exact
  // The low / high half of a float packet (16 floats), widened exactly.
  static type widen_lo(__m512 x) { return _mm512_cvtps_pd(_mm512_castps512_ps256(x)); }
  static type widen_hi(__m512 x) {
    return _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(x), 1)));
  }
  static void store(double* p, type v) { _mm512_storeu_pd(p, v); }
  static type set1(double x) { return _mm512_set1_pd(x); }
  static type zero() { return _mm512_setzero_pd(); }
  static type fmadd(type a, type b, type c) { return _mm512_fmadd_pd(a, b, c); }
  static type add(type a, type b) { return _mm512_add_pd(a, b); }
  static double sum(type v) { return _mm512_reduce_add_pd(v); }
};
#endif

// The widest packet of this translation unit's kernel path, in bytes (0: portable, no packets).
inline constexpr int packet_bytes = kernel_isa == KernelIsa::avx512 ? 64 : kernel_isa == KernelIsa::avx2_fma ? 32 : 0;

}  // namespace otdf::simd
