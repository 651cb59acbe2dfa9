#pragma once
// The one place where the `otdf` program turns score settings given as strings (flags, the
// train config) into a composition of library policies, and where score files are written.
// `otdf score` and `otdf train` both go through score_and_write().
//
//   CostKind   cosine | sqeuclidean | euclidean      -> ot::Cosine / ot::SqEuclidean / ot::Euclidean
//   SolverKind sinkhorn | unbalanced | exact         -> ot::Sinkhorn (unbalanced: the same solver; the
//                                                       taus go to the problem) / ot::NetworkSimplex
//   --rule, --scale, --epsilon, --tau-*, --chunk     -> ot::ScoreOptions
//   --max-iterations, --threshold, --kernel-precision -> ot::SinkhornOptions
//
// Only the CLI includes this header; its error messages name flags (library messages name
// parameters). describe() is the score file's settings attributes: their keys and values are a
// file-format contract (unchanged since before the solver became a policy).
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parse_number.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/score_file.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "score_distribution.hpp"

namespace otdf::cli {

// CLI presets: each names a policy type (the library takes the objects themselves).
enum class CostKind { cosine, sqeuclidean, euclidean };
enum class SolverKind { sinkhorn, unbalanced, exact };

}  // namespace otdf::cli

template <>
struct otdf::EnumNames<otdf::cli::CostKind> {
  using C = otdf::cli::CostKind;
  static constexpr const char* parameter = "cost";
  static constexpr std::array<EnumName<C>, 3> names{
      {{C::cosine, "cosine"}, {C::sqeuclidean, "sqeuclidean"}, {C::euclidean, "euclidean"}}};
};
template <>
struct otdf::EnumNames<otdf::cli::SolverKind> {
  using S = otdf::cli::SolverKind;
  static constexpr const char* parameter = "solver";
  static constexpr std::array<EnumName<S>, 3> names{
      {{S::sinkhorn, "sinkhorn"}, {S::unbalanced, "unbalanced"}, {S::exact, "exact"}}};
};

namespace otdf::cli {

// parse_enum with the flag named in the message ("--rule must be otdf or uotdf, got 'x'").
template <NamedEnum E>
E parse_flag(const char* flag, const std::string& value) {
  E v{};
  if (!try_parse_enum(value, v))
    throw InvalidArgument(std::string(flag) + " must be " + enum_choice_list<E>() + ", got '" + value + "'");
  return v;
}

inline ot::CostScale parse_scale_flag(const std::string& value) {
  if (auto s = ot::try_parse_scale(value)) return *s;
  throw InvalidArgument("--scale must be max_cost, mean, median, none or a positive number, got '" + value + "'");
}

// Every score setting the CLI knows, with the defaults of `otdf score`.
struct ScoreSettings {
  ot::ScoreRule rule = ot::ScoreRule::otdf;
  CostKind cost = CostKind::cosine;
  SolverKind solver = SolverKind::sinkhorn;
  ot::CostScale scale = ot::CostScale::max_cost();
  std::optional<double> epsilon;
  bool relative_epsilon = false;
  int max_iterations = 100;
  double threshold = 1e-9;
  double tau_a = 1.0, tau_b = 1.0;
  long long chunk = 10000;
  int threads = 0;
  long long mask_dims = 0;
  ot::KernelPrecision kernel_precision = ot::KernelPrecision::scalar;

  // The official OTDF settings (make_otdf_cost.py), or UOTDF's (library presets
  // ScoreOptions::uotdf_defaults, uotdf_cost, uotdf_solver).
  static ScoreSettings defaults(ot::ScoreRule rule) {
    ScoreSettings s;
    if (rule == ot::ScoreRule::otdf) return s;
    static_assert(std::is_same_v<decltype(ot::uotdf_cost()), ot::Euclidean>);
    const ot::ScoreOptions o = ot::ScoreOptions::uotdf_defaults();
    const ot::SinkhornOptions so = ot::uotdf_solver().options();
    s.rule = o.rule;
    s.cost = CostKind::euclidean;
    s.solver = SolverKind::unbalanced;
    s.scale = o.scale;
    s.epsilon = o.epsilon;
    s.relative_epsilon = o.relative_epsilon;
    s.tau_a = o.tau_a;
    s.tau_b = o.tau_b;
    s.max_iterations = so.max_iterations;
    s.threshold = so.threshold;
    return s;
  }

