#pragma once
// D4RL dataset recipes (algorithms.md §4.2) on the otdf MuJoCo harness and online SAC.
// Needs the otdf::mujoco and otdf::hdf5 components.
//  * random: uniform actions (no SAC);
//  * medium: the saved SAC policy whose evaluation return, normalized with the D4RL (or, in
//    a shifted env, OTDF target) references, is closest to D4RL's medium level, logged with
//    stochastic actions;
//  * medium-replay: the SAC replay buffer up to that policy (a prefix of the run);
//  * expert: the final SAC policy, stochastic actions;
//  * medium-expert: medium up to the end of its last complete episode within the first half,
//    then expert, as D4RL's stitch_dataset.py.
// Episodes are at most 1000 steps: timeouts = 1 at the time limit, terminals = 1 on the
// env's termination before it (D4RL's collect_data.py: a termination on the time limit's own
// step is labelled a timeout). When the row budget cuts an episode, its last row gets
// timeouts = 1 (the episode was truncated, not terminated). One SAC run (in the work directory) serves
// every recipe of an env, shift, seed and step budget, and resumes after interruptions.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "otdf/core/build_info.hpp"
#include "otdf/core/enum_names.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/progress.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/env/env.hpp"
#include "otdf/collect/sac_run.hpp"
#include "otdf/io/svg.hpp"
#include "otdf/version.hpp"

namespace otdf::collect {

using data::ExtraArray;
using data::TransitionDataset;

enum class Recipe { random, medium, medium_replay, expert, medium_expert };

}  // namespace otdf::collect

template <>
struct otdf::EnumNames<otdf::collect::Recipe> {
  using R = otdf::collect::Recipe;
  static constexpr const char* parameter = "recipe";
  static constexpr std::array<EnumName<R>, 5> names{{{R::random, "random"},
                                                     {R::medium, "medium"},
                                                     {R::medium_replay, "medium-replay"},
                                                     {R::expert, "expert"},
                                                     {R::medium_expert, "medium-expert"}}};
};

namespace otdf::collect {


// D4RL's medium level (normalized score, percent) per robot: the mean normalized return of
// the D4RL medium-v2 datasets (halfcheetah 4770, hopper 1422, walker2d 2852, ant 3051 raw;
// commonly reported values, not in the fact sheet).
inline double medium_level(env::Robot r) {
  switch (r) {
    case env::Robot::halfcheetah: return 40.7;
    case env::Robot::hopper: return 44.3;
    case env::Robot::walker2d: return 62.1;
    case env::Robot::ant: return 80.3;
  }
  return 40.7;
}

struct CollectConfig {
  env::Robot robot = env::Robot::halfcheetah;
  std::string shift = "none";
  Recipe recipe = Recipe::medium;
  std::size_t size = 100000;       // rows of the output, exactly
  std::uint64_t seed = 0;
  long long sac_steps = 300000;    // SAC training budget (environment steps)
  std::filesystem::path work;      // SAC runs live in work/<run name>
  int threads = 0;                 // 0 = all
  int hidden = 256;                // SAC hidden width (2 layers)
  bool progress = true;
};

// The SAC schedule of a run with `steps` environment steps: 5000 uniform-random steps
// (fewer for tiny test runs), updates from step 1000, evaluation + checkpoint every 5000 steps
// (at least 60 points along short runs, at least every 1000 steps), 5 deterministic episodes.
inline SacRunConfig sac_schedule(long long steps, int hidden) {
  detail::require(steps > 0, "--sac-steps must be positive");
  detail::require(hidden > 0, "--sac-hidden must be positive");
  SacRunConfig c;
  c.sac.hidden = {hidden, 2};
  c.total_steps = steps;
  c.random_steps = std::min<long long>(5000, steps / 2);
  c.update_after = std::min<long long>(1000, steps / 4);
  c.eval_every = std::clamp<long long>(steps / 60, 1000, 5000);
  c.eval_episodes = 5;
  return c;
}

inline std::string run_name(const CollectConfig& c) {
  char s[200];
  std::snprintf(s, sizeof s, "sac-%s-%s-seed%llu-steps%lld-h%d", env::robot_name(c.robot), c.shift.c_str(),
                static_cast<unsigned long long>(c.seed), c.sac_steps, c.hidden);
  return s;
}

inline env::Domain domain_of(const std::string& shift) { return env::domain_from_name(shift); }

// Trains (or resumes, or just reloads) the SAC run of cfg's env/shift/seed/budget.
inline SacRunConfig sac_run_config(const CollectConfig& cfg) {
  SacRunConfig rc = sac_schedule(cfg.sac_steps, cfg.hidden);
  rc.seed = cfg.seed;
  rc.threads = cfg.threads;
  rc.progress = cfg.progress;
  rc.dir = cfg.work / run_name(cfg);
  const env::Robot robot = cfg.robot;
  const env::Domain dom = domain_of(cfg.shift);
  rc.normalize = [robot, dom](double r) { return env::normalized_score(robot, dom, r); };
  return rc;
}

// ---- building a dataset row by row ---------------------------------------------------------

class DatasetBuilder {
 public:
  DatasetBuilder(int obs_dim, int act_dim, int nq, int nv) : od_(obs_dim), ad_(act_dim), nq_(nq), nv_(nv) {}

