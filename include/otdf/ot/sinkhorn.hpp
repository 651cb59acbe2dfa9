#pragma once
// Sinkhorn for LinearProblem with ott-jax 0.4.5 semantics (see docs/ot.md):
//   f = g = 0; each iteration updates g first, then f with the new g (Gauss–Seidel):
//     g_j ← tau_b · (ε log b_j − ε LSE_i((f_i − C̃_ij)/ε))
//     f_i ← tau_a · (ε log a_i − ε LSE_j((g_j − C̃_ij)/ε))
//   the error is computed on the last iteration of each block of inner_iterations and on
//   iteration max_iterations − 1; after each block the loop stops if error < threshold or the
//   error is not finite. Balanced: error = ‖colsum(P) − b‖₁. Unbalanced: ott's gradient norm
//   ‖rowsum(P) − a·e^{−f/ρ_a}‖₁ + ‖colsum(P) − b·e^{−g/ρ_b}‖₁ (ρ = ε·tau/(1 − tau); the
//   e^{−h/ρ} factor is 1 for a side with tau = 1).
//
// Two paths behind one interface, both doing ONE sweep over the rows per iteration (the row
// update of f and the column accumulation for the next g share it):
//   kernel: K = exp(−C̃/ε) (stored when the geometry is dense and K fits the budget, else
//           recomputed per block), scalings u = e^{f/ε}, v = e^{g/ε}; chosen automatically
//           when no kernel entry can underflow or overflow.
//   log:    stabilised log-sum-exp on C̃ blocks (two exp per entry and iteration).
// Column sums are accumulated per fixed row block and combined in block order, so results do
// not depend on the thread count.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "otdf/core/parse_number.hpp"
#include "otdf/core/eigen.hpp"
#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/memory.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/simd.hpp"
#include "otdf/ot/detail/blocks.hpp"
#include "otdf/ot/geometry.hpp"
#include "otdf/ot/problem.hpp"
#include "otdf/ot/solver.hpp"

namespace otdf::ot {

enum class SinkhornPath { automatic, kernel, log };
// Storage type of the kernel matrix on the kernel path: the compute type, or float (half the
// memory and memory traffic; K then carries float rounding, ~6e-8 relative per entry).
enum class KernelPrecision { scalar, single };

}  // namespace otdf::ot

template <>
struct otdf::EnumNames<otdf::ot::SinkhornPath> {
  using P = otdf::ot::SinkhornPath;
  static constexpr const char* parameter = "path";
  static constexpr std::array<EnumName<P>, 3> names{{{P::automatic, "automatic"}, {P::kernel, "kernel"}, {P::log, "log"}}};
};
// Named by the storage type for the double compute type (what score files record and the CLI
// accepts); "scalar" / "single" are accepted too.
template <>
struct otdf::EnumNames<otdf::ot::KernelPrecision> {
  using K = otdf::ot::KernelPrecision;
  static constexpr const char* parameter = "kernel_precision";
  static constexpr std::array<EnumName<K>, 4> names{
      {{K::scalar, "double"}, {K::single, "float"}, {K::scalar, "scalar"}, {K::single, "single"}}};
};

namespace otdf::ot {

using otdf::to_string;

struct SinkhornOptions {
  double threshold = 1e-9;    // OTDF's value (ott's default is 1e-3)
  int max_iterations = 100;   // OTDF's value (ott's default is 2000)
  int inner_iterations = 10;  // ott's default
  SinkhornPath path = SinkhornPath::automatic;
  // Threads (0 = all); unset: the geometry's threads() setting.
  std::optional<int> threads = std::nullopt;
  // The kernel path stores K = exp(−C̃/ε) (n·m scalars) when the geometry is dense and K
  // fits in this many bytes; otherwise it recomputes kernel blocks every iteration.
  std::size_t kernel_memory_budget_bytes = std::size_t(2) << 30;
  KernelPrecision kernel_precision = KernelPrecision::scalar;
  // Also compute Σ_j P_ij·C_ij per row (SinkhornOutput::row_costs, the OTDF score) while a
  // stored kernel is still at hand: P = u K v and C̃ = −ε log K, one read of K instead of a
  // cost recomputation plus an exp per entry afterwards.
  bool row_costs = false;
  // Threads of the sweeps: no more than leave each this many kernel entries per pass (a
  // small problem's pass is shorter than a fork/join; 0: always `threads`). Results do not
  // depend on it (nor on the thread count).
  std::size_t min_entries_per_thread = std::size_t(1) << 20;
};

// Caller-owned buffers for the stored kernel, reused across solves (e.g. the chunks of
// `otdf score`): a fresh n·m allocation pays the OS page faults again (few with huge pages,
// see core/memory.hpp, but not none). Not thread-safe: one workspace per concurrent solve.
// Results do not depend on whether a workspace is used.
struct SinkhornWorkspace {
  template <class T>
  using Buffer = std::vector<T, HugePageAllocator<T>>;
  Buffer<double> kernel_double;
  Buffer<float> kernel_float;

  template <class T>
  Buffer<T>& kernel() {
    if constexpr (std::is_same_v<T, float>)
      return kernel_float;
    else
      return kernel_double;
  }
  // Give the memory back.
  void release() {
    Buffer<double>().swap(kernel_double);
    Buffer<float>().swap(kernel_float);
  }
};

template <Geometry G>
struct SinkhornOutput {
  using Scalar = typename G::scalar_type;
  using Vec = Vector<Scalar>;
  using Matrix = RowMatrix<Scalar>;

  Vec f, g;                             // dual potentials (lse form, as ott returns them)
  int iterations = 0;                   // iterations run
  double error = std::numeric_limits<double>::infinity();  // last computed error
  std::vector<double> errors;           // every computed error, in order
  std::vector<int> error_iterations;    // the (0-based) iteration of each entry of errors
  double threshold = 0;                 // the solve's threshold (converged() compares with it)
  Scalar epsilon = 0;                   // ε used
  SinkhornPath path = SinkhornPath::log;  // path actually used (kernel or log)
  bool float_kernel = false;            // the kernel path stored K in float (KernelPrecision::single, float-safe)
  const G* geometry = nullptr;          // the solved geometry (must outlive this output)
  int threads = 0;
  // Σ_j P_ij·C_ij (unscaled C) from inside the solve when SinkhornOptions::row_costs was set
  // and the kernel was stored; empty otherwise. row_transport_cost(unscaled) returns it.
  Vec row_costs;

  // Last error finite and < threshold.
  [[nodiscard]] bool converged() const { return std::isfinite(error) && error < threshold; }

