// otdf sweep PLAN: the cells of a sweep plan (sweep_plan.hpp), each an ordinary `otdf train`
// run directory, run on this machine (--local -j N, the default) or as a Slurm job array
// (--slurm); --status shows each cell's progress from its run directory, --finished lists
// the finished ones (for `otdf plot`). Every mode is resumable: a finished run is skipped, an
// interrupted one continues with `otdf train --resume` from its last checkpoint.
//
// OUT/.sweep/ holds what the sweep writes besides the runs:
//   cells/<cell>.yaml   the cell's complete train config (`otdf train --config`)
//   logs/<cell>.log     the output of the cell's train processes (appended per attempt)
//   job.sh              the Slurm array script (--slurm)
#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/core/atomic_file.hpp"
#include "otdf/io/csv.hpp"
#include "otdf/io/json.hpp"
#include "run_files.hpp"
#include "stop_signal.hpp"
#include "sweep_plan.hpp"

extern char** environ;

namespace otdf::cli {

namespace {

struct SweepArgs {
  std::string plan;
  bool local = false, slurm = false, dry_run = false, status = false, finished = false, quiet = false;
  long long jobs = 1;
};

fs::path sweep_dir(const SweepPlan& p) { return p.out / ".sweep"; }
fs::path cell_config(const SweepPlan& p, const SweepCell& c) { return sweep_dir(p) / "cells" / (c.name + ".yaml"); }
fs::path cell_log(const SweepPlan& p, const SweepCell& c) { return sweep_dir(p) / "logs" / (c.name + ".log"); }
fs::path run_dir(const SweepPlan& p, const SweepCell& c) { return p.out / c.name; }

// ---- the state of a cell, from its run directory --------------------------------------------
enum class CellState { pending, partial, finished, differs, unreadable };

struct CellProgress {
  CellState state = CellState::pending;
  long long step = -1;           // last logged evaluation step
  double target_score = io::RunSummary::nan;
  std::string problem;           // why it is unreadable
};

// Keys of the run's config.yaml that differ from the cell's (resolved) config, as `otdf train
// --resume` compares them; threads aside (they change no result of a finished run).
std::vector<std::string> keys_off_plan(const fs::path& run, const io::TrainConfig& c) {
  if (!fs::is_regular_file(run / run_files::config)) return {};
  std::vector<std::string> keys = io::differing_keys(io::resolve(c), io::load_run_config(run / run_files::config, nullptr));
  std::erase(keys, "threads");
  return keys;
}

CellProgress read_progress(const fs::path& run, const io::TrainConfig& c) {
  CellProgress p;
  if (!fs::exists(run)) return p;
  try {
    if (const auto keys = keys_off_plan(run, c); !keys.empty()) {
      // A plan edited after the run started: the run is not this cell's, finished or not.
      p.state = CellState::differs;
      p.problem = "its config.yaml differs from the plan in";
      for (std::size_t k = 0; k < keys.size(); ++k) p.problem += (k ? ", '" : " '") + keys[k] + "'";
      p.problem += " (restore the plan, or move the run directory away to run the cell anew)";
      return p;
    }
    if (fs::is_regular_file(run / run_files::summary)) {
      const auto s = io::read_summary(run / run_files::summary);
      p.step = s.steps;
      p.target_score = s.final_target_score;
      if (s.finished && s.steps >= c.steps) {
        p.state = CellState::finished;
        return p;
      }
    }
    p.state = CellState::partial;
    if (fs::is_regular_file(run / run_files::progress)) {
      const auto t = io::read_csv(run / run_files::progress);
      if (!t.rows.empty()) {
        p.step = static_cast<long long>(t.numbers("step").back());
        p.target_score = t.numbers("target_score").back();
      }
    }
  } catch (const std::exception& e) {
    p.state = CellState::unreadable;
    p.problem = e.what();
  }
  return p;
}

const char* state_name(CellState s) {
  switch (s) {
    case CellState::pending: return "pending";
    case CellState::partial: return "partial";
    case CellState::finished: return "finished";
    case CellState::differs: return "differs";
    case CellState::unreadable: return "unreadable";
  }
  return "?";
}

// ---- preparing the sweep directory -------------------------------------------------------------
// The data files must exist before anything is started (a typo is found now, not per cell).
void check_inputs(const SweepPlan& plan) {
  for (const auto& cell : plan.cells) {
    const io::TrainConfig r = io::resolve(cell.config);
    const std::string at = "plan '" + plan.file.string() + "' cell '" + cell.name + "': key ";
    if (!r.source.empty()) require_input_file(r.source, at + "'source'");
    require_input_file(r.target, at + "'target'");
    if (!r.scores.empty()) require_input_file(r.scores, at + "'scores'");
  }
}

// Writes OUT/.sweep/cells/*.yaml from the plan (every time: the plan is what counts; a run
// whose stored config differs is refused by `otdf train --resume` and reported as failed).
void write_cell_configs(const SweepPlan& plan) {
  fs::create_directories(sweep_dir(plan) / "cells");
  fs::create_directories(sweep_dir(plan) / "logs");
  for (const auto& cell : plan.cells) write_file_atomically(cell_config(plan, cell), io::to_yaml(cell.config));
}

std::string self_exe() { return fs::read_symlink("/proc/self/exe").string(); }

std::vector<std::string> train_argv(const std::string& exe, const SweepPlan& plan, const SweepCell& cell) {
  return {exe, "train", "--resume", "--quiet", "--config", cell_config(plan, cell).string(), "--out",
          run_dir(plan, cell).string()};
}

// The cells still to run (every one not finished), from one look at the run directories. A
// run made from an earlier version of the plan is neither resumed nor counted as finished:
// refused before anything starts (otdf train --resume would refuse it cell by cell).
std::vector<std::size_t> cells_to_run(const SweepPlan& plan) {
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < plan.cells.size(); ++i) {
    const SweepCell& cell = plan.cells[i];
    const CellProgress p = read_progress(run_dir(plan, cell), cell.config);
    if (p.state == CellState::differs)
      throw InvalidArgument("plan '" + plan.file.string() + "' cell '" + cell.name + "': the run in '" +
                            run_dir(plan, cell).string() + "' was made with other settings: " + p.problem);
    if (p.state != CellState::finished) todo.push_back(i);
  }
  return todo;
}

// ---- child processes -----------------------------------------------------------------------
// posix_spawn (posix_spawnp: found in PATH) of argv with the file actions `fa` (destroyed),
// in a process group of its own if `own_group`.
pid_t spawn(const std::vector<std::string>& argv, posix_spawn_file_actions_t& fa, bool search_path,
            bool own_group, const std::string& hint = "") {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  if (own_group) {
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attr, 0);
  }
  pid_t pid = 0;
  const int err = search_path ? ::posix_spawnp(&pid, args[0], &fa, &attr, args.data(), environ)
                              : ::posix_spawn(&pid, args[0], &fa, &attr, args.data(), environ);
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&fa);
  if (err != 0) throw IoError(system_error_message("run", argv[0], err) + hint);
  return pid;
}