  [[nodiscard]] std::size_t size() const { return rew_.size(); }
  void add(const float* obs, const float* act, float reward, const float* next_obs, bool terminal, bool timeout,
           float logp, const double* qpos, const double* qvel) {
    obs_.insert(obs_.end(), obs, obs + od_);
    act_.insert(act_.end(), act, act + ad_);
    next_.insert(next_.end(), next_obs, next_obs + od_);
    qpos_.insert(qpos_.end(), qpos, qpos + nq_);
    qvel_.insert(qvel_.end(), qvel, qvel + nv_);
    rew_.push_back(reward);
    term_.push_back(terminal ? 1.0f : 0.0f);
    tout_.push_back(timeout ? 1.0f : 0.0f);
    logp_.push_back(logp);
  }
  // Rows [begin, end) of a SAC replay buffer.
  void add_replay(const rl::OnlineBuffer& r, std::size_t begin, std::size_t end) {
    const auto& d = r.dims();
    detail::require(rl::OnlineBuffer::Dims{d.obs, d.act, d.qpos, d.qvel} == rl::OnlineBuffer::Dims{int(od_), int(ad_), int(nq_), int(nv_)}, "add_replay: dimensions differ");
    // data() + offset, not &v[offset]: a model without qpos/qvel dims has empty vectors
    for (std::size_t i = begin; i < end; ++i)
      add(r.observations().data() + i * od_, r.actions().data() + i * ad_, r.rewards()[i],
          r.next_observations().data() + i * od_, r.terminals()[i] != 0, r.timeouts()[i] != 0, r.log_probs()[i],
          r.qpos().data() + i * nq_, r.qvel().data() + i * nv_);
  }
  void append(const DatasetBuilder& o) {
    for (std::size_t i = 0; i < o.size(); ++i)
      add(o.obs_.data() + i * od_, o.act_.data() + i * ad_, o.rew_[i], o.next_.data() + i * od_, o.term_[i] != 0,
          o.tout_[i] != 0, o.logp_[i], o.qpos_.data() + i * nq_, o.qvel_.data() + i * nv_);
  }
  void truncate(std::size_t rows) {
    if (rows >= size()) return;
    obs_.resize(rows * od_);
    act_.resize(rows * ad_);
    next_.resize(rows * od_);
    qpos_.resize(rows * nq_);
    qvel_.resize(rows * nv_);
    for (auto* v : {&rew_, &term_, &tout_, &logp_}) v->resize(rows);
    while (!cut_.empty() && cut_.back() >= rows) cut_.pop_back();
  }
  // A cut episode ends with a timeout (it was truncated, not terminated); the row is
  // remembered, so that statistics of complete episodes leave the cut one out.
  void close_last_episode() {
    if (rew_.empty() || term_.back() != 0.0f || tout_.back() != 0.0f) return;  // it ended on its own
    tout_.back() = 1.0f;
    cut_.push_back(size() - 1);
  }
  // Whether row i ends an episode that close_last_episode cut short.
  [[nodiscard]] bool cut_at(std::size_t i) const { return std::binary_search(cut_.begin(), cut_.end(), i); }
  // Number of rows up to the end of the last episode that ended on its own.
  [[nodiscard]] std::size_t complete_rows() const { return complete_; }
  void mark_episode_end() { complete_ = size(); }
  // Undiscounted returns of the episodes that ended on their own.
  std::vector<double> episode_returns;