  // P_ij = exp((f_i + g_j − C̃_ij)/ε), dense n×m.
  [[nodiscard]] Matrix plan() const {
    Matrix p(geometry->n(), geometry->m());
    for_each_plan_block([&](Index, Index r0, const RowMap<Scalar>& pb, const ConstRowMap<Scalar>&) {
      p.middleRows(r0, pb.rows()) = pb;
    });
    return p;
  }
  // Row sums of P (n).
  [[nodiscard]] Vec row_marginal() const {
    Vec r(geometry->n());
    for_each_plan_block([&](Index, Index r0, const RowMap<Scalar>& pb, const ConstRowMap<Scalar>&) {
      r.segment(r0, pb.rows()) = pb.rowwise().sum();
    });
    return r;
  }
  // Column sums of P (m), combined over row blocks in block order.
  [[nodiscard]] Vec col_marginal() const {
    const Index m = geometry->m();
    Matrix parts(detail::block_count(geometry->n()), m);
    for_each_plan_block([&](Index b, Index, const RowMap<Scalar>& pb, const ConstRowMap<Scalar>&) {
      parts.row(b) = pb.colwise().sum();
    });
    return parts.colwise().sum().transpose();
  }
  // For every row i: Σ_j P_ij·D_ij with D = C (unscaled, the default: OTDF's score is
  // −this) or D = C̃. O(n + m) extra memory (blockwise), any storage mode.
  [[nodiscard]] Vec row_transport_cost(CostView view = CostView::unscaled) const {
    if (row_costs.size() == geometry->n())
      return view == CostView::unscaled ? row_costs : Vec(row_costs * geometry->inv_scale());
    Vec r(geometry->n());
    const Scalar to_view = view == CostView::unscaled ? Scalar(1) / geometry->inv_scale() : Scalar(1);
    for_each_plan_block([&](Index, Index r0, const RowMap<Scalar>& pb, const ConstRowMap<Scalar>& cb) {
      for (Index i = 0; i < pb.rows(); ++i) r[r0 + i] = pb.row(i).dot(cb.row(i)) * to_view;
    });
    return r;
  }
  // <P, D>, D = C̃ (default) or C.
  [[nodiscard]] double transport_cost(CostView view = CostView::scaled) const {
    return row_transport_cost(view).template cast<double>().sum();
  }

  // fn(block_index, first_row, P block (rows×m), C̃ block (rows×m)) over the fixed 64-row
  // blocks, in parallel (fn must only write per-block / per-row results).
  template <class F>
  void for_each_plan_block(F&& fn) const {
    const Index m = geometry->m();
    const Scalar inv_eps = Scalar(1) / epsilon;
    const Matrix* stored = geometry->stored_cost();
    struct Buffers {
      Matrix c, p;
    };
    detail::ThreadScratch<Buffers> scratch(threads);
    detail::for_each_block(geometry->n(), threads, [&](Index b, Index r0, Index rows) {
      auto& [cbuf, pbuf] = scratch.local();
      pbuf.resize(rows, m);
      const Scalar* cp = stored ? stored->data() + r0 * m : nullptr;
      if (!cp) {
        cbuf.resize(rows, m);
        geometry->cost_rows(r0, as_map(cbuf), CostView::scaled);
        cp = cbuf.data();
      }
      const ConstRowMap<Scalar> cb(cp, rows, m, Eigen::OuterStride<>(m));
      for (Index i = 0; i < rows; ++i)
        pbuf.row(i).array() =
            ((g.transpose().array() - cb.row(i).array() + f[r0 + i]) * inv_eps).exp();
      fn(b, r0, as_map(pbuf), cb);
    });
  }
};

namespace detail {

// Blocks of C̃: pointers into the stored matrix, or recomputed into a caller buffer.
template <class G>
class CostBlocks {
 public:
  using S = typename G::scalar_type;
  explicit CostBlocks(const G& geom) : geom_(geom), stored_(geom.stored_cost()) {}
  const S* get(Index r0, Index rows, RowMatrix<S>& buf) const {
    if (stored_) return stored_->data() + r0 * geom_.m();
    buf.resize(rows, geom_.m());
    geom_.cost_rows(r0, as_map(buf), CostView::scaled);
    return buf.data();
  }
  [[nodiscard]] bool stored() const { return stored_ != nullptr; }
  [[nodiscard]] const G& geometry() const { return geom_; }

 private:
  const G& geom_;
  const RowMatrix<S>* stored_;
};

// Row stride of K in storage type KS: m rounded up to whole 64-byte cache lines, so that every
// row of a line-aligned buffer starts on a line. Unpadded, a 5000-column float K starts every
// other row half-way into a line and half of the sweep's 64-byte loads span two lines (the
// float sweep took 1.2x as long). The padding entries are 0 and never read.
template <class KS>
constexpr Index kernel_row_stride(Index m) {
  constexpr Index per_line = 64 / static_cast<Index>(sizeof(KS));
  return (m + per_line - 1) / per_line * per_line;
}

#ifdef OTDF_SIMD_KERNELS
// out[j] = float(exp(scale · c[j])): a float K's entries in one vectorised pass (scaling, exp,
// narrowing), 29 ms for 5e7 entries against 37 ms for Eigen's double exp (it divides) and a
// narrowing loop. exp in double to ≈ 1e-14 relative: x = k ln 2 + r with k = round(x / ln 2)
// (two-part ln 2), a degree-10 Taylor polynomial in r (|r| ≤ ln 2 / 2: truncation 6e-12,
// Estrin's scheme), times 2^k built in the exponent bits; the float nearest exp(x) then,
// unless exp(x) lies within ≈ 1e-11 ulp of a float midpoint (none in 2e6 random x). x beyond
// [−110, 100] is clamped, where the float result is 0 or ∞ anyway (subnormal results round
// correctly: the double is normal). Explicit fma throughout: the same bits in vector and
// scalar iterations, whatever the alignment, vector width or contraction setting.
inline void exp_to_float(const double* c, double scale, float* out, Index n) {
  constexpr double log2e = 1.4426950408889634, ln2_hi = 0.6931471805599453, ln2_lo = 2.3190468138462996e-17;
  constexpr double magic = 0x1.8p52;  // x + magic rounds x to an integer held in the low bits
#pragma omp simd
  for (Index j = 0; j < n; ++j) {
    double x = c[j] * scale;
    x = x < -110.0 ? -110.0 : x;  // ternaries, not std::min/max: GCC turned those into gathers
    x = x > 100.0 ? 100.0 : x;
    const double k = std::fma(x, log2e, magic) - magic;
    const double r = std::fma(k, -ln2_lo, std::fma(k, -ln2_hi, x));
    const double r2 = r * r, r4 = r2 * r2;
    const double a01 = r + 1.0, a23 = std::fma(r, 1.0 / 6, 0.5), a45 = std::fma(r, 1.0 / 120, 1.0 / 24),
                 a67 = std::fma(r, 1.0 / 5040, 1.0 / 720), a89 = std::fma(r, 1.0 / 362880, 1.0 / 40320);
    const double b0 = std::fma(r2, a23, a01), b1 = std::fma(r2, a67, a45), b2 = std::fma(r2, 1.0 / 3628800, a89);
    const double p = std::fma(r4, std::fma(r4, b2, b1), b0);
    const auto bits = std::bit_cast<std::uint64_t>(k + magic);  // low bits: k (two's complement)
    out[j] = static_cast<float>(p * std::bit_cast<double>((bits + 1023) << 52));
  }
}
#endif

// Blocks of K = exp(−C̃/ε) in storage type KS (the compute type, or float to halve memory
// and bandwidth), rows kernel_row_stride apart: materialised once when n·stride·sizeof(KS)
// fits the budget, else recomputed from C̃ blocks on every call.
template <class G, class KS>
class KernelBlocks {
 public:
  using S = typename G::scalar_type;
  using Buffer = SinkhornWorkspace::Buffer<KS>;  // line-aligned (HugePageAllocator)
  KernelBlocks(const G& geom, std::size_t budget, int threads, Buffer* reuse)
      : costs_(geom), inv_eps_(S(1) / geom.epsilon()), m_(geom.m()), ld_(kernel_row_stride<KS>(m_)),
        kernel_(reuse ? *reuse : own_) {
    const double bytes = static_cast<double>(geom.n()) * static_cast<double>(ld_) * sizeof(KS);
    if (bytes > static_cast<double>(budget)) return;
    stored_ = true;
    // resize keeps the capacity of a reused buffer; every entry is overwritten below
    kernel_.resize(static_cast<std::size_t>(geom.n() * ld_));
    ThreadScratch<RowMatrix<S>> scratch(threads);
    for_each_block(geom.n(), threads, [&](Index, Index r0, Index rows) {
      fill(costs_.get(r0, rows, scratch.local()), rows, kernel_.data() + r0 * ld_);
    });
  }
  [[nodiscard]] bool stored() const { return stored_; }
  // Distance between consecutive rows of what get() returns.
  [[nodiscard]] Index row_stride() const { return ld_; }
  // Rows r0 .. r0 + rows − 1 of K, row_stride() apart; cbuf / kbuf are caller scratch buffers.
  const KS* get(Index r0, Index rows, RowMatrix<S>& cbuf, Buffer& kbuf) const {
    if (stored()) return kernel_.data() + r0 * ld_;
    kbuf.resize(static_cast<std::size_t>(rows * ld_));
    fill(costs_.get(r0, rows, cbuf), rows, kbuf.data());
    return kbuf.data();
  }