// argv with stdin from /dev/null and stdout + stderr appended to `log`. Its own process group
// keeps a terminal's Ctrl-C (SIGINT to the foreground group) from killing it mid-interval: the
// sweep receives it and passes SIGTERM on, which train answers with a checkpoint.
pid_t spawn_logged(const std::vector<std::string>& argv, const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  return spawn(argv, fa, false, true);
}

// Runs argv (found in PATH) and returns its exit status; its stdout goes to `out`.
int run_capture(const std::vector<std::string>& argv, std::string& out, const std::string& hint) {
  int fds[2];
  if (::pipe(fds) != 0) throw IoError(system_error_message("create a pipe for", argv[0], errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  pid_t pid = 0;
  try {
    pid = spawn(argv, fa, true, false, hint);
  } catch (...) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw;
  }
  ::close(fds[1]);
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// ---- --local --------------------------------------------------------------------------------

std::string last_line(const fs::path& file) {
  std::string text;
  try {
    text = io::read_config_text(file);
  } catch (const std::exception& e) {
    return std::string("(no log: ") + e.what() + ")";
  }
  std::size_t end = text.find_last_not_of("\n ");
  if (end == std::string::npos) return {};
  const std::size_t begin = text.rfind('\n', end);
  return text.substr(begin == std::string::npos ? 0 : begin + 1, end - (begin == std::string::npos ? 0 : begin + 1) + 1);
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by " + StopSignals::name(WTERMSIG(status));
  return "status " + std::to_string(status);
}

// Runs the unfinished cells, at most `jobs` at a time. SIGINT/SIGTERM stop new starts and are
// passed on as SIGTERM to the running cells (which checkpoint and exit).
int run_local(const SweepPlan& plan, const std::vector<std::size_t>& todo, long long jobs, bool quiet) {
  const std::string exe = self_exe();
  if (!quiet)
    std::printf("otdf sweep: %zu of %zu cells to run (%zu finished), %lld at a time; logs in %s\n", todo.size(),
                plan.cells.size(), plan.cells.size() - todo.size(), jobs, (sweep_dir(plan) / "logs").c_str());
  std::fflush(stdout);
  const StopSignals stop({SIGINT, SIGTERM, SIGHUP});  // SIGHUP: the terminal closed
  std::map<pid_t, std::size_t> running;
  std::vector<std::string> failed;
  std::size_t next = 0, done = 0;
  bool forwarded = false;
  using Clock = std::chrono::steady_clock;
  std::map<std::size_t, Clock::time_point> started;
  try {
    while (next < todo.size() || !running.empty()) {
      if (StopSignals::received() && !forwarded) {
        for (const auto& [pid, i] : running) ::kill(pid, SIGTERM);
        forwarded = true;
      }
      if (!StopSignals::received() && next < todo.size() && static_cast<long long>(running.size()) < jobs) {
        const SweepCell& cell = plan.cells[todo[next]];
        running[spawn_logged(train_argv(exe, plan, cell), cell_log(plan, cell))] = todo[next];
        started[todo[next]] = Clock::now();
        ++next;
        continue;
      }
      if (running.empty()) break;  // stopped before the rest started
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, WNOHANG);  // polled: a stop signal is seen within 0.1 s
      if (pid <= 0) {
        ::usleep(100000);
        continue;
      }
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      const SweepCell& cell = plan.cells[it->second];
      const double secs = std::chrono::duration<double>(Clock::now() - started[it->second]).count();
      running.erase(it);
      ++done;
      const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 &&
                      read_progress(run_dir(plan, cell), cell.config).state == CellState::finished;
      if (ok) {
        if (!quiet) std::printf("[%zu/%zu] %s: finished (%.1f s)\n", done, todo.size(), cell.name.c_str(), secs);
      } else {
        failed.push_back(cell.name);
        std::printf("[%zu/%zu] %s: FAILED (%s after %.1f s): %s\n", done, todo.size(), cell.name.c_str(),
                    exit_text(status).c_str(), secs, last_line(cell_log(plan, cell)).c_str());
      }
      std::fflush(stdout);
    }
  } catch (...) {
    // The sweep cannot go on (a cell could not be started, its log is gone): its running cells
    // get the same stop as on SIGTERM, and are waited for, before the error is reported.
    for (const auto& [pid, i] : running) ::kill(pid, SIGTERM);
    for (const auto& [pid, i] : running) {
      int status = 0;
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
    }
    throw;
  }
  if (StopSignals::received())
    std::fprintf(stderr, "otdf sweep: stopped by %s; run the same command again to resume\n",
                 StopSignals::name(StopSignals::received()).c_str());
  if (!failed.empty() || next < todo.size()) {
    std::fprintf(stderr, "otdf sweep: %zu cell(s) failed, %zu not started; their logs: %s\n", failed.size(),
                 todo.size() - next, (sweep_dir(plan) / "logs").c_str());
    return 1;
  }
  std::printf("otdf sweep: all %zu cells finished in %s\n", plan.cells.size(), plan.out.c_str());
  return 0;
}

// ---- --slurm -----------------------------------------------------------------------------------
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) {
    if (ch == '\'') q += "'\\''";
    else q += ch;
  }
  return q + "'";
}