  [[nodiscard]] TransitionDataset build() const {
    TransitionDataset d;
    const std::size_t n = size();
    d.observations = xt::xtensor<float, 2>::from_shape({n, od_});
    d.actions = xt::xtensor<float, 2>::from_shape({n, ad_});
    d.next_observations = xt::xtensor<float, 2>::from_shape({n, od_});
    d.rewards = xt::xtensor<float, 1>::from_shape({n});
    d.terminals = xt::xtensor<float, 1>::from_shape({n});
    d.timeouts = xt::xtensor<float, 1>::from_shape({n});
    std::copy(obs_.begin(), obs_.end(), d.observations.data());
    std::copy(act_.begin(), act_.end(), d.actions.data());
    std::copy(next_.begin(), next_.end(), d.next_observations.data());
    std::copy(rew_.begin(), rew_.end(), d.rewards.data());
    std::copy(term_.begin(), term_.end(), d.terminals.data());
    std::copy(tout_.begin(), tout_.end(), d.timeouts->data());
    d.extras["infos/qpos"] = {ExtraArray::Kind::float64, {n, nq_}, qpos_, {}};
    d.extras["infos/qvel"] = {ExtraArray::Kind::float64, {n, nv_}, qvel_, {}};
    d.extras["infos/action_log_probs"] = {ExtraArray::Kind::float32, {n}, {logp_.begin(), logp_.end()}, {}};
    return d;
  }