 private:
  static constexpr Index kLine = 64 / static_cast<Index>(sizeof(S));  // entries of S per cache line
  // k = exp(−c/ε) for `rows` rows of m costs (contiguous) into rows ld_ apart (line-aligned),
  // padding zeroed: a float K of double costs in one pass (exp_to_float, ISA builds), any other
  // through Eigen's packet exp (fill_row). Either way an entry's bits depend neither on where
  // its row starts nor on m.
  void fill(const S* c, Index rows, KS* k) const {
    for (Index i = 0; i < rows; ++i) {
      KS* ki = k + i * ld_;
      if constexpr (kOnePassFloat) exp_to_float(c + i * m_, -inv_eps_, ki, m_);
      else fill_row(c + i * m_, ki);
      std::fill(ki + m_, ki + ld_, KS(0));
    }
  }
#ifdef OTDF_SIMD_KERNELS
  static constexpr bool kOnePassFloat = std::is_same_v<KS, float> && std::is_same_v<S, double>;
#else
  static constexpr bool kOnePassFloat = false;
#endif
  // One row through Eigen's packet exp: whole lines in place (KS = S) or through an aligned
  // buffer, then narrowed (Eigen evaluates exp().cast<float>() of doubles with scalar std::exp,
  // no packet cast: 10% of a float-kernel solve); the last partial line zero-padded.
  void fill_row(const S* ci, KS* ki) const {
    using A = Eigen::Array<S, Eigen::Dynamic, 1>;
    constexpr Index step = 1024;  // a multiple of kLine
    alignas(64) S buf[step];
    Index j = 0;
    if constexpr (std::is_same_v<KS, S>) {
      j = m_ - m_ % kLine;
      Eigen::Map<A>(ki, j) = (Eigen::Map<const A>(ci, j) * (-inv_eps_)).exp();
    }
    for (; j < m_; j += step) {
      const Index len = std::min(step, m_ - j), whole = len - len % kLine;
      Eigen::Map<A>(buf, whole) = (Eigen::Map<const A>(ci + j, whole) * (-inv_eps_)).exp();
      if (whole < len) {
        std::copy(ci + j + whole, ci + j + len, buf + whole);
        std::fill(buf + len, buf + whole + kLine, S(0));
        Eigen::Map<A>(buf + whole, kLine) = (Eigen::Map<A>(buf + whole, kLine) * (-inv_eps_)).exp();
      }
      for (Index q = 0; q < len; ++q) ki[j + q] = static_cast<KS>(buf[q]);
    }
  }

  CostBlocks<G> costs_;
  S inv_eps_;
  Index m_, ld_;
  Buffer own_;
  Buffer& kernel_;
  bool stored_ = false;
};

// True when every K_ij = exp(−C̃_ij/ε) is a normal number with room to spare (so u, v and
// the products u_i K_ij v_j stay representable) and no entry overflows.
template <class S>
bool kernel_is_safe(double max_cost, double min_cost, double epsilon) {
  const double lo = std::log(static_cast<double>(std::numeric_limits<S>::min())) -
                    std::log(static_cast<double>(std::numeric_limits<S>::epsilon()));
  const double hi = 0.5 * std::log(static_cast<double>(std::numeric_limits<S>::max()));
  return -max_cost / epsilon >= lo && -min_cost / epsilon <= hi;
}

// State of one path. step() runs one Sinkhorn iteration from the current g: it computes f,
// the marginals of the plan (f, g) and the next g.
template <class G>
struct SweepBase {
  using S = typename G::scalar_type;
  using Vec = Vector<S>;
  SweepBase(const LinearProblem<G>& p, int t)
      : prob(p), geom(p.geometry()), n(geom.n()), m(geom.m()), nb(block_count(n)), threads(t),
        eps(geom.epsilon()), tau_a(static_cast<S>(p.tau_a())), tau_b(static_cast<S>(p.tau_b())),
        rowmarg(n), colmarg(m) {}
  const LinearProblem<G>& prob;
  const G& geom;
  Index n, m, nb;
  int threads;
  S eps, tau_a, tau_b;
  Vec rowmarg, colmarg;  // marginals of the plan after the last step
};

// Portable mode (OTDF_PORTABLE): dot products with eight fixed partial sums per row instead of
// an `omp simd` reduction, whose lane count (and so summation order) is the host's vector
// width. The lanes are independent, so any vector width computes the same sums.
template <int R, class KS, class S>
void dots_fixed_lanes(const KS* const (&k)[R], const S* v, Index m, S (&out)[R]) {
  constexpr Index L = 8;
  S p[R][L] = {};
  Index j = 0;
  for (; j + L <= m; j += L)
    for (int r = 0; r < R; ++r)
      for (Index l = 0; l < L; ++l) p[r][l] += static_cast<S>(k[r][j + l]) * v[j + l];
  for (int r = 0; r < R; ++r) {
    S sum = 0;
    for (Index l = 0; l < L; ++l) sum += p[r][l];
    for (Index t = j; t < m; ++t) sum += static_cast<S>(k[r][t]) * v[t];
    out[r] = sum;
  }
}

// e with max / 2^e in [0.5, 1): the exact power-of-two scale of the float copies of u and v in
// the float-arithmetic sweep.
inline int pow2_exponent(double max) {
  int e = 0;
  std::frexp(max, &e);
  return e;
}

#ifdef OTDF_SIMD_KERNELS
// The avx512 / avx2-fma sweep (core/simd.hpp) for the double compute type, K stored in double
// or float (widened in registers). Two accumulators per row for the dot products: 8
// independent FMA chains cover FMA latency x 2 ports, where an `omp simd` reduction leaves
// one chain per row. Summation order: fixed by the packet width (so by the ISA path) and m.
template <int Bytes>
struct SimdSweep {
  using P = simd::Packet<double, Bytes>;
  using V = typename P::type;
  static constexpr Index W = P::size;

