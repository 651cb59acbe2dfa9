// otdf score: OT deviation scores of every source transition against the target data.
// Defaults reproduce the official make_otdf_cost.py (cosine cost, max_cost scaling, ott's
// default epsilon, 100 Sinkhorn iterations, threshold 1e-9, chunks of 10000 rows), in double
// arithmetic with the Sinkhorn kernel stored in float (--kernel-precision double: exactly the
// official double computation).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "score_dispatch.hpp"

namespace otdf::cli {

namespace {

struct ScoreArgs {
  std::string source, target, out;
  std::string cost = "cosine", solver = "sinkhorn", scale = "max_cost", next_obs = "stored", rule = "otdf";
  // float: half the kernel memory and traffic; scores within 1.3e-8 relative of double on the
  // real target datasets (docs/performance.md), far inside the 1e-6 the default must keep
  std::string kernel = "float";
  std::optional<double> epsilon;
  bool relative_epsilon = false;
  int max_iterations = 100;
  double threshold = 1e-9;
  double tau_a = 1.0, tau_b = 1.0;
  long long chunk = 10000;
  int threads = 0;
  bool quiet = false, force = false;
  CLI::App* app = nullptr;  // to tell flags given on the command line from defaults
  [[nodiscard]] bool given(const char* flag) const { return app->count(flag) > 0; }
};

int run_score(const ScoreArgs& a) {
  // --rule picks the defaults (otdf: the official make_otdf_cost.py; uotdf: UOTDF's);
  // flags given explicitly override them.
  const auto rule = parse_flag<ot::ScoreRule>("--rule", a.rule);
  ScoreSettings s = ScoreSettings::defaults(rule);
  const bool otdf_rule = rule == ot::ScoreRule::otdf;
  if (otdf_rule || a.given("--cost")) s.cost = parse_flag<CostKind>("--cost", a.cost);
  if (otdf_rule || a.given("--solver")) s.solver = parse_flag<SolverKind>("--solver", a.solver);
  if (otdf_rule || a.given("--scale")) s.scale = parse_scale_flag(a.scale);
  if (otdf_rule || a.given("--epsilon")) s.epsilon = a.epsilon;
  if (otdf_rule || a.given("--relative-epsilon")) s.relative_epsilon = a.relative_epsilon;
  if (otdf_rule || a.given("--max-iterations")) s.max_iterations = a.max_iterations;
  if (otdf_rule || a.given("--threshold")) s.threshold = a.threshold;
  if (otdf_rule || a.given("--tau-a")) s.tau_a = a.tau_a;
  if (otdf_rule || a.given("--tau-b")) s.tau_b = a.tau_b;
  s.chunk = a.chunk;
  s.threads = a.threads;
  s.kernel_precision = parse_flag<ot::KernelPrecision>("--kernel-precision", a.kernel);
  s.validate();
  const auto mode = data::parse_next_obs(a.next_obs);
  // The output is checked before hours of solving, and never replaces an input or a file
  // that is not a score file.
  const bool replaces = check_output_file(
      a.out, {"--out", {{"--source", a.source}, {"--target", a.target}}, data::is_score_file, "score file", a.force});

  const auto source = data::load_d4rl(a.source);
  const auto target = data::load_d4rl(a.target);
  if (source.obs_dim() != target.obs_dim() || source.act_dim() != target.act_dim())
    throw DataError("source '" + a.source + "' has (obs " + std::to_string(source.obs_dim()) + ", act " +
                    std::to_string(source.act_dim()) + ") dims but target '" + a.target + "' has (obs " +
                    std::to_string(target.obs_dim()) + ", act " + std::to_string(target.act_dim()) + ")");
  const auto result = score_and_write(s, source, target, mode, a.source, a.target, a.out, a.quiet);
  if (replaces) std::fprintf(stderr, "otdf score: replaced the existing score file %s\n", a.out.c_str());
  std::fprintf(stderr, "otdf score: wrote %lld scores (%zu chunks) to %s\n", static_cast<long long>(result.score.size()),
               result.chunks.size(), a.out.c_str());
  return 0;
}

}  // namespace

Command add_score_command(CLI::App& parent) {
  auto args = std::make_shared<ScoreArgs>();
  auto* app = parent.add_subcommand(
      "score", "Score every source transition by its optimal-transport deviation to the target data");
  args->app = app;
  app->add_option("--source", args->source, "Source-domain dataset (D4RL HDF5)")->required()->check(CLI::ExistingFile);
  app->add_option("--target", args->target, "Target-domain dataset (D4RL HDF5)")->required()->check(CLI::ExistingFile);
  app->add_option("--out", args->out, "Output score file (HDF5, dataset 'cost')")->required();
  app->add_option("--cost", args->cost, "Ground cost between [s, a, s'] features")
      ->check(CLI::IsMember(enum_choices<CostKind>()))
      ->capture_default_str();
  app->add_option("--solver", args->solver, "OT solver (exact runs to optimality; unbalanced uses --tau-a/--tau-b)")
      ->check(CLI::IsMember(enum_choices<SolverKind>()))
      ->capture_default_str();
  app->add_option("--scale", args->scale, "Cost scaling before epsilon is chosen (or a positive constant)")
      ->capture_default_str();
  app->add_option("--epsilon", args->epsilon,
                  "Entropic regularization; default: ott-jax's 0.05 x mean of the scaled cost");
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
                  "s' from the file's next_observations (stored) or observations[i+1] (shifted, official target loader)")
      ->check(CLI::IsMember({"stored", "shifted"}))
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
  return {app, [args] { return run_score(*args); }};
}

}  // namespace otdf::cli
