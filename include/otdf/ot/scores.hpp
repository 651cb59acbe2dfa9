#pragma once
// OTDF deviation scores (algorithms.md §1.6) and UOTDF marginal scores (§6).
//
// OTDF: the source is cut into consecutive chunks of `chunk` rows (ceil(N / chunk) chunks,
// never an empty one; chunk = 0 is one global solve), each chunk is solved against the whole
// target set on its own geometry (own max-cost scaling, own epsilon), and
//     score_i = -sum_j P_ij C_ij
// with P the plan of the scaled problem and C the UNSCALED cost. Higher = closer to target.
//
// UOTDF: features are z-scored over source + target and masked to their first dims, the
// unbalanced plan is solved per chunk, score_i = (row marginal of P)_i, and all scores are
// divided by their global mean so that they average 1.
#include <Eigen/Core>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/ot/chunk_report.hpp"
#include "otdf/ot/costs.hpp"
#include "otdf/ot/geometry.hpp"
#include "otdf/ot/network_simplex.hpp"
#include "otdf/ot/problem.hpp"
#include "otdf/ot/sinkhorn.hpp"

namespace otdf::ot {

enum class CostKind { cosine, sqeuclidean, euclidean };
enum class SolverKind { sinkhorn, unbalanced, exact };
enum class ScoreRule { otdf, uotdf };

inline CostKind parse_cost_kind(const std::string& s) {
  if (s == "cosine") return CostKind::cosine;
  if (s == "sqeuclidean") return CostKind::sqeuclidean;
  if (s == "euclidean") return CostKind::euclidean;
  throw InvalidArgument("--cost must be cosine, sqeuclidean or euclidean, got '" + s + "'");
}
inline SolverKind parse_solver_kind(const std::string& s) {
  if (s == "sinkhorn") return SolverKind::sinkhorn;
  if (s == "unbalanced") return SolverKind::unbalanced;
  if (s == "exact") return SolverKind::exact;
  throw InvalidArgument("--solver must be sinkhorn, unbalanced or exact, got '" + s + "'");
}
inline ScoreRule parse_score_rule(const std::string& s) {
  if (s == "otdf") return ScoreRule::otdf;
  if (s == "uotdf") return ScoreRule::uotdf;
  throw InvalidArgument("--rule must be otdf or uotdf, got '" + s + "'");
}
// "max_cost", "mean", "median", "none", or a positive number (C~ = C / number).
inline CostScale parse_scale(const std::string& s) {
  if (s == "max_cost") return CostScale::max_cost();
  if (s == "mean") return CostScale::mean();
  if (s == "median") return CostScale::median();
  if (s == "none") return CostScale::none();
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || !(v > 0) || !std::isfinite(v))
    throw InvalidArgument("--scale must be max_cost, mean, median, none or a positive number, got '" + s + "'");
  return CostScale::constant(v);
}
inline const char* to_string(CostKind k) {
  return k == CostKind::cosine ? "cosine" : k == CostKind::sqeuclidean ? "sqeuclidean" : "euclidean";
}
inline const char* to_string(SolverKind k) {
  return k == SolverKind::sinkhorn ? "sinkhorn" : k == SolverKind::unbalanced ? "unbalanced" : "exact";
}
inline const char* to_string(ScoreRule r) { return r == ScoreRule::otdf ? "otdf" : "uotdf"; }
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

struct ScoreOptions {
  ScoreRule rule = ScoreRule::otdf;
  CostKind cost = CostKind::cosine;
  SolverKind solver = SolverKind::sinkhorn;
  CostScale scale = CostScale::max_cost();
  std::optional<double> epsilon;  // unset: ott-jax's default, 0.05 x mean of the scaled cost
  bool relative_epsilon = false;  // epsilon given relative to the mean scaled cost
  int max_iterations = 100;
  double threshold = 1e-9;
  double tau_a = 1.0, tau_b = 1.0;
  long long chunk = 10000;  // source rows per solve; 0 = one global solve
  int threads = 0;
  // UOTDF feature mask: keep the first `mask_dims` feature columns (0 = half of them, the
  // UOTDF rule for every robot but the Ant, which uses 13).
  long long mask_dims = 0;
  // Storage of the Sinkhorn kernel: scalar (double, the default) or single (float: half the
  // memory traffic per iteration; plans within ~1e-7 relative of the double ones).
  KernelPrecision kernel_precision = KernelPrecision::scalar;

