#pragma once
// The SAC training loop behind `otdf collect`: uniform-random actions for the first
// `random_steps`, then the stochastic policy, one update per environment step, evaluations
// with checkpoints along the way, and resume from the last checkpoint after an interruption
// (kill -9 included) with the same RNG stream, so an interrupted-and-resumed run equals an
// uninterrupted one bit for bit. Works on any env::Environment.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/core/random.hpp"
#include "otdf/env/environment.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/rl/online_buffer.hpp"
#include "otdf/rl/sac.hpp"

namespace otdf::collect {

struct EvalPoint {
  long long step = 0;           // environment steps when evaluated
  double eval_return = 0;       // mean undiscounted return of the deterministic policy
  double eval_normalized = 0;   // via SacRunConfig::normalize (NaN without one)
  double train_return = 0;      // mean return of the training episodes since the last point
  double wall_seconds = 0;      // training wall time so far (accumulated over resumes)
};

struct SacRunConfig {
  rl::SacConfig sac;
  long long total_steps = 300000;  // training ends at the first episode end at or after this
  long long random_steps = 5000;   // uniform-random actions before the policy acts
  long long update_after = 1000;   // first update once this many transitions are stored
  long long eval_every = 5000;     // evaluation + checkpoint at the first episode end after each multiple
  int eval_episodes = 5;
  std::uint64_t seed = 0;
  int threads = 1;                 // Eigen/OpenMP threads for the updates and evaluations
  std::filesystem::path dir;       // checkpoints and resume state; empty = in memory only
  bool progress = true;            // progress lines on stderr
  std::function<double(double)> normalize;  // eval return -> normalized score
  // Called after each checkpoint with the step count; returning false stops the run there
  // (used by tests to simulate an interruption).
  std::function<bool(long long)> after_checkpoint;
  // Training ends early once an evaluation point satisfies this (D4RL's medium policies:
  // "training stopped early at medium performance"); also checked on the resumed history.
  std::function<bool(const EvalPoint&)> stop_when;
};

template <env::Environment Env, class T = float>
class SacRun {
 public:
  SacRun(const Env& env, SacRunConfig cfg)
      : env_(env), cfg_(std::move(cfg)), init_rng_(Rng(cfg_.seed).fork(1)), rng_(Rng(cfg_.seed).fork(2)),
        eval_rng_(Rng(cfg_.seed).fork(3)),
        agent_(env_.obs_dim(), env_.act_dim(), max_action(env_), init_rng_, cfg_.sac),
        replay_(dims(env_)) {
    detail::require(cfg_.total_steps > 0 && cfg_.eval_every > 0 && cfg_.eval_episodes > 0 && cfg_.random_steps >= 0 &&
                        cfg_.update_after >= 0,
                    "SacRun: invalid configuration");
    replay_.reserve(reserved_rows(cfg_.total_steps));
  }

  // Trains to total_steps, resuming from cfg.dir's state when there is one. Returns false
  // when stopped early by after_checkpoint.
  bool run() {
    const ThreadScope threads(cfg_.threads);
    if (!resume()) {
      checkpoint();  // step-0 evaluation of the initial policy
      if (stopped_early()) return false;
    }
    if (reached_stop()) return true;
    Progress bar("sac", cfg_.total_steps, cfg_.progress);
    const auto t0 = Clock::now();
    const double wall0 = wall_;
    while (step_ < cfg_.total_steps) {
      run_episode(bar);
      wall_ = wall0 + std::chrono::duration<double>(Clock::now() - t0).count();
      if (step_ >= next_eval() || step_ >= cfg_.total_steps) {
        checkpoint();
        if (stopped_early()) return false;
        if (reached_stop()) break;
      }
    }
    bar.finish(status());
    return true;
  }

  [[nodiscard]] long long steps() const { return step_; }
  [[nodiscard]] const std::vector<EvalPoint>& evals() const { return evals_; }
  [[nodiscard]] const rl::OnlineBuffer& replay() const { return replay_; }
  rl::Sac<T>& agent() { return agent_; }
  [[nodiscard]] const SacRunConfig& config() const { return cfg_; }

