#pragma once
// PointCloud geometry (ott-jax style): two point clouds X (n×d, "source") and Y (m×d,
// "target"), a ground cost, the cost scaling and the entropic regularisation ε.
//
//   C_ij  = cost(x_i, y_j)              unscaled cost
//   C̃_ij  = C_ij · inv_scale            scaled cost (what Sinkhorn uses)
//   ε     = value · mean(C̃)  (relative, the default with value 0.05 = ott 0.4.5's default)
//         = value            (absolute)
//
// Storage: dense mode keeps C̃ (n·m scalars); online mode keeps only the points and
// recomputes blocks of C̃ on demand (O((n+m)·d) memory plus per-thread block buffers).
// All statistics (max, mean) are reduced over fixed row blocks in block order, so they do
// not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/gemm.hpp"
#include "otdf/core/parse_number.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/ot/costs.hpp"
#include "otdf/ot/detail/blocks.hpp"

namespace otdf::ot {

// How C is scaled into C̃ = C · inv_scale (ott's PointCloud(scale_cost=...)).
struct CostScale {
  enum class Kind { none, max_cost, mean, median, constant };
  Kind kind = Kind::max_cost;
  double value = 1.0;  // only for Kind::constant: C̃ = C / value

  static CostScale none() { return {Kind::none, 1.0}; }
  static CostScale max_cost() { return {Kind::max_cost, 1.0}; }
  static CostScale mean() { return {Kind::mean, 1.0}; }
  static CostScale median() { return {Kind::median, 1.0}; }
  static CostScale constant(double scale) { return {Kind::constant, scale}; }
};

// "max_cost", "mean", "median", "none", or a positive number s (C~ = C / s); nullopt otherwise.
inline std::optional<CostScale> try_parse_scale(const std::string& s) {
  if (s == "max_cost") return CostScale::max_cost();
  if (s == "mean") return CostScale::mean();
  if (s == "median") return CostScale::median();
  if (s == "none") return CostScale::none();
  const std::optional<double> v = parse_whole_double(s);
  if (!v || !(*v > 0) || !std::isfinite(*v)) return std::nullopt;
  return CostScale::constant(*v);
}
// Same; throws InvalidArgument naming the parameter `scale`.
inline CostScale parse_scale(const std::string& s) {
  if (auto v = try_parse_scale(s)) return *v;
  throw InvalidArgument("scale must be max_cost, mean, median, none or a positive number, got '" + s + "'");
}
// The spelling parse_scale reads (constants via std::to_string, as score files record them).
inline std::string to_string(const CostScale& s) {
  switch (s.kind) {
    case CostScale::Kind::none: return "none";
    case CostScale::Kind::max_cost: return "max_cost";
    case CostScale::Kind::mean: return "mean";
    case CostScale::Kind::median: return "median";
    case CostScale::Kind::constant: return std::to_string(s.value);
  }
  return "?";
}

// ε: relative to the mean of the scaled cost (ott's default / relative_epsilon=True) or absolute.
struct Epsilon {
  double value = 0.05;
  bool is_relative = true;

  static Epsilon relative(double v) { return {v, true}; }
  static Epsilon absolute(double v) { return {v, false}; }
};

enum class Storage { automatic, dense, online };
enum class CostView { scaled, unscaled };

struct GeometryOptions {
  CostScale scale = CostScale::max_cost();
  Epsilon epsilon = Epsilon::relative(0.05);
  Storage storage = Storage::automatic;
  // automatic storage is dense when the n×m scaled cost fits in this many bytes
  std::size_t memory_budget_bytes = std::size_t(2) << 30;
  int threads = 0;  // 0 = all
  // Added to row numbers in error messages (e.g. the first row of a chunk).
  Index source_row_offset = 0;
  Index target_row_offset = 0;
};

template <class Cost = Cosine, class Scalar = double>
  requires CostFunction<Cost, Scalar> && std::floating_point<Scalar>
class PointCloud {
 public:
  using scalar_type = Scalar;
  using cost_type = Cost;
  using Matrix = RowMatrix<Scalar>;
  using ConstMap = ConstRowMap<Scalar>;
  using MutMap = RowMap<Scalar>;
  using Vec = Vector<Scalar>;

  // The geometry references x and y (no copy); they must outlive it.
  PointCloud(ConstMap x, ConstMap y, const GeometryOptions& options = {}, Cost cost = {})
      : x_(x), y_(y), cost_(std::move(cost)), opt_(options) {
    init();
  }
  PointCloud(const Matrix& x, const Matrix& y, const GeometryOptions& options = {}, Cost cost = {})
      : PointCloud(as_map(x), as_map(y), options, std::move(cost)) {}
  // Temporaries would dangle.
  PointCloud(Matrix&&, const Matrix&, const GeometryOptions& = {}, Cost = {}) = delete;
  PointCloud(const Matrix&, Matrix&&, const GeometryOptions& = {}, Cost = {}) = delete;
  PointCloud(Matrix&&, Matrix&&, const GeometryOptions& = {}, Cost = {}) = delete;