  // UOTDF's published settings: euclidean cost on z-scored masked features, max-cost scaling,
  // absolute epsilon 0.01, KL weights lambda_src 0.05 and lambda_tar 0.5 as ott taus,
  // threshold 1e-5, 100 iterations.
  static ScoreOptions uotdf_defaults() {
    ScoreOptions o;
    o.rule = ScoreRule::uotdf;
    o.cost = CostKind::euclidean;
    o.solver = SolverKind::unbalanced;
    o.epsilon = 0.01;
    o.relative_epsilon = false;
    o.threshold = 1e-5;
    o.tau_a = tau_from_kl_weight(0.05, 0.01);
    o.tau_b = tau_from_kl_weight(0.5, 0.01);
    return o;
  }

  [[nodiscard]] Epsilon geometry_epsilon() const {
    if (!epsilon) return Epsilon::relative(0.05);
    return relative_epsilon ? Epsilon::relative(*epsilon) : Epsilon::absolute(*epsilon);
  }

  void validate() const {
    auto need = [](bool ok, const std::string& msg) {
      if (!ok) throw InvalidArgument(msg);
    };
    need(max_iterations >= 1, "--max-iterations must be >= 1, got " + std::to_string(max_iterations));
    need(!std::isnan(threshold) && threshold >= 0, "--threshold must be >= 0");
    need(chunk >= 0, "--chunk must be >= 0 (0 = one global solve), got " + std::to_string(chunk));
    need(threads >= 0, "--threads must be >= 0, got " + std::to_string(threads));
    if (epsilon) need(*epsilon > 0 && std::isfinite(*epsilon), "--epsilon must be finite and > 0");
    if (relative_epsilon) need(epsilon.has_value(), "--relative-epsilon needs --epsilon");
    need(tau_a > 0 && tau_a <= 1, "--tau-a must be in (0, 1], got " + std::to_string(tau_a));
    need(tau_b > 0 && tau_b <= 1, "--tau-b must be in (0, 1], got " + std::to_string(tau_b));
    if (solver != SolverKind::unbalanced)
      need(tau_a == 1.0 && tau_b == 1.0, "--tau-a/--tau-b below 1 need --solver unbalanced");
    if (rule == ScoreRule::uotdf)
      need(solver == SolverKind::unbalanced,
           "--rule uotdf scores by the plan's source marginal, which a balanced solver fixes to uniform: "
           "use --solver unbalanced");
    need(mask_dims >= 0, "mask_dims must be >= 0");
  }

  // Every setting, for the score file's attributes.
  [[nodiscard]] std::map<std::string, std::variant<std::string, double>> describe() const {
    std::map<std::string, std::variant<std::string, double>> m;
    m["rule"] = std::string(to_string(rule));
    m["cost_fn"] = std::string(to_string(cost));
    m["solver"] = std::string(to_string(solver));
    m["scale"] = to_string(scale);
    m["epsilon"] = epsilon ? std::to_string(*epsilon) : std::string("default (0.05 x mean scaled cost)");
    m["relative_epsilon"] = std::string(epsilon ? (relative_epsilon ? "true" : "false") : "true");
    m["max_iterations"] = static_cast<double>(max_iterations);
    m["threshold"] = threshold;
    m["tau_a"] = tau_a;
    m["tau_b"] = tau_b;
    m["chunk"] = static_cast<double>(chunk);
    m["features"] = std::string("[s, a, s']");
    m["kernel_precision"] = std::string(kernel_precision == KernelPrecision::single ? "float" : "double");
    if (rule == ScoreRule::uotdf) m["mask_dims"] = static_cast<double>(mask_dims);
    return m;
  }
};

struct ScoreResult {
  Eigen::VectorXd score;                 // one per source row
  std::vector<ChunkReport> chunks;  // one per solve
};