  // Policy checkpoint written at each evaluation point (keys "pi.*", eval scalars).
  [[nodiscard]] std::filesystem::path policy_path(long long step) const { return policy_path(cfg_.dir, step); }
  static std::filesystem::path policy_path(const std::filesystem::path& dir, long long step) {
    char name[64];
    std::snprintf(name, sizeof name, "policy_%010lld.ckpt", step);
    return dir / "policies" / name;
  }
  [[nodiscard]] std::filesystem::path state_path() const { return cfg_.dir / "state.ckpt"; }

  // Deterministic evaluation: episode i resets with rng.fork(i).
  double evaluate(const Rng& rng) {
    double total = 0;
    for (int i = 0; i < cfg_.eval_episodes; ++i) {
      Env env = env_;
      Rng r = rng.fork(static_cast<std::uint64_t>(i));
      Eigen::VectorXd obs = env.reset(r);
      Eigen::VectorXd a(env.act_dim());
      for (;;) {
        const otdf::RowMatrix<T>& act = agent_.act(obs, nullptr);
        for (Eigen::Index k = 0; k < a.size(); ++k) a[k] = static_cast<double>(act(0, k));
        const auto res = env.step(a);
        total += res.reward;
        if (res.terminal || res.timeout) break;
        obs = res.obs;
      }
    }
    return total / cfg_.eval_episodes;
  }

 private:
  // Rows reserved up front: the whole run, but no more than 2^22 (a huge budget then grows the
  // buffer as it fills, and runs out of memory only if it really gets there).
  static std::size_t reserved_rows(long long steps) {
    return static_cast<std::size_t>(std::min<long long>(steps, (1LL << 22) - 1000) + 1000);
  }

  using Clock = std::chrono::steady_clock;

  static T max_action(const Env& env) {
    const Eigen::VectorXd lo = env.action_low(), hi = env.action_high();
    detail::require(((hi + lo).array().abs() < 1e-12).all() && (hi.array() > 0).all() &&
                        (hi.array() == hi[0]).all(),
                    "SacRun: the action space must be a symmetric box [-m, m]^A");
    return static_cast<T>(hi[0]);
  }
  static rl::OnlineBuffer::Dims dims(Env& env) {
    rl::OnlineBuffer::Dims d{env.obs_dim(), env.act_dim(), 0, 0};
    if constexpr (env::HasMujocoState<Env>) {
      d.qpos = env.model()->nq;
      d.qvel = env.model()->nv;
    }
    return d;
  }

  long long next_eval() const { return (evals_.back().step / cfg_.eval_every + 1) * cfg_.eval_every; }
  bool stopped_early() {
    return cfg_.after_checkpoint && !cfg_.after_checkpoint(step_);
  }
  bool reached_stop() const {
    return cfg_.stop_when && std::any_of(evals_.begin(), evals_.end(), cfg_.stop_when);
  }
  std::string status() const {
    char s[160];
    const auto& e = evals_.back();
    if (std::isnan(last_return_))  // no training episode has ended yet
      std::snprintf(s, sizeof s, "eval return %.1f (normalized %.1f) at step %lld", e.eval_return, e.eval_normalized,
                    e.step);
    else
      std::snprintf(s, sizeof s, "last episode return %.1f | eval return %.1f (normalized %.1f) at step %lld",
                    last_return_, e.eval_return, e.eval_normalized, e.step);
    return s;
  }

  void run_episode(Progress& bar) {
    const int A = env_.act_dim(), O = env_.obs_dim();
    const Eigen::VectorXd lo = env_.action_low(), hi = env_.action_high();
    Eigen::VectorXd obs = env_.reset(rng_);
    Eigen::VectorXd a(A);
    Eigen::VectorXf obs_f(O), next_f(O), a_f(A);
    std::vector<double> qpos, qvel;
    double ret = 0;
    for (;;) {
      float logp;
      if (step_ < cfg_.random_steps) {
        logp = 0;
        for (int k = 0; k < A; ++k) {
          a[k] = rng_.uniform(lo[k], hi[k]);
          logp -= static_cast<float>(std::log(hi[k] - lo[k]));
        }
      } else {
        T lp;
        const otdf::RowMatrix<T>& act = agent_.act(obs, &rng_, &lp);
        for (int k = 0; k < A; ++k) a[k] = static_cast<double>(act(0, k));
        logp = static_cast<float>(lp);
      }
      if constexpr (env::HasMujocoState<Env>) {
        qpos.assign(env_.data()->qpos, env_.data()->qpos + env_.model()->nq);
        qvel.assign(env_.data()->qvel, env_.data()->qvel + env_.model()->nv);
      }
      const auto r = env_.step(a);
      obs_f = obs.cast<float>();
      next_f = Eigen::VectorXd(r.obs).cast<float>();
      a_f = a.cast<float>();
      replay_.add(obs_f.data(), a_f.data(), static_cast<float>(r.reward), next_f.data(), r.terminal, r.timeout, logp,
                  qpos.data(), qvel.data());
      ret += r.reward;
      ++step_;
      if (step_ >= cfg_.update_after && replay_.size() > 0) {
        replay_.sample(cfg_.sac.batch, rng_, batch_);
        agent_.update(batch_, rng_);
      }
      if (r.terminal || r.timeout) break;
      obs = r.obs;
      bar.update(step_, status());
    }
    last_return_ = ret;
    return_sum_ += ret;
    ++episodes_since_eval_;
  }

