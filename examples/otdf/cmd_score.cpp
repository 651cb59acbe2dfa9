// otdf score: OT deviation scores of every source transition against the target data.
// Defaults reproduce the official make_otdf_cost.py (cosine cost, max_cost scaling, ott's
// default epsilon, 100 Sinkhorn iterations, threshold 1e-9, chunks of 10000 rows), in double
// arithmetic with the Sinkhorn kernel stored in float (--kernel-precision double: the official
// formulas exactly in double; the official script itself rounds its features to float16 and
// iterates in float32: docs/ot.md, "Precision, against the official code").
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_checks.hpp"
#include "otdf/algo/checked_scores.hpp"
#include "commands.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "score_distribution.hpp"
#include "otdf/io/json.hpp"
#include "otdf/data/dataset_file.hpp"
#include "score_dispatch.hpp"

namespace otdf::cli {

namespace {

struct ScoreArgs {
  // The flags' defaults are the official OTDF settings, ScoreSettings{} (written once, there).
  static ScoreSettings official() { return {}; }
  std::string source, target, out;
  std::string cost = to_string(official().cost), solver = to_string(official().solver),
              scale = ot::to_string(official().scale), next_obs = to_string(data::default_transitions_plan), rule = to_string(official().rule);
  // float, unlike ScoreSettings (which `otdf train` scores with): half the kernel memory and
  // traffic; scores within 7e-8 relative of double on the real target datasets
  // (docs/performance.md, "Fourth round"), well inside the 1e-6 the default must keep
  std::string kernel = "float";
  std::optional<double> epsilon = official().epsilon;
  bool relative_epsilon = official().relative_epsilon;
  int max_iterations = official().max_iterations;
  double threshold = official().threshold;
  double tau_a = official().tau_a, tau_b = official().tau_b;
  long long chunk = official().chunk;
  int threads = official().threads;
  bool quiet = false, force = false, json = false;
  CLI::App* app = nullptr;  // to tell flags given on the command line from defaults
  [[nodiscard]] bool given(const char* flag) const { return app->count(flag) > 0; }
};

// The --json document: where the scores went, their summary and every solve's report.
io::json score_json(const ScoreArgs& a, const ScoreSettings& s, const ot::ScoreResult& r, bool replaced) {
  io::json j;
  j["out"] = a.out;
  j["format"] = data::npy::is_npz(a.out) ? "npz" : data::npy::is_npy(a.out) ? "npy" : "hdf5";
  j["replaced"] = replaced;
  j["source"] = a.source;
  j["target"] = a.target;
  j["rows"] = r.score.size();
  j["score_min"] = r.score.size() ? r.score.minCoeff() : 0.0;
  j["score_max"] = r.score.size() ? r.score.maxCoeff() : 0.0;
  j["score_mean"] = r.score.size() ? r.score.mean() : 0.0;
  bool converged = true;
  for (const auto& c : r.chunks) converged &= c.converged;
  j["converged"] = converged;
  io::json chunks = io::json::array();
  for (const auto& c : r.chunks)
    chunks.push_back({{"begin", c.begin}, {"rows", c.rows}, {"iterations", c.iterations}, {"error", c.error},
                      {"converged", c.converged}, {"epsilon", c.epsilon}});
  j["chunks"] = chunks;
  io::json settings;
  for (const auto& [k, v] : s.describe()) {
    if (const auto* str = std::get_if<std::string>(&v)) settings[k] = *str;
    else settings[k] = std::get<double>(v);
  }
  j["settings"] = settings;
  return j;
}

// What the command line asks for, checked, with the input data read.
struct ScoreJob {
  ScoreSettings settings;
  data::TransitionsPlan plan = data::default_transitions_plan;
  bool replaces = false;  // --out exists and is a score file
  data::TransitionDataset source, target;
};

ScoreJob prepare_score(const ScoreArgs& a, bool writer) {
  // --rule picks the defaults (otdf: the official make_otdf_cost.py; uotdf: UOTDF's);
  // flags given explicitly override them.
  const auto rule = parse_flag<ot::ScoreRule>("--rule", a.rule);
  ScoreJob job;
  ScoreSettings& s = job.settings;
  s = ScoreSettings::defaults(rule);
  const bool otdf_rule = rule == ot::ScoreRule::otdf;
  if (otdf_rule || a.given("--cost")) s.cost = parse_flag<CostKind>("--cost", a.cost);
  if (otdf_rule || a.given("--solver")) s.solver = parse_flag<SolverKind>("--solver", a.solver);
  if (otdf_rule || a.given("--scale")) s.scale = parse_scale_flag(a.scale);
  if (otdf_rule || a.given("--epsilon")) s.epsilon = a.epsilon;
  if (otdf_rule || a.given("--relative-epsilon")) s.relative_epsilon = a.relative_epsilon;
  if (otdf_rule || a.given("--max-iterations")) s.max_iterations = a.max_iterations;
  if (otdf_rule || a.given("--threshold")) s.threshold = a.threshold;
  if (!otdf_rule && a.given("--epsilon")) s.taus_follow_epsilon(a.given("--tau-a"), a.given("--tau-b"));
  if (otdf_rule || a.given("--tau-a")) s.tau_a = a.tau_a;
  if (otdf_rule || a.given("--tau-b")) s.tau_b = a.tau_b;
  s.chunk = a.chunk;
  s.threads = a.threads;
  s.kernel_precision = parse_flag<ot::KernelPrecision>("--kernel-precision", a.kernel);
  s.validate();
  job.plan = data::parse_transitions_plan(a.next_obs);
  // The output is checked before hours of solving, and never replaces an input or a file
  // that is not a score file (by the process that writes it).
  if (writer)
    job.replaces = check_output_file(
        a.out, {"--out", {{"--source", a.source}, {"--target", a.target}}, data::is_score_file, "score file", a.force});

  // D4RL HDF5 or .npz by extension; the plan's qlearning conversions happen here
  job.source = data::load_for_reading(a.source, data::source_reading(job.plan));
  job.target = data::load_for_reading(a.target, data::target_reading(job.plan));
  const auto &source = job.source, &target = job.target;
  if (source.obs_dim() != target.obs_dim() || source.act_dim() != target.act_dim())
    throw DataError("source '" + a.source + "' has (obs " + std::to_string(source.obs_dim()) + ", act " +
                    std::to_string(source.act_dim()) + ") dims but target '" + a.target + "' has (obs " +
                    std::to_string(target.obs_dim()) + ", act " + std::to_string(target.act_dim()) + ")");
  return job;
}

// Every process of `dist` runs this with the same command line; the root reports and writes.
int score_on(const ScoreArgs& a, const Distribution& dist) {
  const ScoreJob job = ot::agreed(dist, [&] { return prepare_score(a, dist.is_root()); });
  const auto result = score_and_write(job.settings, job.source, job.target, job.plan, a.source, a.target, a.out,
                                      a.quiet, dist);
  if (!dist.is_root()) return 0;
  if (job.replaces) std::fprintf(stderr, "otdf score: replaced the existing score file %s\n", a.out.c_str());
  std::fprintf(stderr, "otdf score: wrote %lld scores (%zu chunks) to %s\n", static_cast<long long>(result.score.size()),
               result.chunks.size(), a.out.c_str());
  if (data::npy::is_npy(a.out))
    std::fprintf(stderr, "otdf score: note: a .npy holds the scores alone (no content hash of the source); `otdf train "
                 "--scores` then needs %s (an .npz keeps the provenance)\n", algo::accept_foreign_flag);
  if (a.json) std::printf("%s\n", io::json_text(score_json(a, job.settings, result, job.replaces)).c_str());
  return 0;
}

// Under an MPI launcher (mpirun -np N otdf score ...) the chunks are split over the ranks;
// otherwise this process scores them all.
int run_score(const ScoreArgs& a) {
  if (const auto ranks = mpi_distribution()) {
    if (ranks->is_root() && !a.quiet)
      std::fprintf(stderr, "otdf score: %d MPI ranks, %d thread(s) each\n", ranks->processes(),
                   resolve_threads(a.threads));
    // Reported while MPI is up: once a failing rank has finalised and exited, mpirun may stop
    // this one before an error printed after MPI_Finalize (main's) got out.
    try {
      return score_on(a, *ranks);
    } catch (const std::exception& e) {
      return report_error(e);
    }
  }
  return score_on(a, serial_distribution());
}

}  // namespace

Command add_score_command(CLI::App& parent) {
  auto args = std::make_shared<ScoreArgs>();
  auto* app = parent.add_subcommand(
      "score", "Score every source transition by its optimal-transport deviation to the target data");
  args->app = app;
  app->add_option("--source", args->source, "Source-domain dataset (D4RL HDF5, or .npz with D4RL keys)")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--target", args->target, "Target-domain dataset (D4RL HDF5, or .npz with D4RL keys)")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--out", args->out, "Output score file: HDF5 (dataset 'cost'), .npz (array 'cost' + provenance) or .npy")
      ->required();
  app->add_option("--cost", args->cost, "Ground cost between [s, a, s'] features")
      ->check(CLI::IsMember(enum_choices<CostKind>()))
      ->capture_default_str();
  app->add_option("--solver", args->solver, "OT solver (exact runs to optimality; unbalanced uses --tau-a/--tau-b)")
      ->check(CLI::IsMember(enum_choices<SolverKind>()))
      ->capture_default_str();
  app->add_option("--scale", args->scale, "Cost scaling before epsilon is chosen: max_cost, mean, median, none, or a positive constant")
      ->capture_default_str();
  app->add_option("--epsilon", args->epsilon, "Entropic regularization")
      ->default_str("ott-jax's 0.05 x mean of the scaled cost");
  app->add_flag("--relative-epsilon", args->relative_epsilon,
                "Interpret --epsilon relative to the mean of the scaled cost");
  app->add_option("--max-iterations", args->max_iterations, "Sinkhorn iterations at most")
      ->check(integer_in(1LL, static_cast<long long>(std::numeric_limits<int>::max())))
      ->capture_default_str();
  app->add_option("--threshold", args->threshold, "Sinkhorn stops when the L1 marginal error is below this")
      ->capture_default_str();
  app->add_option("--tau-a", args->tau_a, "Source marginal relaxation (ott-jax tau; 1 = balanced)")->capture_default_str();
  app->add_option("--tau-b", args->tau_b, "Target marginal relaxation (ott-jax tau; 1 = balanced)")->capture_default_str();
  app->add_option("--chunk", args->chunk,
                  "Source rows per OT solve against the whole target (0 = one global solve)")
      ->check(integer_in(0LL))
      ->capture_default_str();
  app->add_option("--next-obs", args->next_obs,
                  "s' from the file's next_observations (stored), observations[i+1] (shifted, the official target "
                  "loader), d4rl.qlearning_dataset for both files (qlearning), or the official code's loaders "
                  "(official: source qlearning, target shifted)")
      ->check(CLI::IsMember(enum_choices<data::TransitionsPlan>()))
      ->capture_default_str();
  app->add_option("--rule", args->rule,
                  "Scoring rule: otdf (-sum_j P_ij C_ij) or uotdf (plan row marginal / mean; sets UOTDF's defaults)")
      ->check(CLI::IsMember(enum_choices<ot::ScoreRule>()))
      ->capture_default_str();
  app->add_option("--kernel-precision", args->kernel,
                  "Storage of the Sinkhorn kernel exp(-C/eps): double, or float (half the memory traffic)")
      ->check(CLI::IsMember(enum_choices<ot::KernelPrecision>()))
      ->capture_default_str();
  app->add_option("--threads", args->threads, "Threads (0 = all)")->check(thread_count())->capture_default_str();
  app->add_flag("--force", args->force, "Replace an existing --out file even if it is not a score file");
  app->add_flag("--quiet", args->quiet, "No progress output");
  app->add_flag("--json", args->json, "Print the result as one JSON document on stdout (progress stays on stderr)");
  return {app, [args] { return run_score(*args); }};
}

}  // namespace otdf::cli