  // Rule uotdf with an epsilon of the user's: UOTDF's KL weights (0.05, 0.5) stay, so the taus
  // lambda / (lambda + epsilon) follow the epsilon, unless both taus are given; a relative
  // epsilon has no fixed value to map them through.
  void taus_follow_epsilon(bool tau_a_given, bool tau_b_given) {
    if (tau_a_given && tau_b_given) return;
    if (relative_epsilon || !epsilon)
      throw InvalidArgument("--rule uotdf with a relative epsilon needs --tau-a and --tau-b (tau_a, tau_b): "
                            "UOTDF's KL weights (0.05, 0.5) map to taus lambda / (lambda + epsilon) only through an "
                            "absolute epsilon");
    const ot::ScoreOptions u = ot::ScoreOptions::uotdf_defaults(*epsilon);
    tau_a = u.tau_a;
    tau_b = u.tau_b;
  }

  // Checks with flag names, before any data is read.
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
    if (rule == ot::ScoreRule::uotdf) {
      need(solver == SolverKind::unbalanced,
           "--rule uotdf scores by the plan's source marginal, which a balanced solver fixes to uniform: "
           "use --solver unbalanced");
      need(tau_a < 1.0, "--rule uotdf scores by the plan's source marginal, which --tau-a 1 fixes to uniform");
    }
    need(mask_dims >= 0, "mask_dims must be >= 0");
  }

  [[nodiscard]] ot::ScoreOptions score_options() const {
    ot::ScoreOptions o;
    o.rule = rule;
    o.scale = scale;
    o.epsilon = epsilon;
    o.relative_epsilon = relative_epsilon;
    o.tau_a = tau_a;
    o.tau_b = tau_b;
    o.chunk = chunk;
    o.threads = threads;
    o.mask_dims = mask_dims;
    return o;
  }
  // Threads unset: the solver uses the geometry's (score_options().threads).
  [[nodiscard]] ot::SinkhornOptions sinkhorn_options() const {
    ot::SinkhornOptions o;
    o.max_iterations = max_iterations;
    o.threshold = threshold;
    o.kernel_precision = kernel_precision;
    return o;
  }

  // Every setting, for the score file's attributes.
  [[nodiscard]] std::map<std::string, std::variant<std::string, double>> describe() const {
    std::map<std::string, std::variant<std::string, double>> m;
    m["rule"] = std::string(to_string(rule));
    m["cost_fn"] = std::string(to_string(cost));
    m["solver"] = std::string(to_string(solver));
    m["scale"] = ot::to_string(scale);
    m["epsilon"] = epsilon ? shortest_text(*epsilon) : std::string("default (0.05 x mean scaled cost)");
    m["relative_epsilon"] = std::string(epsilon ? (relative_epsilon ? "true" : "false") : "true");
    m["max_iterations"] = static_cast<double>(max_iterations);
    m["threshold"] = threshold;
    m["tau_a"] = tau_a;
    m["tau_b"] = tau_b;
    m["chunk"] = static_cast<double>(chunk);
    m["features"] = std::string("[s, a, s']");
    m["kernel_precision"] = std::string(to_string(kernel_precision));  // "double" / "float"
    if (rule == ot::ScoreRule::uotdf) m["mask_dims"] = static_cast<double>(mask_dims);
    return m;
  }
};

// The composition the settings name: cost object x solver object -> ot::deviation_scores,
// its chunks solved by the processes of `dist` (serial_distribution(): this one). Defined in
// score_dispatch.cpp (library otdf_trainer), so the six cost x solver instantiations of the
// scoring code are compiled once for the program and the Python module.
ot::ScoreResult compute_scores(const ScoreSettings& s, const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt,
                               const ot::ScoreProgress& progress = {}, const Distribution& dist = serial_distribution());

// UOTDF masks the Ant's features to their first 13 dims (its 111-dim observation is mostly
// contact forces); every other robot keeps the first half of [s, a, s'] (mask_dims 0).
inline long long uotdf_mask_dims(const ScoreSettings& s, std::size_t obs_dim) {
  return s.rule == ot::ScoreRule::uotdf && obs_dim == 111 ? 13 : s.mask_dims;
}

// Scores the source transitions against the target ones ([s, a, s'] features, s' per `plan`'s
// NextObs of each domain; its qlearning conversions happened when the files were loaded)
// with progress on stderr unless quiet, and writes the score file `out_file` atomically (UOTDF:
// uotdf_mask_dims). Under a distribution, every process calls this with the same data: the
// root shows the progress of its own chunks and writes the file, and a failure of the write
// fails every process. `between_chunks` (optional) runs after each chunk and may throw to stop
// the computation (a Ctrl-C from Python, a stop signal): nothing is written then. Defined in
// score_dispatch.cpp.
ot::ScoreResult score_and_write(ScoreSettings s, const data::TransitionDataset& source,
                                const data::TransitionDataset& target, data::TransitionsPlan plan,
                                const std::string& source_file, const std::string& target_file,
                                const std::string& out_file, bool quiet,
                                const Distribution& dist = serial_distribution(),
                                const std::function<void()>& between_chunks = {});

}  // namespace otdf::cli