  // Evaluation, policy file, replay segment, learning curve, then the run state (last, so a
  // state on disk only refers to files that exist).
  void checkpoint() {
    EvalPoint p;
    p.step = step_;
    p.eval_return = evaluate(eval_rng_.fork(static_cast<std::uint64_t>(step_)));
    p.eval_normalized = cfg_.normalize ? cfg_.normalize(p.eval_return) : std::numeric_limits<double>::quiet_NaN();
    p.train_return = episodes_since_eval_ ? return_sum_ / episodes_since_eval_ : std::numeric_limits<double>::quiet_NaN();
    p.wall_seconds = wall_;
    evals_.push_back(p);
    return_sum_ = 0;
    episodes_since_eval_ = 0;
    if (cfg_.progress) {
      char train[48] = "n/a (no episode ended yet)";
      if (!std::isnan(p.train_return)) std::snprintf(train, sizeof train, "%.1f", p.train_return);
      std::fprintf(stderr, "sac: step %lld eval return %.1f (normalized %.1f) train return %s wall %.0fs\n", p.step,
                   p.eval_return, p.eval_normalized, train, p.wall_seconds);
    }
    if (cfg_.dir.empty()) return;
    std::filesystem::create_directories(cfg_.dir / "policies");
    std::filesystem::create_directories(cfg_.dir / "replay");
    {
      nn::Checkpoint ck;
      agent_.policy().save(ck, "pi");
      put_point(ck, p);
      ck.save(policy_path(step_));
    }
    const auto saved = segments_.empty() ? 0 : segments_.back();
    if (replay_.size() > static_cast<std::size_t>(saved) || segments_.empty()) {
      replay_.save_segment(segment_path(saved), static_cast<std::size_t>(saved), replay_.size());
      segments_.push_back(static_cast<std::int64_t>(replay_.size()));
    }
    write_curve();
    nn::Checkpoint st;
    agent_.save(st, "agent");
    st.put_rng("rng", rng_);
    st.put_scalar("step", static_cast<std::int64_t>(step_));
    st.put_scalar("wall_seconds", wall_);
    st.put_scalar("last_return", last_return_);
    st.put("segments", segments_.data(), nn::Shape{static_cast<std::int64_t>(segments_.size())});
    std::vector<double> ev;
    for (const auto& e : evals_)
      ev.insert(ev.end(), {static_cast<double>(e.step), e.eval_return, e.eval_normalized, e.train_return, e.wall_seconds});
    st.put("evals", ev.data(), nn::Shape{static_cast<std::int64_t>(evals_.size()), 5});
    put_fingerprint(st);
    st.save(state_path());
  }

  // The segment written at checkpoint k holds rows [segments[k-1], segments[k]).
  std::filesystem::path segment_path(std::int64_t begin) const {
    char name[64];
    std::snprintf(name, sizeof name, "rows_%010lld.ckpt", static_cast<long long>(begin));
    return cfg_.dir / "replay" / name;
  }

  static void put_point(nn::Checkpoint& ck, const EvalPoint& p) {
    ck.put_scalar("step", static_cast<std::int64_t>(p.step));
    ck.put_scalar("eval_return", p.eval_return);
    ck.put_scalar("eval_normalized", p.eval_normalized);
  }