// "0-3,5,7-8" for sorted indices.
std::string index_ranges(const std::vector<std::size_t>& idx) {
  std::string out;
  for (std::size_t k = 0; k < idx.size();) {
    std::size_t e = k;
    while (e + 1 < idx.size() && idx[e + 1] == idx[e] + 1) ++e;
    if (!out.empty()) out += ",";
    out += std::to_string(idx[k]);
    if (e > k) out += "-" + std::to_string(idx[e]);
    k = e + 1;
  }
  return out;
}

// The plan's file stem in a job name: at most 40 of [A-Za-z0-9._+-], anything else '_' (an
// #SBATCH line ends at a space).
std::string job_name_part(std::string stem) {
  stem = stem.substr(0, 40);
  for (char& ch : stem)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '_' && ch != '+' && ch != '-') ch = '_';
  return stem;
}

// The job array script: task i runs `otdf train --resume` on cell i of the plan. USR1 (sent
// by --signal=B:USR1@N before the time limit) and TERM (preemption, scancel) reach this shell,
// which passes SIGTERM on to otdf train; train saves a checkpoint at its current step and
// exits, and the task is requeued (by itself after USR1, by Slurm's --requeue after a
// preemption) and resumes from that checkpoint.
std::string slurm_script(const SweepPlan& plan, const std::vector<std::size_t>& todo, const std::string& exe) {
  long long cpus = 1;
  for (std::size_t i : todo) cpus = std::max(cpus, plan.cells[i].config.threads);
  const SlurmOptions& s = plan.slurm;
  std::string t = "#!/bin/bash\n";
  t += "# Written by `otdf sweep " + plan.file.string() + " --slurm`; submit with sbatch. One array task per\n";
  t += "# cell; a task runs `otdf train --resume` on the cell's run directory (a finished run exits at once).\n";
  t += "#SBATCH --job-name=otdf-sweep-" + job_name_part(plan.file.stem().string()) + "\n";
  t += "#SBATCH --array=" + index_ranges(todo) + (s.max_parallel > 0 ? "%" + std::to_string(s.max_parallel) : "") + "\n";
  t += "#SBATCH --ntasks=1\n";
  t += "#SBATCH --cpus-per-task=" + std::to_string(cpus) + "\n";
  t += "#SBATCH --requeue\n";
  t += "#SBATCH --open-mode=append\n";
  t += "#SBATCH --signal=B:USR1@" + std::to_string(s.signal_seconds) + "\n";
  t += "#SBATCH --output=" + (sweep_dir(plan) / "logs" / "slurm-%A_%a.out").string() + "\n";
  if (!s.partition.empty()) t += "#SBATCH --partition=" + s.partition + "\n";
  if (!s.time.empty()) t += "#SBATCH --time=" + s.time + "\n";
  if (!s.mem.empty()) t += "#SBATCH --mem=" + s.mem + "\n";
  if (!s.account.empty()) t += "#SBATCH --account=" + s.account + "\n";
  for (const auto& x : s.extra) t += "#SBATCH " + x + "\n";
  t += "set -u\n";
  t += "otdf=" + shell_quote(exe) + "\n";
  t += "sweep=" + shell_quote(sweep_dir(plan).string()) + "\n";
  t += "runs=" + shell_quote(plan.out.string()) + "\n";
  t += "cells=(";
  for (std::size_t i = 0; i < plan.cells.size(); ++i) t += (i ? " " : "") + plan.cells[i].name;
  t += ")\n";
  t += "cell=${cells[$SLURM_ARRAY_TASK_ID]}\n";
  t += "exec >> \"$sweep/logs/$cell.log\" 2>&1\n";
  t += "echo \"== $(date -u +%FT%TZ) slurm job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname)\"\n";
  t += "pid=\n";
  t += "stop() {  # $1: the signal; train checkpoints on SIGTERM and exits\n";
  t += "  echo \"== $1: stopping otdf train (checkpoint, then requeue)\"\n";
  t += "  [ -n \"$pid\" ] && kill -TERM \"$pid\" 2> /dev/null && wait \"$pid\"\n";
  t += "  [ \"$1\" = USR1 ] || exit 0  # TERM: preemption or scancel; Slurm requeues a preempted task\n";
  // A second time limit without a single checkpoint (scoring and pre-training alone outlast
  // it) would requeue forever.
  t += "  if [ \"${SLURM_RESTART_COUNT:-0}\" -ge 1 ] && ! ls \"$runs/$cell/checkpoints/\"*.ckpt > /dev/null 2>&1; then\n";
  t += "    echo \"== no checkpoint again before the time limit: not requeued (give the plan a longer slurm time)\"\n";
  t += "    exit 1\n";
  t += "  fi\n";
  t += "  if ! scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"; then\n";
  t += "    echo \"== scontrol requeue failed: the cell stays unfinished (submit the sweep again to continue it)\"\n";
  t += "    exit 1\n";
  t += "  fi\n";
  t += "  exit 0\n";
  t += "}\n";
  t += "trap 'stop USR1' USR1\n";
  t += "trap 'stop TERM' TERM\n";
  t += "\"$otdf\" train --resume --quiet --config \"$sweep/cells/$cell.yaml\" --out \"$runs/$cell\" &\n";
  t += "pid=$!\n";
  t += "wait \"$pid\"\n";
  t += "rc=$?\n";
  t += "echo \"== otdf train exited with $rc\"\n";
  t += "exit $rc\n";
  return t;
}

