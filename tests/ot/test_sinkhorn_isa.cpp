// The ISA path of the stored-kernel Sinkhorn sweep (core/simd.hpp, ot::ot::detail::SimdSweep)
// against the portable fixed-lane dot products and plain loops, and the whole solve on that
// path against the independent log-domain reference. Built twice (tests/CMakeLists.txt): with
// the build's -march and with -mno-avx512f, so an AVX-512 host checks both vector paths.
#include <doctest/doctest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "otdf/core/simd.hpp"
#include "sinkhorn_test_util.hpp"

namespace ot_test_sinkhorn_isa {

using namespace sinkhorn_test;

TEST_CASE("sinkhorn sweep: the kernel path of this build is the one its -march implies") {
  std::printf("sinkhorn sweep path: %s\n", simd::name(simd::kernel_isa));
  CHECK(ot::detail::KernelSweep<PointCloud<Cosine, double>, double>::simd_sweep ==
        (simd::kernel_isa != simd::KernelIsa::portable));
#if defined(OTDF_EXPECT_KERNEL_ISA) && defined(__AVX2__) && defined(__FMA__)
  CHECK(std::string(simd::name(simd::kernel_isa)) == OTDF_EXPECT_KERNEL_ISA);
#endif
}

#ifdef OTDF_SIMD_KERNELS
TEST_CASE("sinkhorn sweep: the ISA dot products and column update agree with the portable loops") {
  using K = ot::detail::SimdSweep<simd::packet_bytes>;
  Rng rng(4);
  for (Index m : {1, 3, 7, 8, 16, 17, 63, 64, 1001}) {
    CAPTURE(m);
    std::vector<double> kd(static_cast<std::size_t>(4 * m)), v(static_cast<std::size_t>(m));
    std::vector<float> kf(kd.size());
    for (std::size_t i = 0; i < kd.size(); ++i) {
      kf[i] = static_cast<float>(rng.uniform(0.0, 1.0));
      kd[i] = kf[i];  // the same values in both storage types
    }
    for (auto& x : v) x = rng.uniform(0.5, 2.0);
    const double* const rd[4] = {kd.data(), kd.data() + m, kd.data() + 2 * m, kd.data() + 3 * m};
    const float* const rf[4] = {kf.data(), kf.data() + m, kf.data() + 2 * m, kf.data() + 3 * m};

    double isa[4], isa_f[4], portable[4];
    K::dots4(rd, v.data(), m, isa);
    K::dots4(rf, v.data(), m, isa_f);
    ot::detail::dots_fixed_lanes<4>(rd, v.data(), m, portable);
    for (int r = 0; r < 4; ++r) {
      CAPTURE(r);
      CHECK(isa_f[r] == isa[r]);  // float K is widened exactly: same sums
      CHECK(std::abs(isa[r] - portable[r]) <= 4.0 * static_cast<double>(m) * 1.2e-16 * portable[r]);
    }

    const double u[4] = {0.3, 1.7, 0.01, 2.5};
    std::vector<double> acc(static_cast<std::size_t>(m), 0.25), acc_f = acc, plain = acc;
    K::axpy4(rd, u, acc.data(), m);
    K::axpy4(rf, u, acc_f.data(), m);
    for (Index j = 0; j < m; ++j)
      plain[static_cast<std::size_t>(j)] += u[0] * rd[0][j] + u[1] * rd[1][j] + u[2] * rd[2][j] + u[3] * rd[3][j];
    CHECK(acc_f == acc);
    for (Index j = 0; j < m; ++j) CHECK(std::abs(acc[j] - plain[j]) <= 8 * 1.2e-16 * plain[j]);
  }
}

// Float ulps between a and b (finite, same sign or zero).
long float_ulps(float a, float b) {
  return std::labs(static_cast<long>(std::bit_cast<std::int32_t>(a)) - static_cast<long>(std::bit_cast<std::int32_t>(b)));
}

TEST_CASE("sinkhorn kernel fill: exp_to_float gives the float nearest exp(scale c), 0 and inf beyond float's range") {
  Rng rng(8);
  // Costs and scales as the fill sees them (C̃ in [0, 2], −1/ε up to −200) and arguments across
  // the whole float range: normal, subnormal (x < −87.3), underflow and overflow.
  std::vector<double> c, scale;
  for (int i = 0; i < 200000; ++i) {
    c.push_back(rng.uniform(0.0, 2.0));
    scale.push_back(-rng.uniform(0.5, 200.0));
  }
  for (int i = 0; i < 200000; ++i) {
    c.push_back(rng.uniform(-120.0, 100.0));
    scale.push_back(1.0);
  }
  long mismatches = 0, worst = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    float k = 0;
    ot::detail::exp_to_float(&c[i], scale[i], &k, 1);
    const float ref = static_cast<float>(std::exp(c[i] * scale[i]));
    if (k != ref) {
      ++mismatches;
      worst = std::max(worst, std::isfinite(ref) ? float_ulps(k, ref) : 1000L);
    }
  }
  CHECK(worst <= 1);
  CHECK(mismatches <= 4);  // ≈ 1e-11 ulp from the true value: a midpoint case is a rarity
  // A whole row at once (vector iterations) gives the same bits as one entry at a time.
  std::vector<float> row(c.size());
  ot::detail::exp_to_float(c.data() + 1, 1.0, row.data(), static_cast<Index>(c.size() - 1));
  for (std::size_t i = 1; i < c.size(); i += 997) {
    float k = 0;
    ot::detail::exp_to_float(&c[i], 1.0, &k, 1);
    CHECK(std::bit_cast<std::uint32_t>(row[i - 1]) == std::bit_cast<std::uint32_t>(k));
  }
  const auto one = [](double x) {
    float k = 0;
    ot::detail::exp_to_float(&x, 1.0, &k, 1);
    return k;
  };
  CHECK(one(0.0) == 1.0f);
  CHECK(one(-1e-300) == 1.0f);
  CHECK(one(-103.9) == static_cast<float>(std::exp(-103.9)));  // the smallest subnormal
  CHECK(one(-104.5) == 0.0f);
  CHECK(one(-1e6) == 0.0f);
  CHECK(one(88.7) == static_cast<float>(std::exp(88.7)));
  CHECK(std::isinf(one(88.8)));
  CHECK(std::isinf(one(1e6)));
}