  // Settings a resumed run must share with the stored one.
  void put_fingerprint(nn::Checkpoint& ck) const {
    const std::vector<double> f = fingerprint();
    ck.put("fingerprint", f.data(), nn::Shape{static_cast<std::int64_t>(f.size())});
  }
  std::vector<double> fingerprint() const {
    return {static_cast<double>(cfg_.seed), static_cast<double>(cfg_.random_steps),
            static_cast<double>(cfg_.update_after), static_cast<double>(cfg_.eval_every),
            static_cast<double>(cfg_.eval_episodes), static_cast<double>(cfg_.sac.hidden.width),
            static_cast<double>(cfg_.sac.hidden.count), cfg_.sac.lr, static_cast<double>(cfg_.sac.batch),
            cfg_.sac.gamma, cfg_.sac.tau, static_cast<double>(env_.obs_dim()), static_cast<double>(env_.act_dim())};
  }

  bool resume() {
    if (cfg_.dir.empty() || !std::filesystem::exists(state_path())) return false;
    const nn::Checkpoint st = nn::Checkpoint::load(state_path());
    std::vector<double> f(fingerprint().size());
    st.get("fingerprint", f.data(), nn::Shape{static_cast<std::int64_t>(f.size())});
    if (f != fingerprint())
      throw InvalidArgument("'" + cfg_.dir.string() + "' holds a SAC run with other settings (seed, sizes or "
                            "hyper-parameters); use another work directory");
    agent_.load(st, "agent");
    st.get_rng("rng", rng_);
    step_ = st.get_scalar<std::int64_t>("step");
    wall_ = st.get_scalar<double>("wall_seconds");
    last_return_ = st.get_scalar<double>("last_return");
    const auto& seg = st.tensor("segments");
    segments_.assign(static_cast<std::size_t>(seg.shape.at(0)), 0);
    st.get("segments", segments_.data(), seg.shape);
    const auto& ev = st.tensor("evals");
    std::vector<double> e(static_cast<std::size_t>(ev.shape.at(0) * 5));
    st.get("evals", e.data(), ev.shape);
    evals_.clear();
    for (std::size_t i = 0; i < e.size(); i += 5) evals_.push_back({static_cast<long long>(e[i]), e[i + 1], e[i + 2], e[i + 3], e[i + 4]});
    replay_ = rl::OnlineBuffer(replay_.dims());
    replay_.reserve(reserved_rows(std::max<long long>(cfg_.total_steps, step_)));
    std::int64_t begin = 0;
    for (const auto end : segments_) {
      if (end > begin) replay_.load_segment(segment_path(begin));
      begin = end;
    }
    if (static_cast<long long>(replay_.size()) != step_)
      throw DataError("'" + cfg_.dir.string() + "': the replay segments hold " + std::to_string(replay_.size()) +
                      " rows, the run state says " + std::to_string(step_));
    if (cfg_.progress) std::fprintf(stderr, "sac: resumed '%s' at step %lld\n", cfg_.dir.string().c_str(), step_);
    return true;
  }

  void write_curve() const {
    std::string text = "step,eval_return,eval_normalized,train_return,wall_seconds\n";
    char line[200];
    for (const auto& e : evals_) {
      std::snprintf(line, sizeof line, "%lld,%.3f,%.3f,%.3f,%.1f\n", e.step, e.eval_return, e.eval_normalized,
                    e.train_return, e.wall_seconds);
      text += line;
    }
    write_file_atomically(cfg_.dir / "curve.csv", text);
  }

  Env env_;
  SacRunConfig cfg_;
  Rng init_rng_, rng_, eval_rng_;
  rl::Sac<T> agent_;
  rl::OnlineBuffer replay_;
  rl::TransitionBatch<T> batch_;
  std::vector<EvalPoint> evals_;
  std::vector<std::int64_t> segments_;
  long long step_ = 0;
  double wall_ = 0, last_return_ = std::numeric_limits<double>::quiet_NaN(), return_sum_ = 0;
  int episodes_since_eval_ = 0;
};

// Loads the policy weights stored at an evaluation point into `pi`; returns the point.
template <class T>
EvalPoint load_policy(const std::filesystem::path& path, nn::TanhGaussianPolicy<T>& pi) {
  const nn::Checkpoint ck = nn::Checkpoint::load(path);
  pi.load(ck, "pi");
  EvalPoint p;
  p.step = ck.get_scalar<std::int64_t>("step");
  p.eval_return = ck.get_scalar<double>("eval_return");
  p.eval_normalized = ck.get_scalar<double>("eval_normalized");
  return p;
}

}  // namespace otdf::collect