  // out[r] = Σ_j k[r][j] v[j] for 4 rows.
  template <class KS>
  static void dots4(const KS* const (&k)[4], const double* v, Index m, double (&out)[4]) {
    V s[4][2];
    for (auto& row : s) row[0] = row[1] = P::zero();
    Index j = 0;
    for (; j + 2 * W <= m; j += 2 * W) {
      const V v0 = P::load(v + j), v1 = P::load(v + j + W);
#pragma GCC unroll 4
      for (int r = 0; r < 4; ++r) {
        s[r][0] = P::fmadd(P::load(k[r] + j), v0, s[r][0]);
        s[r][1] = P::fmadd(P::load(k[r] + j + W), v1, s[r][1]);
      }
    }
    for (int r = 0; r < 4; ++r) {
      double t = P::sum(P::add(s[r][0], s[r][1]));
      for (Index q = j; q < m; ++q) t = std::fma(static_cast<double>(k[r][q]), v[q], t);  // fixed: no contraction choice
      out[r] = t;
    }
  }
  // acc[j] = fma(u3, k3[j], fma(u2, k2[j], fma(u1, k1[j], fma(u0, k0[j], acc[j])))).
  // First: acc starts at +0 and is not read (the same bits as a zeroed acc, one pass less).
  template <bool First = false, class KS>
  static void axpy4(const KS* const (&k)[4], const double (&u)[4], double* acc, Index m) {
    const V u0 = P::set1(u[0]), u1 = P::set1(u[1]), u2 = P::set1(u[2]), u3 = P::set1(u[3]);
    const Index full = m - m % W;
    for (Index j = 0; j < full; j += W) {
      V a = First ? P::zero() : P::load(acc + j);
      a = P::fmadd(u0, P::load(k[0] + j), a);
      a = P::fmadd(u1, P::load(k[1] + j), a);
      a = P::fmadd(u2, P::load(k[2] + j), a);
      a = P::fmadd(u3, P::load(k[3] + j), a);
      P::store(acc + j, a);
    }
    tail(k, u, acc, full, m, First);
  }

  // Float kernel in float arithmetic (SinkhornOptions::kernel_precision = single, when
  // kernel_is_safe<float> holds): no widening of every K entry, which is what held the
  // widened sweep at 0.75x the double time. The products are float; the sums are float over
  // at most `chunk` columns per row and double beyond; u and v enter as float copies scaled by
  // a power of two (exact) so that max |u|, |v| lies in [0.5, 1) whatever their range.
  // Accuracy: each K entry already carries float rounding (~6e-8); the float partial sums add
  // the same order per chunk, and K ≥ FLT_MIN / FLT_EPSILON (the safety condition) keeps
  // subnormal products negligible against every row and column sum (docs/ot.md).
  using PF = simd::Packet<float, Bytes>;
  using VF = typename PF::type;
  static constexpr Index WF = PF::size;
  static constexpr Index chunk = 256;  // floats summed in float per row before the double flush

  // out[r] = vscale · Σ_j k[r][j] vf[j] (float products and chunk sums), the columns past the
  // last full 2·WF step in double against v.
  static void dots4_single(const float* const (&k)[4], const float* vf, const double* v, double vscale, Index m,
                           double (&out)[4]) {
    V d[4];
    for (auto& x : d) x = P::zero();
    const Index full = m - m % (2 * WF);
    Index j = 0;
    while (j < full) {
      const Index end = std::min(j + chunk, full);
      VF s[4][2];
      for (auto& row : s) row[0] = row[1] = PF::zero();
      for (; j < end; j += 2 * WF) {
        const VF v0 = PF::load(vf + j), v1 = PF::load(vf + j + WF);
#pragma GCC unroll 4
        for (int r = 0; r < 4; ++r) {
          s[r][0] = PF::fmadd(PF::load(k[r] + j), v0, s[r][0]);
          s[r][1] = PF::fmadd(PF::load(k[r] + j + WF), v1, s[r][1]);
        }
      }
      for (int r = 0; r < 4; ++r) {
        const VF t = PF::add(s[r][0], s[r][1]);
        d[r] = P::add(d[r], P::add(P::widen_lo(t), P::widen_hi(t)));
      }
    }
    for (int r = 0; r < 4; ++r) {
      double t = P::sum(d[r]) * vscale;
      for (Index q = full; q < m; ++q) t = std::fma(static_cast<double>(k[r][q]), v[q], t);
      out[r] = t;
    }
  }
  // acc[j] += Σ_r u[r] k[r][j]: the R-row sum in float (u scaled by one power of two for the
  // group), widened and added to the double acc; the columns past the last full WF in double.
  // The sweep uses R = 8 (single_rows): one read-modify-write of the double acc per 8 rows
  // rather than 4 cut the float sweep by ≈ 6 % (docs/performance.md, eighth round).
  template <bool First = false, int R>
  static void axpy_single(const float* const (&k)[R], const double (&u)[R], double* acc, Index m) {
    const int e = pow2_exponent(*std::max_element(u, u + R));
    const double down = std::ldexp(1.0, -e);
    const V up = P::set1(std::ldexp(1.0, e));
    VF uf[R];
    for (int r = 0; r < R; ++r) uf[r] = PF::set1(static_cast<float>(u[r] * down));
    const Index full = m - m % WF;
    for (Index j = 0; j < full; j += WF) {
      VF a = PF::fmadd(uf[0], PF::load(k[0] + j), PF::zero());
#pragma GCC unroll 8
      for (int r = 1; r < R; ++r) a = PF::fmadd(uf[r], PF::load(k[r] + j), a);
      const V lo = First ? P::zero() : P::load(acc + j), hi = First ? P::zero() : P::load(acc + j + W);
      P::store(acc + j, P::fmadd(P::widen_lo(a), up, lo));
      P::store(acc + j + W, P::fmadd(P::widen_hi(a), up, hi));
    }
    tail(k, u, acc, full, m, First);
  }
  static constexpr int single_rows = 8;  // rows per column update of the float-arithmetic sweep