// What --slurm needs of the plan, checked before anything is written.
void check_slurm_plan(const SweepPlan& plan, const std::vector<std::size_t>& todo) {
  if (plan.out.string().find_first_of(" \t\n%'\"\\") != std::string::npos)
    throw InvalidArgument("plan '" + plan.file.string() + "': --slurm needs an 'out' path without spaces, quotes, '\\' or '%' (it goes into #SBATCH --output), got '" + plan.out.string() + "'");
  for (std::size_t i : todo)
    if (plan.cells[i].config.threads == 0)
      throw InvalidArgument("plan '" + plan.file.string() + "' cell '" + plan.cells[i].name +
                            "': threads 0 (all cores) would make --cpus-per-task, and so the result, depend on the "
                            "node; give --slurm a number (train: {threads: N})");
}

int run_slurm(const SweepPlan& plan, const std::vector<std::size_t>& todo, bool dry_run) {
  if (todo.empty()) {
    std::printf("otdf sweep: all %zu cells finished; nothing to submit\n", plan.cells.size());
    return 0;
  }
  const fs::path script = sweep_dir(plan) / "job.sh";
  write_file_atomically(script, slurm_script(plan, todo, self_exe()));
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  if (dry_run) {
    std::printf("otdf sweep: wrote %s (%zu of %zu cells); submit with: sbatch %s\n", script.c_str(), todo.size(),
                plan.cells.size(), script.c_str());
    return 0;
  }
  std::string out;
  const int rc = run_capture({"sbatch", "--parsable", script.string()}, out, " (is Slurm installed and sbatch in PATH?)");
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  if (rc != 0) throw Error("sbatch " + script.string() + " failed (exit " + std::to_string(rc) + ")");
  const std::string job = out.substr(0, out.find(';'));
  std::printf("%s\n", job.c_str());
  std::fprintf(stderr, "otdf sweep: submitted job array %s (%zu cells); follow it with squeue -j %s and otdf sweep %s --status\n",
               job.c_str(), todo.size(), job.c_str(), plan.file.c_str());
  return 0;
}