 private:
  std::size_t od_, ad_, nq_, nv_;
  std::vector<float> obs_, act_, next_, rew_, term_, tout_, logp_;
  std::vector<double> qpos_, qvel_;
  std::size_t complete_ = 0;
  std::vector<std::size_t> cut_;  // rows ending a cut episode, increasing
};

// The episodes of rows [0, end) of a replay buffer as [begin, end) ranges: each ends at a
// terminal or timeout row, the last one at `end` (an episode still running there).
inline std::vector<std::pair<std::size_t, std::size_t>> replay_episodes(const rl::OnlineBuffer& r, std::size_t end) {
  std::vector<std::pair<std::size_t, std::size_t>> eps;
  std::size_t begin = 0;
  for (std::size_t i = 0; i < end; ++i)
    if (r.terminals()[i] != 0 || r.timeouts()[i] != 0 || i + 1 == end) {
      eps.emplace_back(begin, i + 1);
      begin = i + 1;
    }
  return eps;
}

// D4RL's medium-replay is the whole replay buffer up to the medium policy (rows [0, end)).
// `rows` of it are whole episodes drawn uniformly without replacement and kept in buffer
// order, the episode drawn last cut to fit: the mix of uniform-random, early and near-medium
// data stays D4RL's at any size (the first `rows` rows would be uniform actions alone for
// rows <= the 5000 random steps).
inline void add_replay_episodes(DatasetBuilder& out, const rl::OnlineBuffer& r, std::size_t end, std::size_t rows,
                                Rng rng) {
  const auto eps = replay_episodes(r, end);
  std::vector<std::size_t> order(eps.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::size_t picked = 0, total = 0;
  for (; picked < order.size() && total < rows; ++picked) {  // a partial Fisher-Yates shuffle
    std::swap(order[picked], order[picked + rng.below(order.size() - picked)]);
    total += eps[order[picked]].second - eps[order[picked]].first;
  }
  detail::require(total >= rows, "add_replay_episodes: the buffer holds fewer rows than asked");
  const std::size_t last = order[picked - 1], excess = total - rows;
  std::vector<std::size_t> chosen(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(picked));
  std::sort(chosen.begin(), chosen.end());
  for (std::size_t e : chosen) {
    const auto [b, f] = eps[e];
    out.add_replay(r, b, e == last ? f - excess : f);
    out.close_last_episode();  // a cut, or the episode still running at `end`
  }
}

// Logs `rows` transitions of `policy` (a callable (obs, rng, &logp) -> action, returning an
// Eigen vector) in fresh episodes of `proto`, resetting with rng.
template <class Policy>
void log_episodes(const env::GymEnv& proto, Policy&& policy, std::size_t rows, Rng& rng, DatasetBuilder& out,
                  const std::string& label, bool progress) {
  env::GymEnv e = proto;
  const int nq = e.model()->nq, nv = e.model()->nv;
  Progress bar("log " + label, static_cast<long long>(rows), progress);
  const std::size_t start = out.size(), target = start + rows;
  Eigen::VectorXf obs_f(e.obs_dim()), next_f(e.obs_dim()), a_f(e.act_dim());
  while (out.size() < target) {
    Eigen::VectorXd obs = e.reset(rng);
    double ret = 0;
    for (;;) {
      float logp = 0;
      const Eigen::VectorXd a = policy(obs, rng, logp);
      const std::vector<double> qpos(e.data()->qpos, e.data()->qpos + nq), qvel(e.data()->qvel, e.data()->qvel + nv);
      const env::StepResult r = e.step(a);
      obs_f = obs.cast<float>();
      next_f = r.obs.cast<float>();
      a_f = a.cast<float>();
      // collect_data.py checks the time limit first: `if t == max_path: timeout elif done: terminal`
      const bool at_limit = e.elapsed_steps() >= e.max_episode_steps();
      out.add(obs_f.data(), a_f.data(), static_cast<float>(r.reward), next_f.data(), r.terminal && !at_limit,
              r.timeout || at_limit, logp, qpos.data(), qvel.data());
      ret += r.reward;
      if (r.done()) {
        out.episode_returns.push_back(ret);
        out.mark_episode_end();
        break;
      }
      if (out.size() == target) {
        out.close_last_episode();
        break;
      }
      obs = r.obs;
    }
    bar.update(static_cast<long long>(out.size() - start));
  }
  bar.finish();
}

// Uniform actions in the env's box, log-probability -sum log(high - low).
inline auto uniform_policy(const env::GymEnv& e) {
  const Eigen::VectorXd lo = e.action_low(), hi = e.action_high();
  const float logp = -static_cast<float>((hi - lo).array().log().sum());
  return [lo, hi, logp](const Eigen::VectorXd&, Rng& rng, float& lp) {
    Eigen::VectorXd a(lo.size());
    for (Eigen::Index k = 0; k < a.size(); ++k) a[k] = rng.uniform(lo[k], hi[k]);
    lp = logp;
    return a;
  };
}

// Stochastic actions of a saved SAC policy (D4RL logs distr.sample()).
class StochasticPolicy {
 public:
  StochasticPolicy(const env::GymEnv& e, int hidden, const std::filesystem::path& file)
      : init_(0), pi_(e.obs_dim(), e.act_dim(), static_cast<float>(e.action_high()[0]), init_, {hidden, 2}),
        point_(load_policy(file, pi_)) {}
  Eigen::VectorXd operator()(const Eigen::VectorXd& obs, Rng& rng, float& logp) {
    const otdf::RowMatrix<float>& a = rl::policy_act(pi_, obs, &rng, &logp, row_);
    return a.row(0).transpose().cast<double>();
  }
  [[nodiscard]] const EvalPoint& point() const { return point_; }

 private:
  Rng init_;
  nn::TanhGaussianPolicy<float> pi_;
  EvalPoint point_;
  otdf::RowMatrix<float> row_;
};

// The medium policy: among the evaluation points at or after `min_step` (0 for `medium`)
// up to and including the first one that reaches the medium level (where D4RL stopped
// training early), the one closest to the level (earliest on ties). The choice does not
// depend on how far the run went afterwards. medium-replay passes min_step = its size, so
// the buffer up to its policy holds the requested rows even when SAC reaches the level
// sooner than D4RL's agent did (a 10^5-row HalfCheetah medium-replay, medium at 85k steps).
inline const EvalPoint& select_medium(const std::vector<EvalPoint>& evals, double level,
                                          long long min_step = 0) {
  const EvalPoint* best = nullptr;
  for (const auto& e : evals) {
    if (e.step < min_step) continue;
    if (!best || std::abs(e.eval_normalized - level) < std::abs(best->eval_normalized - level)) best = &e;
    if (e.eval_normalized >= level) break;
  }
  detail::require(best != nullptr, "select_medium: no evaluation point at or after step " + std::to_string(min_step));
  return *best;
}

inline void set_attr(TransitionDataset& d, const std::string& k, const std::string& v) {
  d.root_attributes[k] = {ExtraArray::Kind::string, {}, {}, v};
}
inline void set_numbers(TransitionDataset& d, const std::string& k, std::vector<double> v,
                        ExtraArray::Kind kind = ExtraArray::Kind::float64) {
  const std::vector<std::size_t> shape = v.size() == 1 ? std::vector<std::size_t>{} : std::vector<std::size_t>{v.size()};
  d.root_attributes[k] = {kind, shape, std::move(v), {}};
}
// Integer attributes (seeds, counts) are written as int64, as D4RL and the official files do.
inline void set_integers(TransitionDataset& d, const std::string& k, std::vector<double> v) {
  set_numbers(d, k, std::move(v), ExtraArray::Kind::int64);
}
// D4RL's metadata/ group as the official OTDF target files carry it: metadata/algorithm
// (string) and metadata/seed (int64 scalar).
inline void set_metadata(TransitionDataset& d, const std::string& algorithm, std::uint64_t seed) {
  d.extras["metadata/algorithm"] = {ExtraArray::Kind::string, {}, {}, algorithm};
  d.extras["metadata/seed"] = {ExtraArray::Kind::int64, {}, {static_cast<double>(seed)}, {}};
}

// Evaluation return (and the medium level) against environment steps.
inline void write_learning_curve(const std::filesystem::path& path, const std::vector<EvalPoint>& evals,
                                 const CollectConfig& cfg) {
  io::Series eval{"evaluation (deterministic, 5 episodes)", {}, {}, {}, {}};
  io::Series train{"training episodes (stochastic)", {}, {}, {}, {}};
  for (const auto& e : evals) {
    eval.x.push_back(static_cast<double>(e.step));
    eval.y.push_back(e.eval_return);
    train.x.push_back(static_cast<double>(e.step));
    train.y.push_back(e.train_return);
  }
  const auto ref = env::reference_scores(cfg.robot, domain_of(cfg.shift));
  io::PlotOptions o;
  o.title = std::string("SAC ") + env::robot_name(cfg.robot) + " (shift " + cfg.shift + ", seed " +
            std::to_string(cfg.seed) + ")";
  o.x_label = "environment steps";
  o.y_label = "return";
  char level[80];
  std::snprintf(level, sizeof level, "D4RL medium level (normalized score %.0f)", medium_level(cfg.robot));
  o.hlines = {{ref.min + medium_level(cfg.robot) / 100.0 * (ref.max - ref.min), level}};
  io::write_svg({eval, train}, o, path);
}

// Makes the dataset of cfg.recipe (training or resuming the SAC run when it needs one).
inline TransitionDataset collect_dataset(const CollectConfig& cfg) {
  detail::require(cfg.size > 0, "--size must be positive");
  const env::GymEnv proto = env::make_env(cfg.robot, cfg.shift);
  const env::Domain dom = domain_of(cfg.shift);
  const auto norm = [&](double r) { return env::normalized_score(cfg.robot, dom, r); };
  const int nq = proto.model()->nq, nv = proto.model()->nv;
  DatasetBuilder out(proto.obs_dim(), proto.act_dim(), nq, nv);
  const Rng base(cfg.seed);
  std::vector<double> policy_step, policy_return;
  std::string algorithm = "SAC";

  SacRunConfig rc = sac_run_config(cfg);
  std::vector<EvalPoint> evals;
  std::unique_ptr<SacRun<env::GymEnv>> run;
  const double level = medium_level(cfg.robot);
  // medium-replay needs its policy at or after `size` steps (see select_medium).
  const long long replay_min_step = cfg.recipe == Recipe::medium_replay ? static_cast<long long>(cfg.size) : 0;
  if (cfg.recipe == Recipe::medium || cfg.recipe == Recipe::medium_replay)
    rc.stop_when = [level, replay_min_step](const EvalPoint& p) {
      return p.eval_normalized >= level && p.step >= replay_min_step;
    };
  // The buffer holds one row per SAC step: a larger medium-replay is refused before training.
  if (cfg.recipe == Recipe::medium_replay && static_cast<long long>(cfg.size) > cfg.sac_steps)
    throw DataError("medium-replay --size " + std::to_string(cfg.size) + " needs at least as many SAC steps (--sac-steps " +
                    std::to_string(cfg.sac_steps) + " gives a buffer of " + std::to_string(cfg.sac_steps) + " transitions)");
  if (cfg.recipe != Recipe::random) {
    run = std::make_unique<SacRun<env::GymEnv>>(proto, rc);
    run->run();
    evals = run->evals();
    write_learning_curve(rc.dir / "curve.svg", evals, cfg);
  }
  auto log_policy = [&](const EvalPoint& p, std::size_t rows, Rng rng, const char* label) {
    StochasticPolicy pi(proto, cfg.hidden, run->policy_path(p.step));
    log_episodes(proto, pi, rows, rng, out, label, cfg.progress);
    policy_step.push_back(static_cast<double>(p.step));
    policy_return.push_back(p.eval_return);
  };
  switch (cfg.recipe) {
    case Recipe::random: {
      Rng rng = base.fork(10);
      log_episodes(proto, uniform_policy(proto), cfg.size, rng, out, "random", cfg.progress);
      algorithm = "uniform random";
      double s = 0;
      for (double r : out.episode_returns) s += r;
      policy_step.push_back(0);
      policy_return.push_back(out.episode_returns.empty() ? std::numeric_limits<double>::quiet_NaN()
                                                          : s / static_cast<double>(out.episode_returns.size()));
      break;
    }
    case Recipe::medium: log_policy(select_medium(evals, level), cfg.size, base.fork(11), "medium"); break;
    case Recipe::expert: log_policy(evals.back(), cfg.size, base.fork(13), "expert"); break;
    case Recipe::medium_expert: {
      log_policy(select_medium(evals, level), cfg.size / 2, base.fork(11), "medium");
      if (out.complete_rows() > 0) out.truncate(out.complete_rows());  // stitch after a complete episode
      log_policy(evals.back(), cfg.size - out.size(), base.fork(13), "expert");
      break;
    }
    case Recipe::medium_replay: {
      const auto avail = static_cast<std::size_t>(run->replay().size());
      if (cfg.size > avail)
        throw DataError("the SAC run ended with " + std::to_string(avail) + " transitions (--sac-steps " +
                        std::to_string(cfg.sac_steps) + "); medium-replay --size " + std::to_string(cfg.size) +
                        " needs a larger --sac-steps");
      const EvalPoint& m = select_medium(evals, level, replay_min_step);  // at or after step --size
      add_replay_episodes(out, run->replay(), std::min(avail, static_cast<std::size_t>(m.step)), cfg.size,
                          base.fork(12));
      policy_step.push_back(static_cast<double>(m.step));
      policy_return.push_back(m.eval_return);
      algorithm = "SAC replay buffer";
      break;
    }
  }
  if (cfg.progress && cfg.recipe != Recipe::random && cfg.recipe != Recipe::expert &&
      std::abs(norm(policy_return.front()) - level) > 5.0)
    std::fprintf(stderr, "collect: warning: the medium policy scores %.1f, the medium level is %.1f "
                 "(train longer with --sac-steps)\n", norm(policy_return.front()), level);

  TransitionDataset d = out.build();
  std::vector<double> normalized;
  for (double r : policy_return) normalized.push_back(norm(r));
  double data_ret = 0;
  std::vector<double> ep;
  // Returns of the complete episodes in the file (replay data: recomputed from the rows); an
  // episode cut at the row budget is not one.
  {
    double acc = 0;
    for (std::size_t i = 0; i < d.size(); ++i) {
      acc += static_cast<double>(d.rewards(i));
      if (d.terminals(i) != 0 || (*d.timeouts)(i) != 0) {
        if (!out.cut_at(i)) ep.push_back(acc);
        acc = 0;
      }
    }
    for (double r : ep) data_ret += r;
    data_ret = ep.empty() ? std::numeric_limits<double>::quiet_NaN() : data_ret / static_cast<double>(ep.size());
  }
  set_attr(d, "env", env::robot_name(cfg.robot));
  set_attr(d, "shift", cfg.shift);
  set_attr(d, "recipe", to_string(cfg.recipe));
  set_attr(d, "algorithm", algorithm);
  set_attr(d, "library_version", std::string("otdf ") + version_string);
  for (const auto& [key, value] : build_info_fields()) set_attr(d, key, value);  // ISA, arithmetic, CPU
  set_metadata(d, algorithm, cfg.seed);
  set_integers(d, "seed", {static_cast<double>(cfg.seed)});
  set_integers(d, "sac_steps", {cfg.recipe == Recipe::random ? 0.0 : static_cast<double>(cfg.sac_steps)});
  set_numbers(d, "medium_level", {level});
  set_integers(d, "policy_step", policy_step);
  set_numbers(d, "policy_return", policy_return);
  set_numbers(d, "policy_return_normalized", normalized);
  set_numbers(d, "data_return", {data_ret});
  set_numbers(d, "data_return_normalized", {norm(data_ret)});
  set_integers(d, "episodes", {static_cast<double>(ep.size())});
  return d;
}

}  // namespace otdf::collect
