#pragma once
// What arithmetic a result was computed with: the instruction set this binary was compiled
// for, Eigen's SIMD paths, the compiler, portable mode (CMake OTDF_PORTABLE), and the CPU it
// runs on. Every run's metadata records these (summary.json of `otdf train`, the attributes of
// a dataset written by `otdf collect`, score files), because a seed and a thread count
// reproduce a run bit for bit only with the same binary (instruction set) — or, in portable
// mode, with the same source and compiler on any x86-64 host (docs/architecture.md,
// "Reproducibility").
#include <string>
#include <utility>
#include <vector>

#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#include <cpuid.h>
#define OTDF_HAVE_CPUID 1
#endif

#include "otdf/core/eigen.hpp"
#include "otdf/core/simd.hpp"

namespace otdf {

// Portable mode of this translation unit (the build defines OTDF_PORTABLE=1).
[[nodiscard]] constexpr bool portable_build() {
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
  return true;
#else
  return false;
#endif
}

// The x86 features the compiler was allowed to use (predefined macros), widest last.
[[nodiscard]] inline std::string compiled_isa() {
  std::string s;
  const auto add = [&](const char* f) {  // (appends, not operator+: GCC 12 -Wrestrict false positive)
    if (!s.empty()) s += ' ';
    s += f;
  };
#if defined(__x86_64__)
  add("x86-64");
#elif defined(__aarch64__)
  add("aarch64");
#endif
#ifdef __SSE2__
  add("sse2");
#endif
#ifdef __SSE4_2__
  add("sse4.2");
#endif
#ifdef __AVX__
  add("avx");
#endif
#ifdef __AVX2__
  add("avx2");
#endif
#ifdef __FMA__
  add("fma");
#endif
#ifdef __AVX512F__
  add("avx512f");
#endif
#ifdef __AVX512BW__
  add("avx512bw");
#endif
#ifdef __AVX512VL__
  add("avx512vl");
#endif
#ifdef __AVX512DQ__
  add("avx512dq");
#endif
  return s.empty() ? std::string("unknown") : s;
}

[[nodiscard]] inline std::string compiler_id() {
#if defined(__clang__)
  return "clang " __clang_version__;
#elif defined(__GNUC__)
  return "gcc " __VERSION__;
#else
  return "unknown";
#endif
}

// Eigen's SIMD paths ("None" when vectorisation is off, as in portable mode).
[[nodiscard]] inline std::string eigen_simd() {
  std::string s = Eigen::SimdInstructionSetsInUse();
#ifdef EIGEN_DONT_VECTORIZE
  s += " (EIGEN_DONT_VECTORIZE)";
#endif
  return s;
}

// The compile settings that change the arithmetic besides the ISA.
[[nodiscard]] inline std::string arithmetic_flags() {
  std::string s = portable_build() ? "portable" : "native-order";
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
  s += " fp-contract=off";
#elif defined(__GNUC__)
  s += " fp-contract=compiler-default";
#endif
#ifdef EIGEN_TEST_SPECIFIC_BLOCKING_SIZES
  s += " gemm-blocking=fixed";
#else
  s += " gemm-blocking=cache-sized";
#endif
#ifdef __FAST_MATH__
  s += " fast-math";
#endif
  s += " kernels=";  // the hand-written GEMM / Sinkhorn sweep path (core/simd.hpp)
  s += simd::name(simd::kernel_isa);
  return s;
}

struct HostCpu {
  std::string model = "unknown";
  std::string features;  // the SIMD-relevant cpuid bits, space separated
};

// The CPU this process runs on (cpuid; "unknown" off x86).
[[nodiscard]] inline HostCpu host_cpu() {
  HostCpu h;
#ifdef OTDF_HAVE_CPUID
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (__get_cpuid(0x80000000u, &a, &b, &c, &d) && a >= 0x80000004u) {
    char brand[49] = {};
    for (unsigned leaf = 0; leaf < 3; ++leaf) {
      unsigned r[4] = {};
      __get_cpuid(0x80000002u + leaf, &r[0], &r[1], &r[2], &r[3]);
      for (int k = 0; k < 4; ++k)
        for (int byte = 0; byte < 4; ++byte) brand[leaf * 16 + k * 4 + byte] = static_cast<char>((r[k] >> (8 * byte)) & 0xff);
    }
    std::string m(brand);
    const auto first = m.find_first_not_of(' '), last = m.find_last_not_of(' ');
    if (first != std::string::npos) h.model = m.substr(first, last - first + 1);
  }
  std::vector<std::string> f;
  if (__get_cpuid(1, &a, &b, &c, &d)) {
    if (d & (1u << 26)) f.emplace_back("sse2");
    if (c & (1u << 20)) f.emplace_back("sse4.2");
    if (c & (1u << 28)) f.emplace_back("avx");
    if (c & (1u << 12)) f.emplace_back("fma");
  }
  if (__get_cpuid_count(7, 0, &a, &b, &c, &d)) {
    if (b & (1u << 5)) f.emplace_back("avx2");
    if (b & (1u << 16)) f.emplace_back("avx512f");
    if (b & (1u << 17)) f.emplace_back("avx512dq");
    if (b & (1u << 30)) f.emplace_back("avx512bw");
    if (b & (1u << 31)) f.emplace_back("avx512vl");
  }
  for (const auto& s : f) {
    if (!h.features.empty()) h.features += ' ';
    h.features += s;
  }
#endif
  return h;
}

// The fields every run's metadata records, in a fixed order:
//   build_isa, build_eigen_simd, build_arithmetic, build_compiler, host_cpu, host_cpu_features.
using BuildFields = std::vector<std::pair<std::string, std::string>>;
[[nodiscard]] inline BuildFields build_info_fields() {
  const HostCpu h = host_cpu();
  return {{"build_isa", compiled_isa()},         {"build_eigen_simd", eigen_simd()},
          {"build_arithmetic", arithmetic_flags()}, {"build_compiler", compiler_id()},
          {"host_cpu", h.model},                  {"host_cpu_features", h.features}};
}

// The same fields as one line, "key=value; key=value" (a single string attribute).
[[nodiscard]] inline std::string build_info_line(const BuildFields& fields = build_info_fields()) {
  std::string s;
  for (const auto& [k, v] : fields) s += (s.empty() ? "" : "; ") + k + "=" + v;
  return s;
}

}  // namespace otdf