  [[nodiscard]] Index n() const { return x_.rows(); }
  [[nodiscard]] Index m() const { return y_.rows(); }
  [[nodiscard]] Index dim() const { return x_.cols(); }
  [[nodiscard]] const ConstMap& x() const { return x_; }
  [[nodiscard]] const ConstMap& y() const { return y_; }
  [[nodiscard]] const Cost& cost() const { return cost_; }
  [[nodiscard]] const GeometryOptions& options() const { return opt_; }
  [[nodiscard]] int threads() const { return opt_.threads; }

  [[nodiscard]] Scalar epsilon() const { return epsilon_; }
  [[nodiscard]] Scalar inv_scale() const { return inv_scale_; }
  [[nodiscard]] bool online() const { return online_; }
  // Statistics of the scaled cost C̃.
  [[nodiscard]] Scalar max_scaled_cost() const { return cmax_; }
  [[nodiscard]] Scalar min_scaled_cost() const { return cmin_; }
  [[nodiscard]] Scalar mean_scaled_cost() const { return cmean_; }

  // The stored scaled cost C̃ (dense mode), nullptr in online mode.
  [[nodiscard]] const Matrix* stored_cost() const { return online_ ? nullptr : &stored_; }

  // Rows r0 .. r0 + out.rows() − 1 of C̃ (or C) into out (out.cols() == m()). Thread-safe.
  void cost_rows(Index r0, MutMap out, CostView view = CostView::scaled) const {
    if (!online_) {
      out = stored_.middleRows(r0, out.rows());
      if (view == CostView::unscaled) out /= inv_scale_;
      return;
    }
    unscaled_rows(r0, out);
    if (view == CostView::scaled) out *= inv_scale_;
  }

 private:
  struct Stats {
    Scalar max = -std::numeric_limits<Scalar>::infinity();
    Scalar min = std::numeric_limits<Scalar>::infinity();
    double sum = 0.0;
    // The first non-finite entry (max and min skip a NaN): found through a row sum that is
    // not finite, so finite rows cost no extra pass.
    Index bad_row = -1, bad_col = -1;
    Scalar bad_value = 0;
    void add_rows(const MutMap& c, Index r0) {
      for (Index i = 0; i < c.rows(); ++i) {
        max = std::max(max, c.row(i).maxCoeff());
        min = std::min(min, c.row(i).minCoeff());
        const double row_sum = static_cast<double>(c.row(i).template cast<double>().sum());
        sum += row_sum;
        if (!std::isfinite(row_sum) && bad_row < 0)
          for (Index j = 0; j < c.cols(); ++j)
            if (!std::isfinite(static_cast<double>(c(i, j)))) {
              bad_row = r0 + i, bad_col = j, bad_value = c(i, j);
              break;
            }
      }
    }
    void merge(const Stats& o) {
      max = std::max(max, o.max);
      min = std::min(min, o.min);
      sum += o.sum;
      if (bad_row < 0) bad_row = o.bad_row, bad_col = o.bad_col, bad_value = o.bad_value;  // blocks merge in row order
    }
  };

  // A NaN or infinite cost is the user's cost function's doing (or non-finite features that
  // passed it): named by its entry, before it turns every score into NaN.
  void require_finite(const Stats& st) const {
    if (st.bad_row < 0) return;
    throw DataError("PointCloud: cost(" + std::to_string(st.bad_row) + ", " + std::to_string(st.bad_col) + ") is " +
                    (std::isnan(static_cast<double>(st.bad_value)) ? "NaN" : "infinite") + " (source row " +
                    std::to_string(opt_.source_row_offset + st.bad_row) + ", target row " +
                    std::to_string(opt_.target_row_offset + st.bad_col) + "); every cost must be finite");
  }

  void unscaled_rows(Index r0, MutMap out) const {
    const ConstMap xb(x_.data() + r0 * x_.outerStride(), out.rows(), x_.cols(),
                      Eigen::OuterStride<>(x_.outerStride()));
    const Vec sxb = sx_.size() ? Vec(sx_.segment(r0, out.rows())) : Vec();
    if constexpr (InnerProductCost<Cost, Scalar>) {
      if (yt_.panels()) {
        // X_b Yᵀ on this thread (the blocks are the parallel unit) with the packed Yᵀ: every
        // product is the in-order FMA chain over the features.
        linalg::GemmContext<Scalar> ctx;  // A's partial panel only: a few KB
        linalg::gemm(ctx, linalg::operand<Scalar>(xb), yt_, out, false, 1);
        cost_.template finish<Scalar>(sxb, sy_, out);
        return;
      }
    }
    // the cost's own block form (builds without the packed kernels: Eigen's product, as the
    // portable mode's reproducibility needs) or its per-pair form
    cost_block<Scalar>(cost_, xb, sxb, y_, sy_, out);
  }