  // The sweep's two steps for 4 rows of K stored as KS, in float arithmetic when `single`
  // (float K only; vf = v / vscale, KernelSweep::scale_v), else in double.
  template <class KS>
  static void row_dots(const KS* const (&k)[4], const float* vf, const double* v, double vscale, Index m, bool single,
                       double (&out)[4]) {
    if constexpr (std::is_same_v<KS, float>) {
      if (single) return dots4_single(k, vf, v, vscale, m, out);
    }
    dots4(k, v, m, out);
  }
  // first: the block's first group (its column update stores instead of adding). R rows: 4,
  // or single_rows in float arithmetic.
  template <class KS, int R>
  static void column_update(const KS* const (&k)[R], const double (&u)[R], double* acc, Index m, bool single,
                            bool first) {
    if constexpr (std::is_same_v<KS, float>) {
      if (single) return first ? axpy_single<true>(k, u, acc, m) : axpy_single<false>(k, u, acc, m);
    }
    static_assert(R % 4 == 0);
    for (int q = 0; q < R; q += 4) {  // 4 rows at a time: the same FMA chain per column as R at once
      const KS* const four[4] = {k[q], k[q + 1], k[q + 2], k[q + 3]};
      const double u4[4] = {u[q], u[q + 1], u[q + 2], u[q + 3]};
      first && q == 0 ? axpy4<true>(four, u4, acc, m) : axpy4<false>(four, u4, acc, m);
    }
  }

 private:
  template <class KS, int R>
  static void tail(const KS* const (&k)[R], const double (&u)[R], double* acc, Index from, Index m, bool first) {
    for (Index j = from; j < m; ++j) {
      if (first) acc[j] = 0;
      for (int r = 0; r < R; ++r) acc[j] = std::fma(u[r], static_cast<double>(k[r][j]), acc[j]);
    }
  }
};

#endif  // OTDF_SIMD_KERNELS

template <class G, class KS>
struct KernelSweep : SweepBase<G> {
  using typename SweepBase<G>::S;
  using typename SweepBase<G>::Vec;
  using SweepBase<G>::n, SweepBase<G>::m, SweepBase<G>::nb, SweepBase<G>::threads, SweepBase<G>::prob;
  using SweepBase<G>::tau_a, SweepBase<G>::tau_b, SweepBase<G>::eps, SweepBase<G>::rowmarg, SweepBase<G>::colmarg;

  KernelSweep(const LinearProblem<G>& p, int t, std::size_t budget, SinkhornWorkspace::Buffer<KS>* reuse)
      : SweepBase<G>(p, t), kernel(p.geometry(), budget, t, reuse), u(Vec::Ones(n)), v(m), v_next(m), s(n), parts(nb, m),
        scratch(t),
        single_arithmetic(simd_sweep && std::is_same_v<KS, float> &&
                          kernel_is_safe<float>(p.geometry().max_scaled_cost(), p.geometry().min_scaled_cost(),
                                                p.geometry().epsilon())),
        vf(single_arithmetic ? static_cast<std::size_t>(m) : 0) {}

  KernelBlocks<G, KS> kernel;
  Vec u, v, v_next, s;
  RowMatrix<S> parts;
  struct Buffers {  // per-thread scratch
    RowMatrix<S> c;                         // recomputed (not stored) cost blocks
    typename KernelBlocks<G, KS>::Buffer k;  // ... and their kernel
    // K log K of 4 rows (row_costs in float). Line-aligned like K: Eigen evaluates the entries
    // before the first aligned packet with scalar std::log, so an unaligned buffer would make
    // the bits depend on where the allocator put it.
    SinkhornWorkspace::Buffer<float> klogk;
  };
  mutable ThreadScratch<Buffers> scratch;
  bool healthy = true;
  // The float kernel's sweep in float arithmetic (SimdSweep::dots4_single): ISA builds, and
  // only where float holds every K entry with room to spare; else K is widened entry by entry.
  bool single_arithmetic;
  std::vector<float> vf;  // v / v_scale in float (scale_v)
  double v_scale = 1;

  // One pass over K: optionally u_i = (a_i / (K v)_i)^tau_a, then parts(b) = Σ_{i∈b} u_i K_i.
  // Rows go in groups of 4 (one load of v for 4 dot products, one read-modify-write of the
  // block's column accumulator per 4 rows), which matters because the sweep is memory bound.
  // Plain loops with `omp simd` reductions: the summation order is fixed by the code and the
  // block structure, not by the thread count, and mixed storage (float K, double v) vectorises.
  void sweep(bool update_rows) {
    if (single_arithmetic && update_rows) scale_v();
    for_each_block(n, threads, [&](Index b, Index r0, Index rows) {
      auto& buf = scratch.local();
      const KS* kb = kernel.get(r0, rows, buf.c, buf.k);
      const Index ld = kernel.row_stride();
      S* acc = parts.row(b).data();
      if (!simd_sweep || rows < 4) std::fill(acc, acc + m, S(0));  // the ISA path's first group stores
      Index i = 0;
      if constexpr (simd_sweep && std::is_same_v<KS, float>) {
        if (single_arithmetic)
          for (; i + kSingleRows <= rows; i += kSingleRows)
            rows_simd<kSingleRows>(kb + i * ld, ld, r0 + i, acc, update_rows, i == 0);
      }
      for (; i + 4 <= rows; i += 4) rows4(kb + i * ld, ld, r0 + i, acc, update_rows, i == 0);
      for (; i < rows; ++i) row1(kb + i * ld, r0 + i, acc, update_rows);
    });
  }
  // vf = v / 2^e in float with max v / 2^e in [0.5, 1) (the float-arithmetic sweep's copy).
  void scale_v() { v_scale = scale_to_float(v, vf.data()); }
  // out = x / 2^e in float with max x / 2^e in [0.5, 1); returns 2^e.
  static double scale_to_float(const Vec& x, float* out) {
    const int e = pow2_exponent(x.maxCoeff());
    const double down = std::ldexp(1.0, -e);
    for (Index j = 0; j < x.size(); ++j) out[j] = static_cast<float>(x[j] * down);
    return std::ldexp(1.0, e);
  }
  S scaling(Index i, S kv) const {
    const S ui = prob.a()[i] / kv;
    return tau_a == S(1) ? ui : std::pow(ui, tau_a);
  }
  // The ISA path of the sweep (simd::kernel_isa): the double compute type in avx512 / avx2-fma
  // builds; the plain loops below otherwise.
  static constexpr bool simd_sweep = std::is_same_v<S, double> && simd::packet_bytes > 0;
#ifdef OTDF_SIMD_KERNELS
  static constexpr int kSingleRows = SimdSweep<simd::packet_bytes>::single_rows;
#else
  static constexpr int kSingleRows = 4;
#endif