TEST_CASE("sinkhorn sweep: the first group's column update stores what an update of a zeroed acc gives") {
  using K = ot::detail::SimdSweep<simd::packet_bytes>;
  Rng rng(5);
  for (Index m : {1, 9, 64, 1001}) {
    CAPTURE(m);
    constexpr int R = K::single_rows;
    std::vector<double> kd(static_cast<std::size_t>(R * m));
    std::vector<float> kf(kd.size());
    for (std::size_t i = 0; i < kd.size(); ++i) kd[i] = kf[i] = static_cast<float>(rng.uniform(0.0, 1.0));
    const double* const rd[4] = {kd.data(), kd.data() + m, kd.data() + 2 * m, kd.data() + 3 * m};
    const float* const rf[4] = {kf.data(), kf.data() + m, kf.data() + 2 * m, kf.data() + 3 * m};
    const float* rf8[R];
    for (int r = 0; r < R; ++r) rf8[r] = kf.data() + r * m;
    const double u[4] = {0.3, 1.7, 0.01, 2.5};
    const double u8[R] = {0.3, 1.7, 0.01, 2.5, 0.9, 3.1, 0.2, 1.1};
    const std::vector<double> zero(static_cast<std::size_t>(m), 0.0), junk(static_cast<std::size_t>(m), 7.5);
    auto a = zero, b = junk;
    K::axpy4<false>(rd, u, a.data(), m);
    K::axpy4<true>(rd, u, b.data(), m);  // never reads the junk
    CHECK(a == b);
    a = zero, b = junk;
    K::axpy_single<false>(rf, u, a.data(), m);
    K::axpy_single<true>(rf, u, b.data(), m);
    CHECK(a == b);
    a = zero, b = junk;
    K::axpy_single<false>(rf8, u8, a.data(), m);
    K::axpy_single<true>(rf8, u8, b.data(), m);
    CHECK(a == b);
    // an 8-row column update in double: the in-order FMA chain of the 8 rows, bit for bit
    const double* rd8[R];
    for (int r = 0; r < R; ++r) rd8[r] = kd.data() + r * m;
    b = junk;
    K::column_update(rd8, u8, b.data(), m, false, true);
    for (Index j = 0; j < m; ++j) {
      double chain = 0;
      for (int r = 0; r < R; ++r) chain = std::fma(u8[r], rd8[r][j], chain);
      CHECK(b[static_cast<std::size_t>(j)] == chain);
    }
  }
}

