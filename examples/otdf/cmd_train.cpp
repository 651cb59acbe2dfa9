// otdf train: OT scores (unless given), behavior-model pre-training, offline training with
// evaluation in the target and source environments, checkpoints, progress.csv, summary.json.
// --resume continues an interrupted run (kill -9 included) from its last checkpoint and ends
// bit-identical to an uninterrupted run with the same seed and thread count. SIGTERM or SIGUSR1
// during training (a scheduler's preemption or time limit) saves a checkpoint of the current
// step and exits 1; --resume continues from it, still bit-identical.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/algo/checked_scores.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/data/score_file.hpp"
#include "score_dispatch.hpp"
#include "stop_signal.hpp"
#include "trace.hpp"
#include "train_run.hpp"
#include "training.hpp"

namespace otdf::cli {

namespace {

std::string absolute(const std::string& p) { return p.empty() ? p : fs::absolute(p).lexically_normal().string(); }

// Flags override the config file, which overrides the defaults.
void apply_flags(io::TrainConfig& c, const TrainArgs& a) {
  if (!a.source.empty()) c.source = a.source;
  if (!a.target.empty()) c.target = a.target;
  if (!a.robot.empty()) c.robot = a.robot;
  if (!a.shift.empty()) c.shift = a.shift;
  if (!a.algo.empty()) c.algo = a.algo;
  if (!a.backbone.empty()) c.backbone = a.backbone;
  if (!a.scores.empty()) c.scores = a.scores;
  if (a.proportion) c.proportion = *a.proportion;
  if (a.reg_weight) c.reg_weight = *a.reg_weight;
  if (a.no_weight) c.weight = false;
  if (a.steps) c.steps = *a.steps;
  if (a.eval_every) c.eval_freq = *a.eval_every;
  if (a.eval_episodes) c.eval_episodes = *a.eval_episodes;
  if (a.seed) c.seed = *a.seed;
  if (a.threads) c.threads = *a.threads;
  if (a.vae_steps) c.vae_steps = *a.vae_steps;
  c.source = absolute(c.source);
  c.target = absolute(c.target);
  c.scores = absolute(c.scores);
}

void require_file(const std::string& path, const std::string& key, const std::string& flag) {
  if (path.empty()) throw InvalidArgument("config key '" + key + "' (" + flag + ") is required");
  require_input_file(path, "config key '" + key + "' (" + flag + ")");
}

// IQL and IQL* use no scores, filter, weights or constraint: flags that set them would be
// dropped without a word, so they are refused (the stored config says what a run used).
void refuse_ignored_flags(const TrainArgs& a, const std::string& algo) {
  algo::Algo preset{};
  if (!try_parse_enum(algo, preset) || algo::preset_needs_scores(preset)) return;  // a bad name: validate() says so
  std::string ignored;
  auto add = [&](bool given, const char* flag) {
    if (given) ignored += std::string(ignored.empty() ? "" : ", ") + flag;
  };
  add(a.proportion.has_value(), "--proportion");
  add(a.no_weight, "--no-weight");
  add(a.reg_weight.has_value(), "--reg-weight");
  add(!a.scores.empty(), "--scores");
  add(a.accept_foreign_scores, algo::accept_foreign_flag);
  if (!ignored.empty())
    throw InvalidArgument("--algo " + algo + " trains without scores, filter, weights or dataset constraint; " +
                          ignored + " would be ignored (remove them, or use --algo otdf)");
  if (!algo::preset_uses_source(preset) && !a.source.empty())
    std::fprintf(stderr, "otdf train: warning: --algo iql trains on the target data alone; --source is not read\n");
}

// What a progress line says of the last evaluation: "target score 41.37".
std::string target_score_note(double score) {
  char s[48];
  std::snprintf(s, sizeof s, "target score %.2f", score);
  return s;
}

// True when RUN_DIR's summary says the run finished: --resume then only reports it.
bool run_finished(const fs::path& run) {
  return fs::is_regular_file(run / run_files::summary) && io::read_summary(run / run_files::summary).finished;
}

// The configuration of this invocation, validated. On --resume of an existing run the stored
// config is the base and any flag that changes it is an error (except --threads, which only
// breaks bit-identity with the interrupted part, so it warns).
io::TrainConfig resolve_config(const TrainArgs& a, const fs::path& run, bool resuming) {
  io::TrainConfig base;
  if (resuming) base = io::load_run_config(run / run_files::config, nullptr);
  io::TrainConfig c = a.config.empty() ? base : io::load_config(a.config, base);
  if (!a.config_text.empty()) c = io::parse_config(a.config_text, a.config_name, c);
  refuse_ignored_flags(a, a.algo.empty() ? c.algo : a.algo);
  apply_flags(c, a);
  if (c.robot.empty()) throw InvalidArgument("config key 'robot' (--env) is required");
  if (c.shift.empty()) throw InvalidArgument("config key 'shift' (--shift) is required");
  io::validate(c);
  c = io::resolve(c);
  if (algo::preset_uses_source(parse_enum<algo::Algo>(c.algo))) require_file(c.source, "source", "--source");
  require_file(c.target, "target", "--target");
  if (!c.scores.empty()) require_file(c.scores, "scores", "--scores");
  if (resuming) {
    const io::TrainConfig stored = base;
    for (const auto& key : io::differing_keys(c, stored)) {
      if (key == "threads") {
        if (run_finished(run)) continue;  // nothing runs, so nothing differs from an uninterrupted run
        std::fprintf(stderr, "otdf train: warning: --threads %lld differs from the interrupted run's %lld; the "
                     "result is not bit-identical to an uninterrupted run\n", c.threads, stored.threads);
        continue;
      }
      throw InvalidArgument("--resume: config key '" + key + "' differs from the run in '" + run.string() +
                            "' (start a new run with another --out to change it)");
    }
  }
  return c;
}

// Creates RUN_DIR with its config.yaml and lock atomically: everything is written into a temp
// directory that is renamed at the end, so a failed setup leaves no partial run directory, and
// of two processes starting the same run only one rename succeeds. Returns the run's lock.
std::unique_ptr<RunLock> create_run_dir(const fs::path& run, const io::TrainConfig& c) {
  if (run.has_parent_path()) fs::create_directories(run.parent_path());
  detail::remove_stale_temps(run.parent_path(), run.filename().string());
  const fs::path tmp = run.string() + ".tmp." + std::to_string(::getpid());
  fs::remove_all(tmp);
  std::error_code ec;
  if (!fs::create_directory(tmp, ec)) throw IoError(system_error_message("create", tmp, ec.value()));
  try {
    auto lock = std::make_unique<RunLock>(tmp);
    io::save_config(c, tmp / run_files::config);
    fs::create_directory(tmp / run_files::checkpoints);
    if (::rename(tmp.c_str(), run.c_str()) != 0) {
      const int err = errno;
      if (err == EEXIST || err == ENOTEMPTY)
        throw Error("run directory '" + run.string() + "' was created by another process meanwhile");
      throw IoError(system_error_message("create", run, err));
    }
    return lock;
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

// What a score file must also match: the run's target data and the rule of its algo.
ot::ScoreRule score_rule(const io::TrainConfig& c) { return c.algo == "uotdf" ? ot::ScoreRule::uotdf : ot::ScoreRule::otdf; }

data::ScoreTarget scores_target(const io::TrainConfig& c, const RunData& d) {
  const auto mode = data::target_reading(data::parse_transitions_plan(c.next_obs)).mode;
  return {static_cast<std::int64_t>(data::feature_rows(d.target, mode)), d.target_hash,
          std::string(to_string(score_rule(c))), c.next_obs};
}

// OT scores of the source data: the given file (checked against the data) or
// RUN_DIR/scores.hdf5, computed with the official defaults (UOTDF's for algo uotdf) and reused
// on resume.

// `given`: the scores of --scores, loaded and checked before the run directory was made.
std::vector<double> run_scores(const io::TrainConfig& c, const RunData& d, const fs::path& run, bool quiet,
                               std::optional<std::vector<double>> given, std::string& file,
                               const std::function<void()>& between_chunks) {
  const auto plan = data::parse_transitions_plan(c.next_obs);
  const auto mode = data::source_reading(plan).mode;
  if (given) {
    file = c.scores;
    return std::move(*given);
  }
  file = (run / run_files::scores).string();
  if (fs::exists(file)) {
    try {
      return algo::load_checked_scores(file, d.source, mode, scores_target(c, d));
    } catch (const DataError& e) {
      std::fprintf(stderr, "otdf train: recomputing %s (%s)\n", file.c_str(), e.what());
    }
  }
  ScoreSettings settings = ScoreSettings::defaults(score_rule(c));
  settings.threads = static_cast<int>(c.threads);
  const auto result =
      score_and_write(settings, d.source, d.target, plan, c.source, c.target, file, quiet, serial_distribution(), between_chunks);
  return {result.score.data(), result.score.data() + result.score.size()};
}

// --resume with data that differs from what the run started on would continue old weights on
// new data: refused. The thread count behind threads 0 is in summary.json from step 0 too.
void refuse_changed_data(const fs::path& run, const io::TrainConfig& c, const RunData& d) {
  const auto summary = refuse_changed_run_data(run, c, d, "--resume", "restore that file, or start a new run with another --out");
  if (!summary) return;
  const io::RunSummary& s = *summary;
  const long long now = resolve_threads(static_cast<int>(c.threads));
  if (c.threads == 0 && !s.finished && s.threads > 0 && s.threads != now)  // an explicit change warns in resolve_config
    std::fprintf(stderr, "otdf train: warning: the run started with %lld threads, this process has %lld (threads %lld); "
                 "the result is not bit-identical to an uninterrupted run\n", s.threads, now, c.threads);
}

// A run whose checkpoints are all gone (deleted, unreadable) but whose log goes past step 0
// is not restarted from scratch over its own history: that would truncate progress.csv.
void refuse_restart_over_progress(const fs::path& run) {
  const fs::path log = run / run_files::progress;
  if (fs::exists(log)) {
    const auto table = io::read_csv(log);
    const auto steps = table.rows.empty() ? std::vector<double>{} : table.numbers("step");
    if (!steps.empty() && steps.back() > 0)
      throw DataError("'" + run.string() + "' has progress up to step " + io::format_number(steps.back()) +
                      " but no loadable checkpoint in " + run_files::checkpoints +
                      "/; nothing was changed (start a new run with another --out)");
  }
  fs::create_directories(run / run_files::checkpoints);
}

// The final scores of the last logged evaluation (what summary.json said before it was lost).
void restore_final_scores(io::RunSummary& s, const io::CsvTable& t) {
  s.steps = static_cast<long long>(t.numbers("step").back());
  s.final_target_score = t.numbers("target_score").back();
  s.final_source_score = t.numbers("source_score").back();
  s.final_target_return = t.numbers("target_return").back();
  s.final_source_return = t.numbers("source_return").back();
  s.wall_time_s = t.numbers("wall_s").back();
  const double train_s = t.numbers("train_s").back();
  s.steps_per_second = train_s > 0 ? static_cast<double>(s.steps) / train_s : io::RunSummary::nan;
}

// Running means of the step losses between two evaluations. A loss a step did not compute
// (NaN: TD3+BC's actor losses and constraint on steps without an actor update) is left out of
// its mean, which is then over the steps that did.
struct LossMeans {
  double sum[9] = {};
  long long count[9] = {};
  long long n = 0;
  void add(const algo::StepStats& s) {
    const double v[9] = {s.losses.q,       s.losses.v,          s.losses.actor,  s.losses.actor_extra,
                         s.losses.alpha,   s.losses.alpha_loss, s.losses.cql_penalty, s.losses.mean_q,
                         s.mean_log_prob};
    for (int k = 0; k < 9; ++k)
      if (!std::isnan(v[k])) {
        sum[k] += v[k];
        ++count[k];
      }
    sum_kept += static_cast<double>(s.source_kept);
    ++n;
  }
  double sum_kept = 0;
  [[nodiscard]] double mean(int k) const {
    return count[k] ? sum[k] / static_cast<double>(count[k]) : io::RunSummary::nan;
  }
  [[nodiscard]] double kept() const { return n ? sum_kept / static_cast<double>(n) : io::RunSummary::nan; }
  // A checkpoint between two evaluations carries the sums, so a run stopped there logs the
  // same next row as an uninterrupted one. Absent (evaluation checkpoints): empty.
  void save(nn::Checkpoint& ck) const {
    double v[10];
    std::copy(sum, sum + 9, v);
    v[9] = sum_kept;
    ck.put("train.loss_sums", v, nn::Shape{10});
    ck.put_scalar("train.loss_count", static_cast<std::int64_t>(n));
    double c[9];
    std::copy(count, count + 9, c);
    ck.put("train.loss_counts", c, nn::Shape{9});
  }
  void load(const nn::Checkpoint& ck) {
    *this = {};
    if (!ck.contains("train.loss_sums")) return;
    double v[10];
    ck.get("train.loss_sums", v, nn::Shape{10});
    std::copy(v, v + 9, sum);
    sum_kept = v[9];
    n = ck.get_scalar<std::int64_t>("train.loss_count");
    // Checkpoints before the per-loss counts: every step counted for every loss.
    if (!ck.contains("train.loss_counts")) {
      std::fill(count, count + 9, n);
      return;
    }
    double c[9];
    ck.get("train.loss_counts", c, nn::Shape{9});
    for (int k = 0; k < 9; ++k) count[k] = static_cast<long long>(c[k]);
  }
};

// --json: the run's summary.json content on stdout, plus whether this call trained.
void print_json_result(const io::RunSummary& s, bool already_finished) {
  io::json j = io::to_json(s);
  j["already_finished"] = already_finished;
  std::printf("%s\n", io::json_text(j).c_str());
}

// A stop by signal (run_train's StopSignals): the run directory stays for --resume.
struct Stopped : Error {
  using Error::Error;
};

// A stop that came before the training loop: nothing new to save, so stop now rather than
// after the phase.
void stop_if_requested(const char* phase) {
  if (const int sig = StopSignals::received())
    throw Stopped("stopped by " + StopSignals::name(sig) + " during " + phase +
                "; nothing new to save: continue with --resume (from the last checkpoint, if any)");
}

template <class Agent>
int train_agent(const io::TrainConfig& c, const RunData& d, std::vector<double> scores, const fs::path& run,
                io::RunSummary summary, const TrainArgs& a, TrainTrace* trace) {
  const bool quiet = a.quiet;
  auto check_interrupt = [&a] {
    if (a.check_interrupt) a.check_interrupt();
  };
  using Clock = std::chrono::steady_clock;
  const auto t_start = Clock::now();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  Agent agent(d.source, d.target, std::move(scores), agent_config<Agent>(c), c.seed);  // the rule says what is read

  // Resume from the newest checkpoint that loads.
  long long start = -1;
  LossMeans losses;
  bool loaded_in_part = false;  // a checkpoint that read but failed inside agent.load
  for (const auto& [step, path] : list_checkpoints(run)) {
    std::optional<nn::Checkpoint> ck;
    try {
      ck = nn::Checkpoint::load(path);
      agent.load(*ck);
      losses.load(*ck);
      start = step;
      break;
    } catch (const Error& e) {
      loaded_in_part = loaded_in_part || ck.has_value();
      std::fprintf(stderr, "otdf train: skipping checkpoint %s (%s)\n", path.c_str(), e.what());
    }
  }
  // A fresh start from an agent that a failed load left half overwritten would not be the run's
  // start; checkpoints that read but do not fit (another otdf version) are the user's to move.
  if (start < 0 && loaded_in_part)
    throw DataError("no checkpoint in '" + (run / run_files::checkpoints).string() +
                    "' loads into this agent (written by another version or configuration?); move them away to "
                    "start the run over");
  if (start < 0) refuse_restart_over_progress(run);
  double wall_before = 0, train_before = 0;
  io::CsvLog log(run / run_files::progress, progress_columns(), start);
  if (start >= 0) {
    const auto table = io::read_csv(log.path());
    if (!table.rows.empty()) {
      wall_before = table.numbers("wall_s").back();
      train_before = table.numbers("train_s").back();
      restore_final_scores(summary, table);  // summary.json may be gone
    }
    const auto steps = table.numbers("step"), target = table.numbers("target_score");
    for (std::size_t i = 0; i < steps.size(); ++i)  // best score so far, from the kept rows
      if (std::isfinite(target[i]) && !(summary.best_target_score >= target[i])) {  // NaN: no best
        summary.best_target_score = target[i];
        summary.best_step = static_cast<long long>(steps[i]);
      }
    std::fprintf(stderr, "otdf train: resuming %s from step %lld\n", run.c_str(), start);
  }

  constexpr bool traceable = std::is_same_v<typename Agent::Backbone, rl::IQL<float>>;
  if constexpr (traceable) {
    if (trace && start >= 0)
      throw InvalidArgument("--trace records a new run (trained from step 0, traced after --trace-from), but '" +
                            run.string() + "' has a checkpoint at step " + std::to_string(start));
    if (trace) {
      trace->record_attributes(agent, c);
      if (trace->from() == 0) trace->snapshot(agent, "init", true, true);  // else after step --trace-from
    }
  } else if (trace) {
    throw InvalidArgument("--trace needs backbone iql (the official OTDF code's backbone)");
  }

  double train_s = train_before;
  long long interval_steps = 0;
  double interval_s = 0;
  auto write_checkpoint = [&](long long step, const LossMeans& interval) {
    nn::Checkpoint ck;
    agent.save(ck);
    if (const std::string bad = first_non_finite_tensor(ck); !bad.empty())
      throw Error("training diverged by step " + std::to_string(step) + ": '" + bad +
                  "' holds non-finite values; the last finite checkpoint is kept in " +
                  (run / run_files::checkpoints).string());
    interval.save(ck);  // after the check: losses a backbone does not have are NaN by design
    ck.save(checkpoint_path(run, step));
    prune_checkpoints(run);
  };
  auto evaluate_and_save = [&](long long step) {
    const Evaluation e = evaluate_agent(agent, c, c.eval_episodes, !quiet);
    const double wall = wall_before + since(t_start);
    std::vector<std::string> row = {io::format_number(step)};
    for (int k = 0; k < 9; ++k) row.push_back(io::format_number(losses.mean(k)));
    row.push_back(io::format_number(losses.kept()));
    for (const auto& de : {e.target, e.source}) {
      row.push_back(io::format_number(de.mean_return));
      row.push_back(io::format_number(de.std_return));
      row.push_back(io::format_number(de.score));
    }
    row.push_back(io::format_number(wall));
    row.push_back(io::format_number(train_s));
    row.push_back(io::format_number(interval_s > 0 ? static_cast<double>(interval_steps) / interval_s : 0.0));
    // Log row first, checkpoint second: after a crash between the two, --resume starts from
    // the previous checkpoint, drops this row and writes it again identically.
    log.append(row);
    write_checkpoint(step, LossMeans{});

    summary.steps = step;
    summary.final_target_score = e.target.score;
    summary.final_source_score = e.source.score;
    summary.final_target_return = e.target.mean_return;
    summary.final_source_return = e.source.mean_return;
    if (std::isfinite(e.target.score) && !(summary.best_target_score >= e.target.score)) {
      summary.best_target_score = e.target.score;
      summary.best_step = step;
    }
    summary.wall_time_s = wall;
    summary.steps_per_second = train_s > 0 ? static_cast<double>(step) / train_s : io::RunSummary::nan;
    summary.finished = step >= c.steps;
    io::write_summary(summary, run / run_files::summary);
    if (!quiet)
      std::fprintf(stderr, "otdf train: step %lld  target score %.2f (return %.1f)  source score %.2f\n", step,
                   e.target.score, e.target.mean_return, e.source.score);
    losses = {};
    interval_steps = 0;
    interval_s = 0;
  };

  if (start < 0) {
    if (agent.constrained() && c.vae_steps > 0) {
      Progress p("behavior pre-training", c.vae_steps, !quiet);
      std::function<void(long long, double)> on_step;
      if constexpr (traceable)
        if (trace) on_step = [&](long long t, double loss) { trace->on_pretrain_step(agent, t, loss); };
      agent.pretrain_behavior(
          [&](long long done, long long) {
            check_interrupt();
            stop_if_requested("behavior pre-training");
            p.update(done);
          },
          on_step);
      p.finish();
    }
    if constexpr (traceable)
      if (trace && trace->from() == 0 && agent.constrained()) trace->snapshot(agent, "train_init", false, true);
    evaluate_and_save(0);
    start = 0;
  }

  Progress progress("train", c.steps - start, !quiet && start < c.steps);
  auto t_interval = Clock::now();
  for (long long step = start + 1; step <= c.steps; ++step) {
    check_interrupt();
    const algo::StepStats st = agent.train_step();
    if (const auto bad = non_finite_loss(st))
      throw Error("training diverged at step " + std::to_string(step) + ": " + bad->name + " is " +
                  io::format_number(bad->value) + "; the last finite checkpoint is kept in " +
                  (run / run_files::checkpoints).string() + " (check the datasets and scores for extreme values)");
    losses.add(st);
    if constexpr (traceable)
      if (trace && step <= trace->last_step()) {
        trace->on_train_step(agent, step, st);
        if (step == trace->last_step()) {
          trace->write();
          if (!quiet) std::fprintf(stderr, "otdf train: wrote the trace of steps %lld-%lld\n", trace->from() + 1, step);
        }
      }
    if (step % c.eval_freq == 0 || step == c.steps) {
      const double dt = since(t_interval);
      train_s += dt;
      interval_s = dt;
      interval_steps = losses.n;
      evaluate_and_save(step);
      progress.update(step - start, target_score_note(summary.final_target_score));
      t_interval = Clock::now();
    } else if (step % 50 == 0) {
      progress.update(step - start);
    }
    if (const int sig = StopSignals::received(); sig && step < c.steps) {
      if (step % c.eval_freq != 0) write_checkpoint(step, losses);
      throw Stopped("stopped by " + StopSignals::name(sig) + " at step " + std::to_string(step) + " of " +
                  std::to_string(c.steps) + " with a checkpoint in " + (run / run_files::checkpoints).string() +
                  "; continue with --resume");
    }
  }
  progress.finish();
  summary.finished = true;
  summary.steps = c.steps;
  io::write_summary(summary, run / run_files::summary);
  if (a.json) print_json_result(summary, false);
  else if (a.print_result)
    std::printf("%s: %s seed %llu, %lld steps, final normalized target score %.2f (best %.2f at step %lld), "
                "%.1f steps/s\n",
                run.c_str(), c.algo.c_str(), static_cast<unsigned long long>(c.seed), c.steps,
                summary.final_target_score, summary.best_target_score, summary.best_step, summary.steps_per_second);
  return 0;
}

}  // namespace

int run_train(const TrainArgs& a) {
  if (a.out.empty()) throw InvalidArgument("--out RUN_DIR is required");
  const fs::path run = fs::absolute(a.out).lexically_normal();
  const bool has_run = fs::is_regular_file(run / run_files::config);
  if (fs::exists(run) && !a.resume)
    throw InvalidArgument("run directory '" + run.string() + "' exists (use --resume to continue it)");
  if (fs::exists(run) && !has_run)
    throw InvalidArgument("'" + run.string() + "' exists but is not a run directory (no " + run_files::config + ")");
  const bool resuming = a.resume && has_run;
  const io::TrainConfig c = resolve_config(a, run, resuming);
  std::unique_ptr<TrainTrace> trace;
  if (!a.trace.empty() || a.trace_steps || a.trace_from) {
    if (a.trace.empty()) throw InvalidArgument(std::string(a.trace_steps ? "--trace-steps" : "--trace-from") + " needs --trace FILE");
    const long long k = a.trace_steps.value_or(20), from = a.trace_from.value_or(0);
    if (k < 1 || k > c.steps)
      throw InvalidArgument("--trace-steps must be in [1, steps = " + std::to_string(c.steps) + "], got " + std::to_string(k));
    if (from < 0 || from + k > c.steps)
      throw InvalidArgument("--trace-from + --trace-steps must be at most steps = " + std::to_string(c.steps) + ", got " +
                            std::to_string(from) + " + " + std::to_string(k));
    if (const auto preset = parse_enum<algo::Algo>(c.algo); preset != algo::Algo::otdf && preset != algo::Algo::iql_star)
      throw InvalidArgument("--trace supports algo otdf and iql-star (what the official OTDF code runs), got '" + c.algo + "'");
    if (c.backbone != "iql") throw InvalidArgument("--trace needs backbone iql (the official OTDF code's backbone)");
    if (resuming)
      throw InvalidArgument("--trace records a new run (trained from step 0, traced after --trace-from); '" +
                            run.string() + "' exists");
    const fs::path tp = fs::absolute(a.trace);
    if (!fs::is_directory(tp.parent_path()))
      throw InvalidArgument("--trace: directory '" + tp.parent_path().string() + "' does not exist");
    trace = std::make_unique<TrainTrace>(tp, k, from);
  }

  if (resuming && fs::exists(run / run_files::summary)) {
    const auto s = io::read_summary(run / run_files::summary);
    if (s.finished && s.steps >= c.steps) {
      if (a.json) {
        print_json_result(s, true);
        return 0;
      }
      if (a.print_result)
        std::printf("%s: already finished (%s seed %llu, %lld steps, final normalized target score %.2f)\n",
                    run.c_str(), s.algo.c_str(), static_cast<unsigned long long>(s.seed), s.steps, s.final_target_score);
      return 0;
    }
  }
  const ThreadScope threads(static_cast<int>(c.threads));
  // SIGTERM (preemption, scancel, otdf sweep's stop) and SIGUSR1 (Slurm's --signal before the
  // time limit) ask for a stop from here on: in the training loop it saves a checkpoint;
  // before it, the phase in progress ends the process cleanly (never a kill mid-write).
  const StopSignals stop({SIGTERM, SIGUSR1});
  const RunData d = load_run_data(c);
  if (resuming) refuse_changed_data(run, c, d);
  // Refuse a score file from other data before anything is created.
  std::optional<std::vector<double>> given_scores;
  if (!c.scores.empty())
    given_scores = algo::load_training_scores(c.scores, d.source, data::source_reading(data::parse_transitions_plan(c.next_obs)).mode, a.accept_foreign_scores,
                                     [](const std::string& m) { std::fprintf(stderr, "otdf train: warning: %s\n", m.c_str()); },
                                     scores_target(c, d));
  // One process per run for its whole lifetime; a new run is published with its lock held.
  const std::unique_ptr<RunLock> lock = resuming ? std::make_unique<RunLock>(run) : create_run_dir(run, c);

  io::RunSummary summary;
  summary.run_dir = run.string();
  summary.algo = c.algo;
  summary.backbone = c.backbone;
  summary.robot = c.robot;
  summary.shift = c.shift;
  summary.seed = c.seed;
  summary.run_steps = c.steps;
  summary.max_step = c.max_step;
  summary.threads = resolve_threads(static_cast<int>(c.threads));
  summary.eval_episodes = c.eval_episodes;
  summary.source_file = c.source;
  summary.target_file = c.target;
  summary.source_hash = d.source_hash;
  summary.target_hash = d.target_hash;

  // The caller's interrupt check (Python: KeyboardInterrupt), noted when it fires.
  bool interrupted = false;
  TrainArgs args = a;
  args.check_interrupt = [&a, &interrupted] {
    if (!a.check_interrupt) return;
    try {
      a.check_interrupt();
    } catch (...) {
      interrupted = true;
      throw;
    }
  };
  try {
    std::vector<double> scores;
    if (c.algo == "otdf" || c.algo == "uotdf")
      scores = run_scores(c, d, run, a.quiet, std::move(given_scores), summary.scores_file, [&args] {
        if (args.check_interrupt) args.check_interrupt();  // Python's Ctrl-C
        stop_if_requested("scoring");                      // SIGTERM / SIGUSR1 between chunks
      });
    stop_if_requested("data loading and scoring");
    return with_agent_type(c, [&](auto type) {
      using Agent = typename decltype(type)::type;
      return train_agent<Agent>(c, d, std::move(scores), run, summary, args, trace.get());
    });
  } catch (const Stopped&) {
    throw;  // kept for --resume (with its scores, if computed)
  } catch (...) {
    // A new run that failed before its first checkpoint (bad scores, disk full, zero-norm
    // rows, ...) leaves nothing behind: the directory was made by this process alone. One
    // that was interrupted (Python's KeyboardInterrupt) stays for --resume, like a stop.
    if (!resuming && !interrupted && list_checkpoints(run).empty()) {
      std::error_code ec;
      fs::remove_all(run, ec);
    }
    throw;
  }
}

Command add_train_command(CLI::App& parent) {
  auto a = std::make_shared<TrainArgs>();
  auto* app = parent.add_subcommand("train", "Train an offline cross-domain agent (OTDF, UOTDF, IQL, IQL*)");
  app->add_option("--source", a->source, "Source-domain dataset (D4RL HDF5, or .npz with D4RL keys)");
  app->add_option("--target", a->target, "Target-domain dataset (D4RL HDF5, or .npz with D4RL keys)");
  app->add_option("--env", a->robot, "Robot (config key robot)")->check(CLI::IsMember(enum_choices<env::Robot>()));
  app->add_option("--shift", a->shift, "Target-domain shift (config key shift)")->check(CLI::IsMember(choices(env::shift_names)));
  app->add_option("--out", a->out, "Run directory (created; must not exist unless --resume)")->required();
  app->add_option("--algo", a->algo, "Algorithm")->check(CLI::IsMember(enum_choices<algo::Algo>()))->default_str("otdf");
  app->add_option("--backbone", a->backbone, "Offline RL backbone")
      ->check(CLI::IsMember(enum_choices<algo::Backbone>()))
      ->default_str("iql");
  app->add_option("--scores", a->scores, "OT score file from `otdf score`: HDF5, .npz or .npy")
      ->default_str("computed into RUN_DIR/scores.hdf5");
  app->add_flag(algo::accept_foreign_flag, a->accept_foreign_scores,
                "Accept a --scores file without otdf's provenance (official make_otdf_cost.py output, a .npy): only its "
                "row count is checked");
  app->add_option("--proportion", a->proportion, "Kept fraction xi of each source batch")->default_str("0.8");
  app->add_flag("--no-weight", a->no_weight, "No exp(score) weights on the kept source samples");
  app->add_option("--reg-weight", a->reg_weight, "Dataset-constraint weight")
      ->default_str("0.1 HalfCheetah kinematic, else 0.5");
  app->add_option("--steps", a->steps, "Gradient steps of the run (config key steps; the LR horizon is max_step)")
      ->check(integer_in(1LL))
      ->default_str("1000000");
  app->add_option("--eval-every", a->eval_every, "Evaluate and checkpoint every N steps (eval_freq)")
      ->check(integer_in(1LL))
      ->default_str("10000");
  app->add_option("--eval-episodes", a->eval_episodes, "Episodes per evaluation and domain")
      ->check(integer_in(1LL, 100000LL))
      ->default_str("10");
  app->add_option("--vae-steps", a->vae_steps, "Behavior-model pre-training steps (vae_steps)")
      ->check(integer_in(0LL))
      ->default_str("10000");
  app->add_option("--seed", a->seed, "Seed")->check(seed_value())->default_str("0");
  app->add_option("--config", a->config,
                  "YAML config (official OTDF key names; an official config/otdf/*.yaml gives robot and shift from "
                  "env:); flags override it");
  app->add_flag("--resume", a->resume, "Continue RUN_DIR from its last checkpoint (or start it)");
  app->add_option("--threads", a->threads, "Threads (0 = all)")->check(thread_count())->default_str("0");
  app->add_flag("--quiet", a->quiet, "No progress output");
  app->add_flag("--json", a->json, "Print the final summary (summary.json) as one JSON document on stdout");
  app->add_option("--trace", a->trace,
                  "Write an HDF5 trace of --trace-steps steps (weights, batches, noise, losses) for "
                  "tests/reference/check_official.py");
  app->add_option("--trace-steps", a->trace_steps, "Training (and pre-training) steps the trace records")
      ->check(integer_in(1LL))
      ->default_str("20");
  app->add_option("--trace-from", a->trace_from,
                  "Training steps before the trace starts (> 0: it starts from the weights and optimizer state "
                  "after them, without pre-training)")
      ->check(integer_in(0LL))
      ->default_str("0");
  return {app, [a] { return run_train(*a); }};
}

}  // namespace otdf::cli