// ---- --status, --finished --------------------------------------------------------------------
int show_status(const SweepPlan& plan) {
  std::size_t width = 4;
  for (const auto& c : plan.cells) width = std::max(width, c.name.size());
  std::printf("%-*s  %-10s  %21s  %12s\n", static_cast<int>(width), "cell", "state", "step / steps", "target score");
  std::map<CellState, std::size_t> count;
  for (const auto& c : plan.cells) {
    const CellProgress p = read_progress(run_dir(plan, c), c.config);
    ++count[p.state];
    const std::string step = p.step < 0 ? "-" : std::to_string(p.step);
    const std::string progress = step + " / " + std::to_string(c.config.steps);
    const std::string score = std::isfinite(p.target_score) ? io::format_number(p.target_score) : "-";
    std::printf("%-*s  %-10s  %21s  %12s%s\n", static_cast<int>(width), c.name.c_str(), state_name(p.state),
                progress.c_str(), score.c_str(), p.problem.empty() ? "" : ("  " + p.problem).c_str());
  }
  std::printf("%zu cells: %zu finished, %zu partial (running or interrupted), %zu pending, %zu unreadable, %zu "
              "differing from the plan\n",
              plan.cells.size(), count[CellState::finished], count[CellState::partial], count[CellState::pending],
              count[CellState::unreadable], count[CellState::differs]);
  return 0;
}

