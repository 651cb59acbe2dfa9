// Steady speed on a shared machine (issue 13): for each workload, one benchmark measures, back
// to back in one process, in several rounds of short windows,
//   1. the single-thread rate alone (`threads = 1`),
//   2. the default-settings rate alone (`threads = 0`, the library's per-phase choice),
//   3. with one competing CPU-bound process (a shell busy loop, not pinned, started and
//      killed by the benchmark): the single-thread rate and the default-settings rate,
// and reports `ratio` = (best default-settings window with the competitor) / (best
// single-thread window alone), the figure issue 13 asks to keep >= 0.8; `ratio_median_round`
// is the median over rounds of the same quotient within one round. `ratio_1t` and
// `ratio_default_alone` are the other rates over the same reference. `loadavg` is /proc/loadavg's 1-minute value at the start
// (other jobs on the machine also compete; then every rate drops and the ratios with it). The label names the OpenMP wait policy the
// process runs with (otdf_bench, like the otdf program, runs PASSIVE unless OMP_WAIT_POLICY or
// GOMP_SPINCOUNT is set: see bench_main.cpp).
//
// Workloads: `sac_update` (rl::Sac<float>::update, batch 256, 2 x 256, HalfCheetah shapes),
// `iql_step` and `otdf_step` (OTDF<IQL, CVAE>::train_step without / with the CVAE dataset
// constraint, as bench_algo.cpp), `scoring` (one 10000 x 5000 x 40 chunk of `otdf score`, 100
// Sinkhorn iterations, as ot/sinkhorn/10000x5000x40).
#include <benchmark/benchmark.h>

#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <xtensor/xbuilder.hpp>

#include "bench_data.hpp"
#include "otdf/algo/otdf.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/ot/sinkhorn.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/sac.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// One CPU-bound process for the lifetime of the object: a shell busy loop, started with
// posix_spawn (no fork of this process: a fork would mark every page of the benchmark
// copy-on-write, and the first write to each afterwards would fault). It is not pinned to a
// core, runs in a session of its own (with Linux's autogroup scheduling, a job started
// elsewhere has its own share instead of taking this process's), and ends by itself when
// this process is gone (`kill -0 $PPID` fails).
class Competitor {
 public:
  Competitor() {
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSID);
    char sh[] = "sh", c[] = "-c", loop[] = "while kill -0 $PPID 2>/dev/null; do :; done";
    char* argv[] = {sh, c, loop, nullptr};
    if (posix_spawn(&pid_, "/bin/sh", nullptr, &attr, argv, environ) != 0) pid_ = -1;
    posix_spawnattr_destroy(&attr);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let it reach the scheduler's steady state
  }
  ~Competitor() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Competitor(const Competitor&) = delete;
  Competitor& operator=(const Competitor&) = delete;
  [[nodiscard]] bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

double loadavg1() {
  double l = -1;
  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = -1;
    std::fclose(f);
  }
  return l;
}

std::string wait_policy_label() {
  const char* w = std::getenv("OMP_WAIT_POLICY");
  const char* s = std::getenv("GOMP_SPINCOUNT");
  std::string l = std::string("OMP_WAIT_POLICY=") + (w ? w : "unset");
  if (s) l += std::string(" GOMP_SPINCOUNT=") + s;
  return l;
}

// Steps per second of `step` over a window of at least `seconds` (and at least `min_steps`).
double rate(const std::function<void()>& step, double seconds, int min_steps) {
  const auto t0 = Clock::now();
  long long n = 0;
  double el = 0;
  do {
    step();
    ++n;
    el = std::chrono::duration<double>(Clock::now() - t0).count();
  } while (el < seconds || n < min_steps);
  return static_cast<double>(n) / el;
}

// A workload: make(threads) returns the step function of a fresh instance configured with
// that thread count (1 = single thread, 0 = default settings), warmed up.
using Maker = std::function<std::function<void()>(int threads)>;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

// `rounds` rounds, each back to back: 1 thread alone, default alone, then with the competitor
// running: 1 thread, default. Short alternating windows let every condition see the same
// background (other jobs on the machine come and go); the best window of each condition is
// the one least disturbed by them.
void run_contention(benchmark::State& state, const Maker& make, double seconds, int min_steps, int rounds) {
  const double load = loadavg1();
  std::vector<double> alone1, alone0, comp1, comp0, per_round;
  for (auto _ : state) {
    auto step1 = make(1);
    auto step0 = make(0);
    for (int r = 0; r < rounds; ++r) {
      alone1.push_back(rate(step1, seconds, min_steps));
      alone0.push_back(rate(step0, seconds, min_steps));
      const Competitor competitor;
      if (!competitor.running()) {
        state.SkipWithError("cannot start the competing process");
        return;
      }
      comp1.push_back(rate(step1, seconds, min_steps));
      comp0.push_back(rate(step0, seconds, min_steps));
      per_round.push_back(comp0.back() / alone1.back());
    }
  }
  const auto best = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  const double best1 = best(alone1);
  state.counters["loadavg"] = load;
  state.counters["best_1thread_alone/s"] = best1;
  state.counters["default_alone/s"] = best(alone0);
  state.counters["1thread_competitor/s"] = best(comp1);
  state.counters["default_competitor/s"] = best(comp0);
  state.counters["ratio"] = best(comp0) / best1;  // the figure
  state.counters["ratio_1t"] = best(comp1) / best1;
  state.counters["ratio_default_alone"] = best(alone0) / best1;
  state.counters["ratio_median_round"] = median(per_round);  // default+competitor / 1 thread alone, same round
  state.counters["rounds"] = rounds;
  state.SetLabel(wait_policy_label());
}

