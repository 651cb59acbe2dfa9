// otdf score: OT deviation scores of every source transition against the target data.
// Defaults reproduce the official make_otdf_cost.py (cosine cost, max_cost scaling, ott's
// default epsilon, 100 Sinkhorn iterations, threshold 1e-9, chunks of 10000 rows), in double.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/data/score_file.hpp"
#include "otdf/ot/scores.hpp"

namespace otdf::cli {

namespace {

struct ScoreArgs {
  std::string source, target, out;
  std::string cost = "cosine", solver = "sinkhorn", scale = "max_cost", next_obs = "stored", rule = "otdf";
  std::string kernel = "double";
  std::optional<double> epsilon;
  bool relative_epsilon = false;
  int max_iterations = 100;
  double threshold = 1e-9;
  double tau_a = 1.0, tau_b = 1.0;
  long long chunk = 10000;
  int threads = 0;
  bool quiet = false;
  CLI::App* app = nullptr;  // to tell flags given on the command line from defaults
  [[nodiscard]] bool given(const char* flag) const { return app->count(flag) > 0; }
};

int run_score(const ScoreArgs& a) {
  // --rule picks the defaults (otdf: the official make_otdf_cost.py; uotdf: UOTDF's);
  // flags given explicitly override them.
  const auto rule = ot::parse_score_rule(a.rule);
  ot::ScoreOptions opt = rule == ot::ScoreRule::uotdf ? ot::ScoreOptions::uotdf_defaults() : ot::ScoreOptions{};
  const bool otdf_rule = rule == ot::ScoreRule::otdf;
  if (otdf_rule || a.given("--cost")) opt.cost = ot::parse_cost_kind(a.cost);
  if (otdf_rule || a.given("--solver")) opt.solver = ot::parse_solver_kind(a.solver);
  if (otdf_rule || a.given("--scale")) opt.scale = ot::parse_scale(a.scale);
  if (otdf_rule || a.given("--epsilon")) opt.epsilon = a.epsilon;
  if (otdf_rule || a.given("--relative-epsilon")) opt.relative_epsilon = a.relative_epsilon;
  if (otdf_rule || a.given("--max-iterations")) opt.max_iterations = a.max_iterations;
  if (otdf_rule || a.given("--threshold")) opt.threshold = a.threshold;
  if (otdf_rule || a.given("--tau-a")) opt.tau_a = a.tau_a;
  if (otdf_rule || a.given("--tau-b")) opt.tau_b = a.tau_b;
  opt.chunk = a.chunk;
  opt.threads = a.threads;
  opt.kernel_precision = a.kernel == "float" ? ot::KernelPrecision::single : ot::KernelPrecision::scalar;
  opt.validate();
  const auto mode = data::parse_next_obs(a.next_obs);

  const auto source = data::load_d4rl(a.source);
  const auto target = data::load_d4rl(a.target);
  // UOTDF masks the Ant's features to its first 13 dims (its 111-dim observation is mostly
  // contact forces); every other robot keeps the first half of [s, a, s'].
  if (rule == ot::ScoreRule::uotdf && source.obs_dim() == 111) opt.mask_dims = 13;
  if (source.obs_dim() != target.obs_dim() || source.act_dim() != target.act_dim())
    throw DataError("source '" + a.source + "' has (obs " + std::to_string(source.obs_dim()) + ", act " +
                    std::to_string(source.act_dim()) + ") dims but target '" + a.target + "' has (obs " +
                    std::to_string(target.obs_dim()) + ", act " + std::to_string(target.act_dim()) + ")");
  const auto xs = data::transition_features(source, mode);
  const auto xt = data::transition_features(target, mode);

  Progress progress("score", static_cast<long long>(xs.rows()), !a.quiet);
  const auto result = ot::deviation_scores(xs, xt, opt, [&](long long rows_done) { progress.update(rows_done); });
  progress.finish();

  data::ScoreFile file;
  file.cost = result.score;
  file.chunks = result.chunks;
  file.settings = opt.describe();
  file.settings["next_obs"] = std::string(data::to_string(mode));
  file.settings["source_file"] = a.source;
  file.settings["target_file"] = a.target;
  file.source_rows = xs.rows();
  file.target_rows = xt.rows();
  file.source_hash = data::feature_hash(xs);
  file.target_hash = data::feature_hash(xt);
  data::write_score_file(file, a.out);
  std::fprintf(stderr, "otdf score: wrote %lld scores (%zu chunks) to %s\n", static_cast<long long>(xs.rows()),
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
      ->check(CLI::IsMember({"cosine", "sqeuclidean", "euclidean"}))
      ->capture_default_str();
  app->add_option("--solver", args->solver, "OT solver (exact runs to optimality; unbalanced uses --tau-a/--tau-b)")
      ->check(CLI::IsMember({"sinkhorn", "unbalanced", "exact"}))
      ->capture_default_str();
  app->add_option("--scale", args->scale, "Cost scaling before epsilon is chosen (or a positive constant)")
      ->capture_default_str();
  app->add_option("--epsilon", args->epsilon,
                  "Entropic regularization; default: ott-jax's 0.05 x mean of the scaled cost");
  app->add_flag("--relative-epsilon", args->relative_epsilon,
                "Interpret --epsilon relative to the mean of the scaled cost");
  app->add_option("--max-iterations", args->max_iterations, "Sinkhorn iterations at most")->capture_default_str();
  app->add_option("--threshold", args->threshold, "Sinkhorn stops when the L1 marginal error is below this")
      ->capture_default_str();
  app->add_option("--tau-a", args->tau_a, "Source marginal relaxation (ott-jax tau; 1 = balanced)")->capture_default_str();
  app->add_option("--tau-b", args->tau_b, "Target marginal relaxation (ott-jax tau; 1 = balanced)")->capture_default_str();
  app->add_option("--chunk", args->chunk,
                  "Source rows per OT solve against the whole target (0 = one global solve)")
      ->capture_default_str();
  app->add_option("--next-obs", args->next_obs,
                  "s' from the file's next_observations (stored) or observations[i+1] (shifted, official target loader)")
      ->check(CLI::IsMember({"stored", "shifted"}))
      ->capture_default_str();
  app->add_option("--rule", args->rule,
                  "Scoring rule: otdf (-sum_j P_ij C_ij) or uotdf (plan row marginal / mean; sets UOTDF's defaults)")
      ->check(CLI::IsMember({"otdf", "uotdf"}))
      ->capture_default_str();
  app->add_option("--kernel-precision", args->kernel,
                  "Storage of the Sinkhorn kernel exp(-C/eps): double, or float (half the memory traffic)")
      ->check(CLI::IsMember({"double", "float"}))
      ->capture_default_str();
  app->add_option("--threads", args->threads, "Threads (0 = all)")->capture_default_str();
  app->add_flag("--quiet", args->quiet, "No progress output");
  return {app, [args] { return run_score(*args); }};
}

}  // namespace otdf::cli