  void check_points(const ConstMap& p, const char* cloud, Index offset) const {
    for (Index i = 0; i < p.rows(); ++i)
      for (Index k = 0; k < p.cols(); ++k)
        if (!std::isfinite(p(i, k)))
          throw DataError(std::string(cloud) + " row " + std::to_string(i + offset) + ", column " +
                          std::to_string(k) + " is not finite");
  }

  // One pass over all blocks of C (unscaled, or scaled by `inv` when scaled == true). Dense
  // mode: `write` stores the unscaled block, `scale_stored` scales the stored matrix in place.
  enum class Pass { fill_unscaled, scale_stored, online_unscaled, online_scaled };
  Stats pass(Pass kind, Scalar inv) {
    const Index nb = detail::block_count(n());
    std::vector<Stats> parts(static_cast<std::size_t>(nb));
    detail::ThreadScratch<Matrix> scratch(opt_.threads);
    detail::for_each_block(n(), opt_.threads, [&](Index b, Index r0, Index rows) {
      const bool in_place = kind == Pass::fill_unscaled || kind == Pass::scale_stored;
      Matrix& buffer = scratch.local();
      if (!in_place) buffer.resize(rows, m());
      MutMap blk(in_place ? stored_.data() + r0 * m() : buffer.data(), rows, m(), Eigen::OuterStride<>(m()));
      if (kind == Pass::fill_unscaled || kind == Pass::online_unscaled || kind == Pass::online_scaled)
        unscaled_rows(r0, blk);
      if (kind == Pass::scale_stored || kind == Pass::online_scaled) blk *= inv;
      parts[static_cast<std::size_t>(b)].add_rows(blk, r0);
    });
    Stats total;
    for (const auto& p : parts) total.merge(p);
    require_finite(total);
    return total;
  }

