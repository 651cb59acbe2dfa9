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
//
// Policies, as objects with defaults:
//   deviation_scores(xs, xt, cost = Cosine{}, solver = Sinkhorn{}, opt = ScoreOptions{})
// cost: any CostFunction<double> (costs.hpp), with its own settings; solver: any LinearSolver
// (solver.hpp): Sinkhorn (balanced, or unbalanced through opt.tau_a / tau_b) or NetworkSimplex.
// ScoreOptions holds only what is neither the cost's nor the solver's business. The last
// argument, a ChunkDistribution (distribution.hpp; default SerialChunks), decides which
// process solves which chunks: every process then returns the same complete result.
#include "otdf/core/eigen.hpp"
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/ot/chunk_report.hpp"
#include "otdf/ot/costs.hpp"
#include "otdf/ot/distribution.hpp"
#include "otdf/ot/geometry.hpp"
#include "otdf/ot/network_simplex.hpp"
#include "otdf/ot/problem.hpp"
#include "otdf/ot/sinkhorn.hpp"
#include "otdf/ot/solver.hpp"

namespace otdf::ot {

enum class ScoreRule { otdf, uotdf };

}  // namespace otdf::ot

template <>
struct otdf::EnumNames<otdf::ot::ScoreRule> {
  using R = otdf::ot::ScoreRule;
  static constexpr const char* parameter = "rule";
  static constexpr std::array<EnumName<R>, 2> names{{{R::otdf, "otdf"}, {R::uotdf, "uotdf"}}};
};

namespace otdf::ot {

// What the scorer decides; the cost and the solver carry their own settings.
struct ScoreOptions {
  ScoreRule rule = ScoreRule::otdf;
  CostScale scale = CostScale::max_cost();
  std::optional<double> epsilon;  // unset: ott-jax's default, 0.05 x mean of the scaled cost
  bool relative_epsilon = false;  // epsilon given relative to the mean scaled cost
  double tau_a = 1.0, tau_b = 1.0;  // marginal relaxation of each chunk's problem (1 = balanced)
  long long chunk = 10000;  // source rows per solve; 0 = one global solve
  int threads = 0;          // geometry threads (0 = all); a solver without its own setting uses them
  // UOTDF feature mask: keep the first `mask_dims` feature columns (0 = half of them, the
  // UOTDF rule for every robot but the Ant, which uses 13).
  long long mask_dims = 0;

  // UOTDF's published settings (with uotdf_cost() and uotdf_solver()): max-cost scaling,
  // absolute epsilon 0.01, KL weights lambda_src 0.05 and lambda_tar 0.5 as ott taus
  // tau = lambda / (lambda + epsilon). Another absolute epsilon keeps the KL weights (the taus
  // follow it, as UOTDF's code computes them from its epsilon).
  static constexpr double uotdf_kl_source = 0.05, uotdf_kl_target = 0.5;
  static ScoreOptions uotdf_defaults(double absolute_epsilon = 0.01) {
    ScoreOptions o;
    o.rule = ScoreRule::uotdf;
    o.epsilon = absolute_epsilon;
    o.relative_epsilon = false;
    o.tau_a = tau_from_kl_weight(uotdf_kl_source, absolute_epsilon);
    o.tau_b = tau_from_kl_weight(uotdf_kl_target, absolute_epsilon);
    return o;
  }

  [[nodiscard]] Epsilon geometry_epsilon() const {
    if (!epsilon) return Epsilon::relative(0.05);
    return relative_epsilon ? Epsilon::relative(*epsilon) : Epsilon::absolute(*epsilon);
  }