  // Rows i0 .. i0 + 3, from k0 on, ld apart.
  void rows4(const KS* k0, Index ld, Index i0, S* acc, bool update_rows, [[maybe_unused]] bool first) {
    if constexpr (simd_sweep) {
      rows_simd<4>(k0, ld, i0, acc, update_rows, first);
      return;
    }
    const KS *k1 = k0 + ld, *k2 = k1 + ld, *k3 = k2 + ld;
    if (update_rows) {
      const S* vp = v.data();
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
      const KS* const rows[4] = {k0, k1, k2, k3};
      S d[4];
      dots_fixed_lanes<4>(rows, vp, m, d);
      s[i0] = d[0], s[i0 + 1] = d[1], s[i0 + 2] = d[2], s[i0 + 3] = d[3];
#else
      S s0 = 0, s1 = 0, s2 = 0, s3 = 0;
#pragma omp simd reduction(+ : s0, s1, s2, s3)
      for (Index j = 0; j < m; ++j) {
        const S vj = vp[j];
        s0 += static_cast<S>(k0[j]) * vj;
        s1 += static_cast<S>(k1[j]) * vj;
        s2 += static_cast<S>(k2[j]) * vj;
        s3 += static_cast<S>(k3[j]) * vj;
      }
      s[i0] = s0, s[i0 + 1] = s1, s[i0 + 2] = s2, s[i0 + 3] = s3;
#endif
      for (Index q = 0; q < 4; ++q) u[i0 + q] = scaling(i0 + q, s[i0 + q]);
    }
    const S u0 = u[i0], u1 = u[i0 + 1], u2 = u[i0 + 2], u3 = u[i0 + 3];
#pragma omp simd
    for (Index j = 0; j < m; ++j)
      acc[j] += u0 * static_cast<S>(k0[j]) + u1 * static_cast<S>(k1[j]) + u2 * static_cast<S>(k2[j]) +
                u3 * static_cast<S>(k3[j]);
  }
  // R rows (a multiple of 4) from k0 on, ld apart: dot products 4 rows at a time, then one
  // column update of all R.
  template <int R>
  void rows_simd([[maybe_unused]] const KS* k0, [[maybe_unused]] Index ld, [[maybe_unused]] Index i0,
                 [[maybe_unused]] S* acc, [[maybe_unused]] bool update_rows, [[maybe_unused]] bool first) {
#ifdef OTDF_SIMD_KERNELS
    if constexpr (simd_sweep) {
      using K = SimdSweep<simd::packet_bytes>;
      const KS* rows[R];
      for (int r = 0; r < R; ++r) rows[r] = k0 + r * ld;
      if (update_rows) {
        for (int q0 = 0; q0 < R; q0 += 4) {
          const KS* const four[4] = {rows[q0], rows[q0 + 1], rows[q0 + 2], rows[q0 + 3]};
          double d[4];
          K::row_dots(four, vf.data(), v.data(), v_scale, m, single_arithmetic, d);
          for (Index q = 0; q < 4; ++q) {
            s[i0 + q0 + q] = d[q];
            u[i0 + q0 + q] = scaling(i0 + q0 + q, d[q]);
          }
        }
      }
      double ur[R];
      for (int r = 0; r < R; ++r) ur[r] = u[i0 + r];
      K::column_update(rows, ur, acc, m, single_arithmetic, first);
    }
#endif
  }
  void row1(const KS* k, Index i, S* acc, bool update_rows) {
    if (update_rows) {
      const S* vp = v.data();
#if defined(OTDF_PORTABLE) && OTDF_PORTABLE
      const KS* const rows[1] = {k};
      S d[1];
      dots_fixed_lanes<1>(rows, vp, m, d);
      const S si = d[0];
#else
      S si = 0;
#pragma omp simd reduction(+ : si)
      for (Index j = 0; j < m; ++j) si += static_cast<S>(k[j]) * vp[j];
#endif
      s[i] = si;
      u[i] = scaling(i, si);
    }
    const S ui = u[i];
#pragma omp simd
    for (Index j = 0; j < m; ++j) acc[j] += ui * static_cast<S>(k[j]);
  }
  // v = (b / Σ_b parts(b))^tau_b; also the column marginal v_cur ⊙ (Kᵀu).
  void next_v(bool marginals) {
    const auto& bw = prob.b();
    for_each_column_chunk(m, threads, [&](Index c0, Index cols) {
      // Σ_b parts(b, j) in block order, row by row (contiguous, vectorised across j)
      S sums[kColumnChunk];
      std::fill_n(sums, cols, S(0));
      for (Index b = 0; b < nb; ++b) {
        const S* row = parts.row(b).data() + c0;
        for (Index j = 0; j < cols; ++j) sums[j] += row[j];
      }
      for (Index j = c0; j < c0 + cols; ++j) {
        const S sum = sums[j - c0];
        if (marginals) colmarg[j] = v[j] * sum;
        const S vj = bw[j] / sum;
        v_next[j] = tau_b == S(1) ? vj : std::pow(vj, tau_b);
      }
    });
  }
  void init() {
    sweep(false);
    next_v(false);
    v.swap(v_next);
    healthy = v.allFinite() && v.minCoeff() > S(0);
  }
  void step() {
    sweep(true);
    next_v(true);
    rowmarg = u.cwiseProduct(s);
    healthy = healthy && u.allFinite() && v_next.allFinite() && s.minCoeff() > S(0) && v_next.minCoeff() > S(0);
  }
  void advance() { v.swap(v_next); }
  // Σ_j P_ij·C_ij per row for the current (u, v), from the stored K: P_ij = u_i K_ij v_j,
  // C_ij = −ε log(K_ij) / inv_scale (an entry that underflowed to 0 carries no mass).
  [[nodiscard]] Vec row_costs(S inv_scale) const {
    Vec r(n);
    const S to_cost = -eps / inv_scale;
    const bool single = single_row_costs();
    std::vector<float> vs(single ? static_cast<std::size_t>(m) : 0);
    const double vs_scale = single ? scale_to_float(v, vs.data()) : 1.0;
    for_each_block(n, threads, [&](Index, Index r0, Index rows) {
      auto& [cbuf, kbuf, klogk] = scratch.local();
      const KS* kb = kernel.get(r0, rows, cbuf, kbuf);
      const Index ld = kernel.row_stride();
      Index i = 0;
      if (single) {
        klogk.resize(static_cast<std::size_t>(4 * ld));
        for (; i + 4 <= rows; i += 4) {
          double d[4];
          klogk_v4(kb + i * ld, ld, vs.data(), vs_scale, klogk.data(), d);
          for (Index q = 0; q < 4; ++q) r[r0 + i + q] = to_cost * u[r0 + i + q] * d[q];
        }
      }
      Eigen::Array<S, 1, Eigen::Dynamic> k(m);
      for (; i < rows; ++i) {
        k = Eigen::Map<const Eigen::Array<KS, 1, Eigen::Dynamic>>(kb + i * ld, m).template cast<S>();
        // max(k, tiny) keeps 0·log 0 = 0 without a (non-vectorising) select
        const S klogk_v = (k * k.max(std::numeric_limits<S>::min()).log() * v.transpose().array()).sum();
        r[r0 + i] = to_cost * u[r0 + i] * klogk_v;
      }
    });
    return r;
  }
  // The float-arithmetic sweep's form of the row costs: K log K in float (Eigen's float log:
  // twice the lanes of the double one, whose logs were 6 % of a float-kernel solve), summed
  // against v with the sweep's dot products. Only where every K ≤ 1 (C̃ ≥ 0), so that every
  // term K log K ≤ 0 and float rounding stays relative to the row's sum (no cancellation).
  [[nodiscard]] bool single_row_costs() const {
    return simd_sweep && std::is_same_v<KS, float> && single_arithmetic &&
           this->geom.min_scaled_cost() >= 0;
  }
  // d[q] = Σ_j K_qj log(K_qj) v_j for the 4 rows from k0 on (ld apart); buf holds 4 x ld floats.
  void klogk_v4([[maybe_unused]] const KS* k0, [[maybe_unused]] Index ld, [[maybe_unused]] const float* vs,
                [[maybe_unused]] double vs_scale, [[maybe_unused]] float* buf, [[maybe_unused]] double (&d)[4]) const {
#ifdef OTDF_SIMD_KERNELS
    if constexpr (simd_sweep && std::is_same_v<KS, float>) {
      using A = Eigen::Array<float, Eigen::Dynamic, 1>;
      const float* rows[4];
      for (int r = 0; r < 4; ++r) {
        const Eigen::Map<const A> k(k0 + r * ld, m);
        Eigen::Map<A>(buf + r * ld, m) = k * k.max(std::numeric_limits<float>::min()).log();
        rows[r] = buf + r * ld;
      }
      SimdSweep<simd::packet_bytes>::dots4_single(rows, vs, v.data(), vs_scale, m, d);
    }
#endif
  }
  [[nodiscard]] Vec f() const { return eps * u.array().log().matrix(); }
  [[nodiscard]] Vec g() const { return eps * v.array().log().matrix(); }
};

template <class G>
struct LogSweep : SweepBase<G> {
  using typename SweepBase<G>::S;
  using typename SweepBase<G>::Vec;
  using SweepBase<G>::n, SweepBase<G>::m, SweepBase<G>::nb, SweepBase<G>::threads, SweepBase<G>::prob;
  using SweepBase<G>::tau_a, SweepBase<G>::tau_b, SweepBase<G>::eps, SweepBase<G>::rowmarg, SweepBase<G>::colmarg;