  static Stats scaled(const Stats& raw, Scalar inv) {
    Stats s;
    s.max = raw.max * inv;
    s.min = raw.min * inv;
    s.sum = raw.sum * static_cast<double>(inv);
    return s;
  }
  Scalar median_of_stored() const {
    std::vector<Scalar> v(stored_.data(), stored_.data() + stored_.size());
    const std::size_t k = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    const Scalar hi = v[k];
    if (v.size() % 2 == 1) return hi;
    const Scalar lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k));
    return (lo + hi) / Scalar(2);
  }

  void init() {
    detail::require(x_.rows() > 0, "PointCloud: source cloud is empty");
    detail::require(y_.rows() > 0, "PointCloud: target cloud is empty");
    detail::require(x_.cols() == y_.cols(), "PointCloud: source has " + std::to_string(x_.cols()) +
                                                " columns but target has " + std::to_string(y_.cols()));
    detail::require(opt_.epsilon.value > 0 && std::isfinite(opt_.epsilon.value),
                    "PointCloud: epsilon must be finite and > 0, got " + std::to_string(opt_.epsilon.value));
    const auto kind = opt_.scale.kind;
    if (kind == CostScale::Kind::constant)
      detail::require(opt_.scale.value > 0 && std::isfinite(opt_.scale.value),
                      "PointCloud: constant scale_cost must be finite and > 0");
    check_points(x_, "source", opt_.source_row_offset);
    check_points(y_, "target", opt_.target_row_offset);
    sx_ = cost_row_stats<Scalar>(cost_, x_, "source", opt_.source_row_offset);
    sy_ = cost_row_stats<Scalar>(cost_, y_, "target", opt_.target_row_offset);
    if constexpr (InnerProductCost<Cost, Scalar>) yt_.pack(linalg::operand<Scalar>(y_).transposed());

    const double bytes = static_cast<double>(n()) * static_cast<double>(m()) * sizeof(Scalar);
    online_ = opt_.storage == Storage::online ||
              (opt_.storage == Storage::automatic && bytes > static_cast<double>(opt_.memory_budget_bytes));
    if (online_ && kind == CostScale::Kind::median)
      throw InvalidArgument("PointCloud: scale_cost=median needs dense storage (exact selection over all "
                            "n*m costs); use Storage::dense or another scaling");
    if (!online_) stored_.resize(n(), m());

    // Unscaled statistics, when the scaling needs them.
    Stats raw;
    double inv = 1.0;
    if (kind == CostScale::Kind::constant) inv = 1.0 / opt_.scale.value;
    if (kind == CostScale::Kind::max_cost || kind == CostScale::Kind::mean || kind == CostScale::Kind::median) {
      raw = pass(online_ ? Pass::online_unscaled : Pass::fill_unscaled, Scalar(1));
      double s = 0.0;
      if (kind == CostScale::Kind::max_cost) s = raw.max;
      if (kind == CostScale::Kind::mean) s = raw.sum / (static_cast<double>(n()) * static_cast<double>(m()));
      if (kind == CostScale::Kind::median) s = median_of_stored();
      if (!(s > 0) || !std::isfinite(s))
        throw DataError("PointCloud: cannot scale the cost by its " +
                        std::string(kind == CostScale::Kind::max_cost ? "maximum"
                                    : kind == CostScale::Kind::mean   ? "mean"
                                                                      : "median") +
                        " (" + std::to_string(s) + "); it must be finite and > 0");
      inv = 1.0 / s;
    } else if (!online_) {
      pass(Pass::fill_unscaled, Scalar(1));
    }
    inv_scale_ = static_cast<Scalar>(inv);

    // With the raw statistics at hand, the scaled ones are derived rather than recomputed:
    // online mode saves a second pass over all n·m costs, and both storage modes give the
    // same ε bit for bit (max and min commute with a positive scaling exactly; the mean
    // differs from the mean of the scaled entries only by summation round-off).
    const bool have_raw = kind == CostScale::Kind::max_cost || kind == CostScale::Kind::mean ||
                          kind == CostScale::Kind::median;
    Stats st;
    if (!online_)
      st = pass(Pass::scale_stored, inv_scale_);  // scales the stored matrix in place
    else if (!have_raw)
      st = pass(Pass::online_scaled, inv_scale_);
    if (have_raw) st = scaled(raw, inv_scale_);
    cmax_ = st.max;
    cmin_ = st.min;
    cmean_ = static_cast<Scalar>(st.sum / (static_cast<double>(n()) * static_cast<double>(m())));
    if (!std::isfinite(static_cast<double>(cmax_)) || !std::isfinite(static_cast<double>(cmin_)))
      throw DataError("PointCloud: the cost matrix has non-finite entries");
    const double eps = opt_.epsilon.is_relative ? opt_.epsilon.value * static_cast<double>(cmean_)
                                                : opt_.epsilon.value;
    if (!(eps > 0) || !std::isfinite(eps))
      throw InvalidArgument("PointCloud: epsilon = " + std::to_string(eps) +
                            (opt_.epsilon.is_relative ? " (relative to a mean scaled cost of " +
                                                            std::to_string(static_cast<double>(cmean_)) + ")"
                                                      : std::string()) +
                            " must be finite and > 0");
    epsilon_ = static_cast<Scalar>(eps);
  }

  ConstMap x_, y_;
  Cost cost_;
  GeometryOptions opt_;
  Vec sx_, sy_;
  // Yᵀ packed once for the block products of an InnerProductCost (avx512 / avx2-fma builds; empty
  // in others, which keep the cost's block())
  linalg::PackedOperand<Scalar> yt_;
  bool online_ = false;
  Matrix stored_;
  Scalar inv_scale_ = 1, epsilon_ = 1, cmax_ = 0, cmin_ = 0, cmean_ = 0;
};

// Geometries the solvers accept (PointCloud, or anything with the same surface).
template <class G>
concept Geometry = requires(const G& g, Index r, RowMap<typename G::scalar_type> out) {
  typename G::scalar_type;
  { g.n() } -> std::convertible_to<Index>;
  { g.m() } -> std::convertible_to<Index>;
  { g.epsilon() } -> std::convertible_to<typename G::scalar_type>;
  { g.inv_scale() } -> std::convertible_to<typename G::scalar_type>;
  { g.max_scaled_cost() } -> std::convertible_to<typename G::scalar_type>;
  { g.min_scaled_cost() } -> std::convertible_to<typename G::scalar_type>;
  { g.threads() } -> std::convertible_to<int>;
  { g.stored_cost() } -> std::convertible_to<const RowMatrix<typename G::scalar_type>*>;
  g.cost_rows(r, out, CostView::scaled);
};

// The dense n×m cost matrix of a geometry, scaled (C̃, default) or unscaled (C).
template <Geometry G>
RowMatrix<typename G::scalar_type> cost_matrix(const G& geom, CostView view = CostView::scaled) {
  using S = typename G::scalar_type;
  RowMatrix<S> c(geom.n(), geom.m());
  detail::for_each_block(geom.n(), geom.threads(), [&](Index, Index r0, Index rows) {
    geom.cost_rows(r0, RowMap<S>(c.data() + r0 * geom.m(), rows, geom.m(), Eigen::OuterStride<>(geom.m())), view);
  });
  return c;
}

}  // namespace otdf::ot