  // Throws InvalidArgument naming the parameter.
  void validate() const {
    auto need = [](bool ok, const std::string& msg) {
      if (!ok) throw InvalidArgument(msg);
    };
    need(chunk >= 0, "chunk must be >= 0 (0 = one global solve), got " + std::to_string(chunk));
    need(threads >= 0, "threads must be >= 0, got " + std::to_string(threads));
    if (epsilon) need(*epsilon > 0 && std::isfinite(*epsilon), "epsilon must be finite and > 0");
    if (relative_epsilon) need(epsilon.has_value(), "relative_epsilon needs an epsilon");
    need(tau_a > 0 && tau_a <= 1, "tau_a must be in (0, 1], got " + std::to_string(tau_a));
    need(tau_b > 0 && tau_b <= 1, "tau_b must be in (0, 1], got " + std::to_string(tau_b));
    if (rule == ScoreRule::uotdf)
      need(tau_a < 1.0, "rule uotdf scores by the plan's source marginal, which a balanced problem fixes to "
                        "uniform: tau_a must be < 1");
    need(mask_dims >= 0, "mask_dims must be >= 0");
  }
};

// UOTDF's cost and solver: Euclidean (not squared), Sinkhorn with threshold 1e-5 and 100 iterations.
inline Euclidean uotdf_cost() { return {}; }
inline Sinkhorn uotdf_solver() {
  SinkhornOptions o;
  o.threshold = 1e-5;
  o.max_iterations = 100;
  return Sinkhorn(o);
}

// Called after each chunk with the source rows this process has scored so far.
using ScoreProgress = std::function<void(long long rows_done)>;

namespace detail {

// UOTDF preprocessing: z-score every column over source + target (population std + 1e-6),
// then keep the first `dims` columns.
inline void uotdf_features(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt, long long dims,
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

// Builds the geometry of one chunk.
template <class Cost>
PointCloud<Cost, double> chunk_geometry(const ConstMatrixRef<double>& xs, Index r0, Index rows,
                                        const ConstMatrixRef<double>& xt, const Cost& cost, const ScoreOptions& opt,
                                        Storage storage) {
  GeometryOptions g;
  g.scale = opt.scale;
  g.epsilon = opt.geometry_epsilon();
  g.threads = opt.threads;
  g.source_row_offset = r0;
  g.storage = storage;
  return PointCloud<Cost, double>(row_block(xs, r0, rows), row_block(xt, 0, xt.rows()), g, cost);
}

// Solves one chunk's problem and writes its scores into score[r0 .. r0 + n).
template <Geometry G, class Solver>
ChunkReport solve_chunk(const G& geom, Index r0, Solver& solver, const ScoreOptions& opt, Eigen::VectorXd& score) {
  const Index rows = geom.n();
  const bool otdf_rule = opt.rule == ScoreRule::otdf;
  const LinearProblem<G> prob(geom, {}, {}, opt.tau_a, opt.tau_b);
  // OTDF reads the per-row transport cost: a solver that can compute it during the solve
  // (Sinkhorn, from its stored kernel) is told so.
  const auto out = solve_problem(solver, prob, OutputNeeds{.row_transport_cost = otdf_rule});
  if constexpr (ReportsFailure<std::remove_cvref_t<decltype(out)>>) {
    if (const std::string why = out.failure(); !why.empty())
      throw Error("OT solve of source rows " + std::to_string(r0) + ".." + std::to_string(r0 + rows - 1) + ": " + why);
  }
  if (otdf_rule) {
    // cast: a user solver's outputs may be float vectors (the concept asks for any Eigen vector)
    score.segment(r0, rows) = -out.row_transport_cost(CostView::unscaled).template cast<double>();
  } else {
    Eigen::VectorXd marg = out.row_marginal().template cast<double>();
    for (Index i = 0; i < marg.size(); ++i)
      if (!std::isfinite(marg[i])) marg[i] = 0.0;  // UOTDF's nan_to_num
    score.segment(r0, rows) = marg;
  }
  double error = std::numeric_limits<double>::infinity();
  for (const double e : out.errors) error = e;  // the last one
  return {r0, rows, static_cast<std::int64_t>(out.iterations), error, out.converged(),
          static_cast<double>(geom.epsilon())};
}

// One chunk against the whole target: fills score[r0 .. r0+rows) and returns its report. A
// solver that prefers an online geometry for this chunk (Sinkhorn on its kernel path: the
// solver keeps K = exp(-C~/eps), so no cost matrix is stored) gets one; every other solve gets
// automatic storage (the cost stored when it fits). Median scaling selects over all rows x m
// costs of the chunk, so it always gets the stored (dense) cost.
template <class Cost, class Solver>
ChunkReport score_chunk(const ConstMatrixRef<double>& xs, Index r0, Index rows, const ConstMatrixRef<double>& xt,
                        const Cost& cost, Solver& solver, const ScoreOptions& opt, Eigen::VectorXd& score) {
  using G = PointCloud<Cost, double>;
  if (opt.scale.kind == CostScale::Kind::median) {
    const double bytes = static_cast<double>(rows) * static_cast<double>(xt.rows()) * sizeof(double);
    if (bytes > static_cast<double>(GeometryOptions{}.memory_budget_bytes))
      throw InvalidArgument("scale median stores each chunk's cost (" + std::to_string(rows) + " x " +
                            std::to_string(xt.rows()) + " doubles, " + std::to_string(bytes / (1 << 30)) +
                            " GiB, over the 2 GiB budget); use smaller chunks or another scaling");
    return solve_chunk(chunk_geometry(xs, r0, rows, xt, cost, opt, Storage::dense), r0, solver, opt, score);
  }
  if constexpr (ChoosesGeometryStorage<Solver, G>) {
    const G online = chunk_geometry(xs, r0, rows, xt, cost, opt, Storage::online);
    if (solver.prefers_online(online)) return solve_chunk(online, r0, solver, opt, score);
  }
  return solve_chunk(chunk_geometry(xs, r0, rows, xt, cost, opt, Storage::automatic), r0, solver, opt, score);
}

// What every process of a distributed score computation must share: the data (shapes and
// bytes) and the ScoreOptions (not the thread count). The cost object's and the solver's own
// settings are not in it: the caller builds those alike on every process (the CLI does).
inline std::uint64_t inputs_fingerprint(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt,
                                        const ScoreOptions& opt) {
  Fingerprint64 h;
  auto put = [&h](const auto& v) { h.update(&v, sizeof v); };
  for (const ConstMatrixRef<double>* x : {&xs, &xt}) {
    put(static_cast<std::int64_t>(x->rows()));
    put(static_cast<std::int64_t>(x->cols()));
    for (Index i = 0; i < x->rows(); ++i)  // row by row: a Ref may have an outer stride
      h.update(x->row(i).data(), static_cast<std::size_t>(x->cols()) * sizeof(double));
  }
  put(static_cast<int>(opt.rule));
  put(static_cast<int>(opt.scale.kind));
  put(opt.scale.value);
  put(opt.epsilon.value_or(std::numeric_limits<double>::quiet_NaN()));
  put(static_cast<int>(opt.relative_epsilon));
  put(opt.tau_a);
  put(opt.tau_b);
  put(opt.chunk);
  put(opt.mask_dims);
  return h.value();
}

// The chunk loop over this process's chunks; the distribution completes the result.
template <class Cost, class Solver, ChunkDistribution Dist>
ScoreResult scores_with(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt, const Cost& cost, Solver& solver,
                        const ScoreOptions& opt, const ScoreProgress& progress, const Dist& dist) {
  const Index n = xs.rows();
  const Index chunk = chunk_rows(n, opt.chunk);
  const ChunkRange mine = dist.local_chunks(chunk_count(n, chunk));
  ScoreResult r;
  agreed(dist, [&] {
    r.score.resize(n);  // inside: a rank out of memory fails every rank instead of hanging them
    long long done = 0;
    for (Index k = mine.first; k < mine.last; ++k) {  // one solver for all chunks (Sinkhorn: one kernel buffer)
      const Index r0 = k * chunk, rows = std::min(chunk, n - r0);
      r.chunks.push_back(score_chunk(xs, r0, rows, xt, cost, solver, opt, r.score));
      done += static_cast<long long>(rows);
      if (progress) progress(done);
    }
  });
  dist.combine(r, chunk);
  return r;
}

}  // namespace detail

// Scores every source row (xs, N x d) against the target rows (xt, M x d) with a cost and a
// solver object (copied: the solver's buffers live for this call; chunks share them).
template <class Cost = Cosine, class Solver = Sinkhorn, ChunkDistribution Dist = SerialChunks>
  requires CostFunction<Cost, double> && LinearSolver<Solver, PointCloud<Cost, double>>
ScoreResult deviation_scores(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt, const Cost& cost = {},
                             Solver solver = {}, const ScoreOptions& opt = {}, const ScoreProgress& progress = {},
                             const Dist& dist = {}) {
  agreed(dist, [&] {  // a process given other data or options fails every process, not only itself
    opt.validate();
    otdf::detail::require<DataError>(xs.rows() > 0 && xt.rows() > 0, "deviation_scores: empty source or target");
    otdf::detail::require<DataError>(xs.cols() == xt.cols(),
                                     "deviation_scores: source features have " + std::to_string(xs.cols()) +
                                         " columns, target features " + std::to_string(xt.cols()));
  });
  if constexpr (ChecksSameInputs<Dist>)
    dist.same_everywhere(detail::inputs_fingerprint(xs, xt, opt), "source and target data or score options");
  if (opt.rule == ScoreRule::otdf) return detail::scores_with(xs, xt, cost, solver, opt, progress, dist);
  RowMatrix<double> zs, zt;
  agreed(dist, [&] { detail::uotdf_features(xs, xt, opt.mask_dims, zs, zt); });
  ScoreResult r = detail::scores_with(zs, zt, cost, solver, opt, progress, dist);
  const double mean = r.score.mean();
  if (mean > 0) r.score /= mean;
  return r;
}

// Default solver (Sinkhorn with its defaults), a given cost.
template <class Cost>
  requires CostFunction<Cost, double>
ScoreResult deviation_scores(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt, const Cost& cost,
                             const ScoreOptions& opt, const ScoreProgress& progress = {}) {
  return deviation_scores(xs, xt, cost, Sinkhorn{}, opt, progress);
}

// Default cost and solver (cosine, Sinkhorn: the official OTDF settings).
inline ScoreResult deviation_scores(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt,
                                    const ScoreOptions& opt, const ScoreProgress& progress = {}) {
  return deviation_scores(xs, xt, Cosine{}, Sinkhorn{}, opt, progress);
}

// The UOTDF rule with UOTDF's defaults for whatever is not given: Euclidean cost, Sinkhorn
// with threshold 1e-5, ScoreOptions::uotdf_defaults(). opt.rule is set to uotdf.
template <class Cost = Euclidean, class Solver = Sinkhorn, ChunkDistribution Dist = SerialChunks>
  requires CostFunction<Cost, double> && LinearSolver<Solver, PointCloud<Cost, double>>
ScoreResult uotdf_scores(const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt, const Cost& cost = uotdf_cost(),
                         Solver solver = uotdf_solver(), ScoreOptions opt = ScoreOptions::uotdf_defaults(),
                         const ScoreProgress& progress = {}, const Dist& dist = {}) {
  opt.rule = ScoreRule::uotdf;
  return deviation_scores(xs, xt, cost, std::move(solver), opt, progress, dist);
}

}  // namespace otdf::ot