  LogSweep(const LinearProblem<G>& p, int t)
      : SweepBase<G>(p, t), costs(p.geometry()), fv(Vec::Zero(n)), gv(m), g_next(m), lse(n),
        log_a(p.a().array().log()), log_b(p.b().array().log()), pmax(nb, m), psum(nb, m),
        scratch(t) {}

  CostBlocks<G> costs;
  Vec fv, gv, g_next, lse;
  Vec log_a, log_b;
  RowMatrix<S> pmax, psum;  // per-block column max and shifted sums of (f_i − C̃_ij)/ε
  ThreadScratch<RowMatrix<S>> scratch;  // recomputed cost blocks (online geometry)

  void sweep(bool update_rows) {
    const S inv_eps = S(1) / eps;
    for_each_block(n, threads, [&](Index b, Index r0, Index rows) {
      const S* cb = costs.get(r0, rows, scratch.local());
      auto mx = pmax.row(b);
      auto sm = psum.row(b);
      mx.setConstant(-std::numeric_limits<S>::infinity());
      Eigen::Array<S, 1, Eigen::Dynamic> t(m);
      for (Index i = 0; i < rows; ++i) {
        const Eigen::Map<const RowVector<S>> c(cb + i * m, m);
        if (update_rows) {
          t = (gv.transpose().array() - c.array()) * inv_eps;
          const S tmax = t.maxCoeff();
          const S l = tmax + std::log((t - tmax).exp().sum());
          lse[r0 + i] = l;
          fv[r0 + i] = tau_a * (eps * log_a[r0 + i] - eps * l);
        }
        mx = mx.cwiseMax(((fv[r0 + i] - c.array()) * inv_eps).matrix());
      }
      sm.setZero();
      for (Index i = 0; i < rows; ++i) {
        const Eigen::Map<const RowVector<S>> c(cb + i * m, m);
        sm.array() += ((fv[r0 + i] - c.array()) * inv_eps - mx.array()).exp();
      }
    });
  }
  // L_j = LSE_i((f_i − C̃_ij)/ε) merged over blocks in order; g = tau_b (ε log b − ε L).
  void next_g(bool marginals) {
    const S inv_eps = S(1) / eps;
    for_each_column_chunk(m, threads, [&](Index c0, Index cols) {
      for (Index j = c0; j < c0 + cols; ++j) {
        S big = -std::numeric_limits<S>::infinity();
        for (Index b = 0; b < nb; ++b) big = std::max(big, pmax(b, j));
        S sum = 0;
        for (Index b = 0; b < nb; ++b) sum += psum(b, j) * std::exp(pmax(b, j) - big);
        const S l = big + std::log(sum);
        if (marginals) colmarg[j] = std::exp(l + gv[j] * inv_eps);
        g_next[j] = tau_b * (eps * log_b[j] - eps * l);
      }
    });
  }
  void init() {
    sweep(false);
    next_g(false);
    gv.swap(g_next);
  }
  void step() {
    sweep(true);
    next_g(true);
    rowmarg = (fv.array() / eps + lse.array()).exp().matrix();
  }
  void advance() { gv.swap(g_next); }
  [[nodiscard]] Vec f() const { return fv; }
  [[nodiscard]] Vec g() const { return gv; }
};

template <class S>
double l1_gap(const Vector<S>& marg, const Vector<S>& w, const Vector<S>& pot, double tau, double eps) {
  double e = 0;
  const double rho = tau < 1.0 ? eps * tau / (1.0 - tau) : 0.0;
  for (Index i = 0; i < marg.size(); ++i) {
    const double target = tau < 1.0 ? double(w[i]) * std::exp(-double(pot[i]) / rho) : double(w[i]);
    e += std::abs(double(marg[i]) - target);
  }
  return e;
}

// ott's fixed-point loop around one path. Returns false when the kernel path became unhealthy.
template <class G, class Sweep>
bool run_sinkhorn(const LinearProblem<G>& prob, const SinkhornOptions& opt, Sweep& sw, SinkhornOutput<G>& out,
                  bool stop_when_unhealthy) {
  const double eps = static_cast<double>(sw.eps);
  sw.init();
  int it = 0;
  double block_err = 0;
  while (it < opt.max_iterations) {
    for (int k = 0; k < opt.inner_iterations; ++k, ++it) {
      if (it > 0) sw.advance();
      sw.step();
      if constexpr (requires { sw.healthy; }) {
        if (stop_when_unhealthy && !sw.healthy) return false;
      }
      if (k == opt.inner_iterations - 1 || it == opt.max_iterations - 1) {
        double err;
        if (prob.is_balanced()) {
          err = l1_gap(sw.colmarg, prob.b(), sw.colmarg, 1.0, eps);
        } else {
          const auto f = sw.f();
          const auto g = sw.g();
          err = l1_gap(sw.rowmarg, prob.a(), f, prob.tau_a(), eps) + l1_gap(sw.colmarg, prob.b(), g, prob.tau_b(), eps);
        }
        out.errors.push_back(err);
        out.error_iterations.push_back(it);
        block_err = err;
      }
    }
    if (!std::isfinite(block_err) || block_err < opt.threshold) break;
  }
  out.iterations = it;
  out.error = out.errors.empty() ? std::numeric_limits<double>::infinity() : out.errors.back();
  out.threshold = opt.threshold;
  out.f = sw.f();
  out.g = sw.g();
  return true;
}

}  // namespace detail

namespace detail {

// Errors name the option ("max_iterations must be >= 1, got 0").
inline void validate_sinkhorn_options(const SinkhornOptions& opt) {
  detail::require(opt.max_iterations >= 1,
                  "Sinkhorn: max_iterations must be >= 1, got " + std::to_string(opt.max_iterations));
  detail::require(opt.inner_iterations >= 1,
                  "Sinkhorn: inner_iterations must be >= 1, got " + std::to_string(opt.inner_iterations));
  detail::require(!std::isnan(opt.threshold), "Sinkhorn: threshold is NaN");
  detail::require(!opt.threads || *opt.threads >= 0,
                  "Sinkhorn: threads must be >= 0, got " + std::to_string(opt.threads.value_or(0)));
}

}  // namespace detail

// Solve `prob` with Sinkhorn. The output references prob's geometry. `workspace` (optional)
// lends the kernel buffer so that repeated solves reuse its memory.
template <Geometry G>
SinkhornOutput<G> sinkhorn(const LinearProblem<G>& prob, const SinkhornOptions& opt = {},
                           SinkhornWorkspace* workspace = nullptr) {
  detail::validate_sinkhorn_options(opt);
  using S = typename G::scalar_type;
  const G& geom = prob.geometry();
  const int threads = resolve_threads(opt.threads.value_or(geom.threads()));
  // The sweeps' team (SinkhornOptions::min_entries_per_thread). Sinkhorn's results do not
  // depend on the thread count (fixed blocks, combined in block order); out.threads records
  // the request.
  const int team = threads_for_work(threads, static_cast<double>(geom.n()) * static_cast<double>(geom.m()),
                                    static_cast<double>(opt.min_entries_per_thread));
  ThreadScope scope(team);

  SinkhornOutput<G> out;
  out.geometry = &geom;
  out.threads = threads;
  out.epsilon = geom.epsilon();

  const bool kernel_safe = detail::kernel_is_safe<S>(geom.max_scaled_cost(), geom.min_scaled_cost(), geom.epsilon());
  // A forced kernel path where exp(-C̃/ε) leaves the range of S would give finite, wrong
  // scores (K entries lost to underflow), with nothing but converged = false to tell.
  if (opt.path == SinkhornPath::kernel && !kernel_safe)
    throw InvalidArgument("SinkhornOptions::path = kernel: exp(-C/epsilon) leaves the range of the compute type here "
                          "(max scaled cost / epsilon = " + shortest_text(static_cast<double>(geom.max_scaled_cost()) /
                                                                         static_cast<double>(geom.epsilon())) +
                          "); use SinkhornPath::automatic or SinkhornPath::log");
  const bool use_kernel = opt.path == SinkhornPath::kernel || (opt.path == SinkhornPath::automatic && kernel_safe);
  if (use_kernel) {
    const bool fallback = opt.path == SinkhornPath::automatic;
    bool ok;
    out.path = SinkhornPath::kernel;
    auto solve = [&](auto& sw) {
      const bool done = detail::run_sinkhorn(prob, opt, sw, out, fallback);
      if (done && opt.row_costs && sw.kernel.stored()) out.row_costs = sw.row_costs(geom.inv_scale());
      return done;
    };
    // A float K only where float holds every entry with the same margin as the compute type:
    // beyond it (max C̃/ε > ≈ 71, e.g. UOTDF's absolute ε = 0.01) entries would be subnormal
    // floats, silently losing their precision, so K stays in the compute type.
    out.float_kernel = opt.kernel_precision == KernelPrecision::single && !std::is_same_v<S, float> &&
                       detail::kernel_is_safe<float>(geom.max_scaled_cost(), geom.min_scaled_cost(), geom.epsilon());
    if (out.float_kernel) {
      detail::KernelSweep<G, float> sw(prob, team, opt.kernel_memory_budget_bytes,
                                       workspace ? &workspace->kernel<float>() : nullptr);
      ok = solve(sw);
    } else {
      detail::KernelSweep<G, S> sw(prob, team, opt.kernel_memory_budget_bytes,
                                   workspace ? &workspace->kernel<S>() : nullptr);
      ok = solve(sw);
    }
    if (ok) return out;
    out = SinkhornOutput<G>{};  // automatic: the kernel path lost precision, redo in log form
    out.geometry = &geom;
    out.threads = threads;
    out.epsilon = geom.epsilon();
  }
  detail::LogSweep<G> sw(prob, team);
  out.path = SinkhornPath::log;
  detail::run_sinkhorn(prob, opt, sw, out, false);
  return out;
}

// Sinkhorn as a LinearSolver (ot/solver.hpp): `Sinkhorn solver(options); solver.solve(problem)`.
// Balanced and unbalanced problems alike: the unbalancedness is the problem's tau_a / tau_b
// (ott-jax's convention), so there is no separate unbalanced solver type.
//
// The solver owns a SinkhornWorkspace: successive solves (the chunks of a score computation)
// reuse one kernel buffer. The buffer stays allocated until release() or the solver's end; a
// copy of a solver copies the options, not the buffer. Not thread-safe: one solver per
// concurrent solve.
class Sinkhorn {
 public:
  using options_type = SinkhornOptions;