// ---- SAC update -------------------------------------------------------------------------
struct SacCase {
  otdf::Rng rng{1};
  otdf::rl::Sac<float> agent{17, 6, 1.0f, rng};
  otdf::rl::OnlineBuffer replay{{17, 6, 0, 0}};
  otdf::rl::TransitionBatch<float> batch;
  SacCase() {
    std::vector<float> o(17), a(6), n(17);
    for (int i = 0; i < 10000; ++i) {
      for (auto& x : o) x = static_cast<float>(rng.normal());
      for (auto& x : a) x = static_cast<float>(rng.uniform(-1, 1));
      for (auto& x : n) x = static_cast<float>(rng.normal());
      replay.add(o.data(), a.data(), static_cast<float>(rng.normal()), n.data(), false, false, 0.0f);
    }
  }
};

void BM_contention_sac(benchmark::State& state) {
  run_contention(
      state,
      [](int threads) -> std::function<void()> {
        auto c = std::make_shared<SacCase>();
        auto step = [c, threads] {
          const otdf::ThreadScope scope(threads);  // as SacRun::run sets --threads
          c->replay.sample(256, c->rng, c->batch);
          benchmark::DoNotOptimize(c->agent.update(c->batch, c->rng).q_loss);
        };
        for (int w = 0; w < 3; ++w) step();
        return step;
      },
      0.5, 20, 5);
}
BENCHMARK(BM_contention_sac)->Name("contention/sac_update/256")->Iterations(1)->Unit(benchmark::kSecond);

// ---- IQL / OTDF-IQL steps ---------------------------------------------------------------

using otdf::bench::random_dataset;

using OtdfIql = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>>;

Maker otdf_maker(bool constrained) {
  return [constrained](int threads) -> std::function<void()> {
    static const auto src = random_dataset(20000, 1);
    static const auto tar = random_dataset(5000, 2);
    otdf::Rng rng(3);
    std::vector<double> scores(src.size());
    for (auto& x : scores) x = rng.uniform(-1, 0);
    OtdfIql::Config cfg;
    if (!constrained) cfg.agent.reg_weight = 0;
    if (threads == 1) {  // --threads 1: everything on one thread
      cfg.agent.threads = 1;
      cfg.agent.backbone_threads = 1;
    }  // else the defaults (threads 0, backbone_threads 1), as `otdf train`
    auto agent = std::make_shared<OtdfIql>(src, tar, std::move(scores), cfg, 7);
    auto step = [agent, threads] {
      const otdf::ThreadScope scope(threads);  // as `otdf train --threads`
      auto st = agent->train_step();
      benchmark::DoNotOptimize(st);
    };
    for (int w = 0; w < 2; ++w) step();
    return step;
  };
}

void BM_contention_iql(benchmark::State& state) { run_contention(state, otdf_maker(false), 0.5, 20, 5); }
BENCHMARK(BM_contention_iql)->Name("contention/iql_step/halfcheetah")->Iterations(1)->Unit(benchmark::kSecond);

void BM_contention_otdf(benchmark::State& state) { run_contention(state, otdf_maker(true), 1.0, 5, 5); }
BENCHMARK(BM_contention_otdf)->Name("contention/otdf_step/halfcheetah")->Iterations(1)->Unit(benchmark::kSecond);

// ---- scoring ----------------------------------------------------------------------------
struct ScoreCase {
  otdf::RowMatrix<double> x, y;
  otdf::ot::ScoreOptions opt;
  otdf::ot::Cosine cost;
  otdf::ot::Sinkhorn solver{{.threshold = 0.0, .max_iterations = 100}};
  Eigen::VectorXd score;
  explicit ScoreCase(int threads) : x(10000, 40), y(5000, 40), score(10000) {
    otdf::Rng rng(7);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.normal();
    for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] = rng.normal();
    opt.chunk = 10000;
    opt.threads = threads;
  }
  void solve() {
    benchmark::DoNotOptimize(otdf::ot::detail::score_chunk(x, 0, x.rows(), y, cost, solver, opt, score).iterations);
  }
};

void BM_contention_scoring(benchmark::State& state) {
  run_contention(
      state,
      [](int threads) -> std::function<void()> {
        auto c = std::make_shared<ScoreCase>(threads);
        c->solve();  // the previous chunk (untimed): the kernel buffer is kept, as in otdf score
        return [c] { c->solve(); };
      },
      0.0, 1, 3);
}
BENCHMARK(BM_contention_scoring)->Name("contention/scoring/10000x5000x40")->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