using ScoreProgress = std::function<void(long long rows_done)>;

namespace detail {

// UOTDF preprocessing: z-score every column over source + target (population std + 1e-6),
// then keep the first `dims` columns.
inline void uotdf_features(const RowMatrix<double>& xs, const RowMatrix<double>& xt, long long dims,
                           RowMatrix<double>& zs, RowMatrix<double>& zt) {
  const Index d = xs.cols();
  const Index keep = dims > 0 ? std::min<Index>(static_cast<Index>(dims), d) : d / 2;
  otdf::detail::require(keep > 0, "UOTDF feature mask keeps no column");
  const double total = static_cast<double>(xs.rows() + xt.rows());
  const Eigen::RowVectorXd mean = (xs.colwise().sum() + xt.colwise().sum()) / total;
  const Eigen::RowVectorXd var = ((xs.rowwise() - mean).array().square().colwise().sum() +
                                  (xt.rowwise() - mean).array().square().colwise().sum()) /
                                 total;
  const Eigen::RowVectorXd inv_std = (var.array().sqrt() + 1e-6).inverse();
  zs = ((xs.rowwise() - mean).array().rowwise() * inv_std.array()).leftCols(keep);
  zt = ((xt.rowwise() - mean).array().rowwise() * inv_std.array()).leftCols(keep);
}

// Builds the geometry of one chunk. Sinkhorn on the stored-kernel path needs no stored cost
// (the solver keeps K = exp(-C~/eps)), so the chunk geometry is online there; the log path and
// the exact solver read the cost every iteration, so they get it stored.
template <class Cost>
PointCloud<Cost, double> chunk_geometry(const RowMatrix<double>& xs, Index r0, Index rows,
                                        const RowMatrix<double>& xt, const ScoreOptions& opt, Storage storage) {
  GeometryOptions g;
  g.scale = opt.scale;
  g.epsilon = opt.geometry_epsilon();
  g.threads = opt.threads;
  g.source_row_offset = r0;
  g.storage = storage;
  return PointCloud<Cost, double>(row_block(xs, r0, rows), as_map(xt), g);
}

template <class Cost>
ChunkReport exact_chunk(const PointCloud<Cost, double>& geom, Index r0, Eigen::VectorXd& score) {
  const Index rows = geom.n();
  const RowMatrix<double> c = cost_matrix(geom, CostView::scaled);
  const Eigen::VectorXd a = Eigen::VectorXd::Constant(rows, 1.0 / static_cast<double>(rows));
  const Eigen::VectorXd b = Eigen::VectorXd::Constant(geom.m(), 1.0 / static_cast<double>(geom.m()));
  const ExactOutput out = solve_exact(c, a, b);
  if (!out.converged())
    throw Error("exact OT solve of source rows " + std::to_string(r0) + ".." + std::to_string(r0 + rows - 1) +
                " ended with status " + to_string(out.status));
  score.segment(r0, rows) = -out.row_costs(c) / geom.inv_scale();
  return {r0, rows, out.iterations, (out.col_marginal() - b).lpNorm<1>(), true, geom.epsilon()};
}

template <class Cost>
ChunkReport sinkhorn_chunk(const PointCloud<Cost, double>& geom, Index r0, const ScoreOptions& opt,
                           SinkhornWorkspace& workspace, Eigen::VectorXd& score) {
  SinkhornOptions so;
  so.max_iterations = opt.max_iterations;
  so.threshold = opt.threshold;
  so.threads = opt.threads;
  so.kernel_precision = opt.kernel_precision;
  so.row_costs = opt.rule == ScoreRule::otdf;  // the score, straight from the stored kernel
  const LinearProblem<PointCloud<Cost, double>> prob(geom, {}, {}, opt.tau_a, opt.tau_b);
  const auto out = sinkhorn(prob, so, &workspace);
  if (opt.rule == ScoreRule::otdf) {
    score.segment(r0, geom.n()) = -out.row_transport_cost(CostView::unscaled);
  } else {
    Eigen::VectorXd marg = out.row_marginal();
    for (Index i = 0; i < marg.size(); ++i)
      if (!std::isfinite(marg[i])) marg[i] = 0.0;  // UOTDF's nan_to_num
    score.segment(r0, geom.n()) = marg;
  }
  return {r0, geom.n(), out.iterations, out.error, out.converged, geom.epsilon()};
}

// One chunk against the whole target: fills score[r0 .. r0+rows) and returns its report.
template <class Cost>
ChunkReport score_chunk(const RowMatrix<double>& xs, Index r0, Index rows, const RowMatrix<double>& xt,
                        const ScoreOptions& opt, SinkhornWorkspace& workspace, Eigen::VectorXd& score) {
  if (opt.solver == SolverKind::exact)
    return exact_chunk(chunk_geometry<Cost>(xs, r0, rows, xt, opt, Storage::automatic), r0, score);
  const auto online = chunk_geometry<Cost>(xs, r0, rows, xt, opt, Storage::online);
  const bool kernel = opt.kernel_precision == KernelPrecision::single
                          ? kernel_is_safe<float>(online.max_scaled_cost(), online.min_scaled_cost(), online.epsilon())
                          : kernel_is_safe<double>(online.max_scaled_cost(), online.min_scaled_cost(), online.epsilon());
  if (kernel) return sinkhorn_chunk(online, r0, opt, workspace, score);
  return sinkhorn_chunk(chunk_geometry<Cost>(xs, r0, rows, xt, opt, Storage::automatic), r0, opt, workspace, score);
}

template <class Cost>
ScoreResult scores_with_cost(const RowMatrix<double>& xs, const RowMatrix<double>& xt, const ScoreOptions& opt,
                             const ScoreProgress& progress) {
  const Index n = xs.rows();
  const Index chunk = opt.chunk > 0 ? static_cast<Index>(opt.chunk) : n;
  ScoreResult r;
  r.score.resize(n);
  SinkhornWorkspace workspace;  // one kernel buffer for all chunks
  for (Index r0 = 0; r0 < n; r0 += chunk) {
    const Index rows = std::min(chunk, n - r0);
    r.chunks.push_back(score_chunk<Cost>(xs, r0, rows, xt, opt, workspace, r.score));
    if (progress) progress(static_cast<long long>(r0 + rows));
  }
  return r;
}

}  // namespace detail