// The float kernel's float-arithmetic sweep (SimdSweep::dots4_single / axpy_single) against
// double sums of the same float entries: within the rounding of float products and of the
// float partial sums (all terms positive, so relative to the sum), for u and v of any
// magnitude (the power-of-two scaling keeps the float copies in range).
TEST_CASE("sinkhorn sweep: float arithmetic stays within float rounding of the double sums, any scale") {
  using K = ot::detail::SimdSweep<simd::packet_bytes>;
  constexpr double unit = 0.5 * static_cast<double>(std::numeric_limits<float>::epsilon());
  // float partial sums of up to chunk / (2 WF) products per accumulator, then one add of the
  // two accumulators, the product itself and the rounding of v
  const double dots_tol = (static_cast<double>(K::chunk) / (2.0 * K::WF) + 4.0) * unit;
  constexpr int R = K::single_rows;  // rows per column update in the sweep
  const double axpy_tol = (R + 2.0) * unit;  // R float products summed, the rounding of u
  Rng rng(6);
  for (Index m : {1, 5, 31, 32, 33, 255, 256, 257, 1001, 5000}) {
    for (double scale : {1e-200, 1e-30, 1.0, 1e30, 1e200}) {
      CAPTURE(m);
      CAPTURE(scale);
      std::vector<float> kf(static_cast<std::size_t>(R * m));
      for (auto& x : kf) x = static_cast<float>(rng.uniform(1e-3, 1.0));
      std::vector<double> v(static_cast<std::size_t>(m));
      for (auto& x : v) x = scale * rng.uniform(0.5, 2.0);
      const float* const rf[4] = {kf.data(), kf.data() + m, kf.data() + 2 * m, kf.data() + 3 * m};
      // the sweep's float copy of v (KernelSweep::scale_v)
      int e = 0;
      std::frexp(*std::max_element(v.begin(), v.end()), &e);
      std::vector<float> vf(v.size());
      for (std::size_t j = 0; j < v.size(); ++j) vf[j] = static_cast<float>(std::ldexp(v[j], -e));
      double got[4];
      K::dots4_single(rf, vf.data(), v.data(), std::ldexp(1.0, e), m, got);
      for (int r = 0; r < 4; ++r) {
        double want = 0;
        for (Index j = 0; j < m; ++j) want += static_cast<double>(rf[r][j]) * v[static_cast<std::size_t>(j)];
        CAPTURE(r);
        CHECK(std::isfinite(got[r]));
        CHECK(std::abs(got[r] - want) <= dots_tol * want);
      }

      double u[R];
      for (int r = 0; r < R; ++r) u[r] = scale * (r % 2 ? rng.uniform(0.01, 0.1) : rng.uniform(1.0, 3.0));
      const float* rows[R];
      for (int r = 0; r < R; ++r) rows[r] = kf.data() + r * m;
      std::vector<double> acc(static_cast<std::size_t>(m), 0.25 * scale), want = acc;
      K::axpy_single<false>(rows, u, acc.data(), m);
      for (Index j = 0; j < m; ++j) {
        double add = 0;
        for (int r = 0; r < R; ++r) add += u[r] * static_cast<double>(rows[r][j]);
        const auto jj = static_cast<std::size_t>(j);
        CHECK(std::abs(acc[jj] - (want[jj] + add)) <= axpy_tol * add + 2 * std::abs(want[jj]) * 1.2e-16);
      }
    }
  }
}
#endif

TEST_CASE("sinkhorn sweep: a solve on this build's path equals the log-domain reference") {
  Rng rng(8);
  const Mat x = gaussian(70, 5, rng), y = gaussian(45, 5, rng);  // 70 rows: 17 blocks of 4 + 2 rows
  const Vec a = random_weights(70, rng), b = random_weights(45, rng);
  for (const auto precision : {KernelPrecision::scalar, KernelPrecision::single}) {
    CAPTURE(to_string(precision));
    const PointCloud<SqEuclidean, double> geom(x, y, {.epsilon = Epsilon::absolute(0.5), .storage = Storage::dense});
    const auto out = sinkhorn(LinearProblem(geom, a, b),
                              {.threshold = 0, .max_iterations = 50, .path = SinkhornPath::kernel, .kernel_precision = precision});
    const Mat c = *geom.stored_cost();
    const double eps = geom.epsilon();
    const auto ref = reference_sinkhorn(c, a, b, eps, 50);
    const double tol = precision == KernelPrecision::scalar ? 1e-11 : 1e-6;
    CHECK(rel_diff(out.plan(), reference_plan(c, ref, eps)) < tol);
  }
}

}  // namespace ot_test_sinkhorn_isa