int list_finished(const SweepPlan& plan) {
  for (const auto& c : plan.cells)
    if (read_progress(run_dir(plan, c), c.config).state == CellState::finished)
      std::printf("%s\n", run_dir(plan, c).c_str());
  return 0;
}

int run_sweep(const SweepArgs& a) {
  const int modes = int(a.local) + int(a.slurm) + int(a.status) + int(a.finished);
  if (modes > 1) throw InvalidArgument("give one of --local, --slurm, --status, --finished");
  if (a.dry_run && !a.slurm) throw InvalidArgument("--dry-run goes with --slurm (it writes the job script without submitting it)");
  require_input_file(a.plan, "PLAN");
  const SweepPlan plan = parse_sweep_plan(a.plan);
  if (a.status) return show_status(plan);
  if (a.finished) return list_finished(plan);
  check_inputs(plan);
  const std::vector<std::size_t> todo = cells_to_run(plan);
  if (a.slurm) check_slurm_plan(plan, todo);
  write_cell_configs(plan);
  if (a.slurm) return run_slurm(plan, todo, a.dry_run);
  return run_local(plan, todo, a.jobs, a.quiet);
}

}  // namespace

Command add_sweep_command(CLI::App& parent) {
  auto a = std::make_shared<SweepArgs>();
  auto* app = parent.add_subcommand(
      "sweep", "Run a sweep plan's grid of otdf train runs here (--local -j N) or as a Slurm job array (--slurm)");
  app->add_option("plan", a->plan, "Sweep plan (YAML: out, tasks, methods, seeds, steps, train, slurm)")->required();
  app->add_flag("--local", a->local, "Run the unfinished cells on this machine (the default)");
  app->add_option("-j,--jobs", a->jobs, "Concurrent otdf train processes of --local")
      ->check(integer_in(1LL, 4096LL))
      ->capture_default_str();
  app->add_flag("--slurm", a->slurm, "Write OUT/.sweep/job.sh (an sbatch job array, one task per unfinished cell) and submit it");
  app->add_flag("--dry-run", a->dry_run, "With --slurm: write the job script, do not submit it");
  app->add_flag("--status", a->status, "Show each cell's progress from its run directory");
  app->add_flag("--finished", a->finished, "Print the finished cells' run directories, one per line (for otdf plot)");
  app->add_flag("--quiet", a->quiet, "--local: no per-cell progress lines (failures and the result are still printed)");
  return {app, [a] { return run_sweep(*a); }};
}

}  // namespace otdf::cli