// Scores every source row (xs, N x d) against the target rows (xt, M x d) with a cost policy.
template <class Cost>
  requires CostFunction<Cost, double>
ScoreResult deviation_scores(const RowMatrix<double>& xs, const RowMatrix<double>& xt, const ScoreOptions& opt,
                             const ScoreProgress& progress = {}) {
  opt.validate();
  otdf::detail::require<DataError>(xs.rows() > 0 && xt.rows() > 0, "deviation_scores: empty source or target");
  otdf::detail::require<DataError>(xs.cols() == xt.cols(),
                                   "deviation_scores: source features have " + std::to_string(xs.cols()) +
                                       " columns, target features " + std::to_string(xt.cols()));
  if (opt.rule == ScoreRule::otdf) return detail::scores_with_cost<Cost>(xs, xt, opt, progress);
  RowMatrix<double> zs, zt;
  detail::uotdf_features(xs, xt, opt.mask_dims, zs, zt);
  ScoreResult r = detail::scores_with_cost<Cost>(zs, zt, opt, progress);
  const double mean = r.score.mean();
  if (mean > 0) r.score /= mean;
  return r;
}

// Same, with the cost chosen at run time (the `otdf score` entry point).
inline ScoreResult deviation_scores(const RowMatrix<double>& xs, const RowMatrix<double>& xt,
                                    const ScoreOptions& opt, const ScoreProgress& progress = {}) {
  switch (opt.cost) {
    case CostKind::cosine: return deviation_scores<Cosine>(xs, xt, opt, progress);
    case CostKind::sqeuclidean: return deviation_scores<SqEuclidean>(xs, xt, opt, progress);
    case CostKind::euclidean: return deviation_scores<Euclidean>(xs, xt, opt, progress);
  }
  throw InvalidArgument("unknown cost kind");
}

}  // namespace otdf::ot