  // Throws InvalidArgument naming the option (max_iterations, inner_iterations, threshold, threads).
  explicit Sinkhorn(SinkhornOptions options) : opt_(options) { detail::validate_sinkhorn_options(opt_); }
  Sinkhorn() = default;
  Sinkhorn(const Sinkhorn& other) : opt_(other.opt_) {}
  Sinkhorn& operator=(const Sinkhorn& other) {
    opt_ = other.opt_;
    return *this;
  }
  Sinkhorn(Sinkhorn&&) noexcept = default;
  Sinkhorn& operator=(Sinkhorn&&) noexcept = default;
  ~Sinkhorn() = default;

  template <Geometry G>
  SinkhornOutput<G> solve(const LinearProblem<G>& prob) {
    return sinkhorn(prob, opt_, &workspace_);
  }
  // With what the caller reads afterwards: row_transport_cost is then computed inside the
  // solve from the stored kernel (SinkhornOptions::row_costs), one read of K instead of a cost
  // recomputation and an exp per entry.
  template <Geometry G>
  SinkhornOutput<G> solve(const LinearProblem<G>& prob, const OutputNeeds& needs) {
    SinkhornOptions o = opt_;
    o.row_costs = o.row_costs || needs.row_transport_cost;
    return sinkhorn(prob, o, &workspace_);
  }
  // True when this solve is best run on an online geometry (no stored cost): the automatic
  // path takes the kernel path there, whose stored K replaces the cost matrix. The geometry
  // statistics decide it exactly as sinkhorn() will (kernel_is_safe in the compute type); the
  // log path reads C̃ every iteration and wants it stored.
  template <Geometry G>
  [[nodiscard]] bool prefers_online(const G& online) const {
    if (opt_.path == SinkhornPath::log) return false;
    if (opt_.path == SinkhornPath::kernel) return true;
    return detail::kernel_is_safe<typename G::scalar_type>(online.max_scaled_cost(), online.min_scaled_cost(),
                                                           online.epsilon());
  }

  [[nodiscard]] const SinkhornOptions& options() const { return opt_; }
  [[nodiscard]] SinkhornWorkspace& workspace() { return workspace_; }
  // Give the kernel buffer back.
  void release() { workspace_.release(); }

 private:
  SinkhornOptions opt_;
  SinkhornWorkspace workspace_;
};

static_assert(LinearSolver<Sinkhorn>);

}  // namespace otdf::ot
