#pragma once
// Replay buffer of an online run, kept in insertion order (it never overwrites: D4RL's
// medium-replay is "everything seen up to the medium policy", a prefix of this buffer).
// Besides the transition it stores what the D4RL datasets carry per row: the log-probability
// of the action taken and the simulator state (qpos, qvel) *before* the step.
//
// Persistence is append-only: save_segment(path, begin, end) writes rows [begin, end) as one
// atomic checkpoint file, so a run writes each row once and a resumed run reloads the
// segments listed by its run state.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::rl {

// A minibatch in the layout the SAC update consumes.
template <class T = float>
struct TransitionBatch {
  otdf::RowMatrix<T> obs, act, next_obs;
  otdf::Vector<T> reward, terminal;  // terminal: 1 = the MDP ended (timeouts bootstrap)
};

class OnlineBuffer {
 public:
  struct Dims {
    int obs = 0, act = 0, qpos = 0, qvel = 0;
    bool operator==(const Dims&) const = default;
  };

  OnlineBuffer() = default;
  explicit OnlineBuffer(Dims d) : dims_(d) {
    detail::require(d.obs > 0 && d.act > 0 && d.qpos >= 0 && d.qvel >= 0, "OnlineBuffer: bad dimensions");
  }

  [[nodiscard]] const Dims& dims() const { return dims_; }
  [[nodiscard]] std::size_t size() const { return reward_.size(); }
  void reserve(std::size_t rows) {
    obs_.reserve(rows * static_cast<std::size_t>(dims_.obs));
    next_obs_.reserve(rows * static_cast<std::size_t>(dims_.obs));
    act_.reserve(rows * static_cast<std::size_t>(dims_.act));
    qpos_.reserve(rows * static_cast<std::size_t>(dims_.qpos));
    qvel_.reserve(rows * static_cast<std::size_t>(dims_.qvel));
    for (auto* v : {&reward_, &terminal_, &timeout_, &logp_}) v->reserve(rows);
  }

  // Pointers must hold the buffer's dimensions (qpos/qvel may be null when their dims are 0).
  void add(const float* obs, const float* act, float reward, const float* next_obs, bool terminal, bool timeout,
           float logp, const double* qpos = nullptr, const double* qvel = nullptr) {
    obs_.insert(obs_.end(), obs, obs + dims_.obs);
    act_.insert(act_.end(), act, act + dims_.act);
    next_obs_.insert(next_obs_.end(), next_obs, next_obs + dims_.obs);
    detail::require((qpos || !dims_.qpos) && (qvel || !dims_.qvel), "OnlineBuffer::add: missing qpos/qvel");
    if (qpos && dims_.qpos) qpos_.insert(qpos_.end(), qpos, qpos + dims_.qpos);
    if (qvel && dims_.qvel) qvel_.insert(qvel_.end(), qvel, qvel + dims_.qvel);
    reward_.push_back(reward);
    terminal_.push_back(terminal ? 1.0f : 0.0f);
    timeout_.push_back(timeout ? 1.0f : 0.0f);
    logp_.push_back(logp);
  }

  // Uniform minibatch with replacement; row indices drawn in order with rng.below(size).
  template <class T>
  void sample(Eigen::Index batch, Rng& rng, TransitionBatch<T>& b) const {
    detail::require(size() > 0, "OnlineBuffer::sample: the buffer is empty");
    const Eigen::Index O = dims_.obs, A = dims_.act;
    otdf::ensure_shape(b.obs, batch, O);
    otdf::ensure_shape(b.next_obs, batch, O);
    otdf::ensure_shape(b.act, batch, A);
    b.reward.resize(batch);
    b.terminal.resize(batch);
    for (Eigen::Index i = 0; i < batch; ++i) {
      const auto k = static_cast<Eigen::Index>(rng.below(size()));
      b.obs.row(i) = row(obs_, k, O).template cast<T>();
      b.next_obs.row(i) = row(next_obs_, k, O).template cast<T>();
      b.act.row(i) = row(act_, k, A).template cast<T>();
      b.reward[i] = static_cast<T>(reward_[static_cast<std::size_t>(k)]);
      b.terminal[i] = static_cast<T>(terminal_[static_cast<std::size_t>(k)]);
    }
  }

  // Row-major column blocks (row = transition), for writing datasets.
  [[nodiscard]] const std::vector<float>& observations() const { return obs_; }
  [[nodiscard]] const std::vector<float>& actions() const { return act_; }
  [[nodiscard]] const std::vector<float>& next_observations() const { return next_obs_; }
  [[nodiscard]] const std::vector<float>& rewards() const { return reward_; }
  [[nodiscard]] const std::vector<float>& terminals() const { return terminal_; }
  [[nodiscard]] const std::vector<float>& timeouts() const { return timeout_; }
  [[nodiscard]] const std::vector<float>& log_probs() const { return logp_; }
  [[nodiscard]] const std::vector<double>& qpos() const { return qpos_; }
  [[nodiscard]] const std::vector<double>& qvel() const { return qvel_; }

  // ---- persistence --------------------------------------------------------------------
  void save_segment(const std::filesystem::path& path, std::size_t begin, std::size_t end) const {
    detail::require(begin <= end && end <= size(), "OnlineBuffer::save_segment: bad row range");
    nn::Checkpoint ck;
    ck.put_scalar("begin", static_cast<std::int64_t>(begin));
    put_rows(ck, "obs", obs_, begin, end, dims_.obs);
    put_rows(ck, "act", act_, begin, end, dims_.act);
    put_rows(ck, "next_obs", next_obs_, begin, end, dims_.obs);
    put_rows(ck, "qpos", qpos_, begin, end, dims_.qpos);
    put_rows(ck, "qvel", qvel_, begin, end, dims_.qvel);
    put_rows(ck, "reward", reward_, begin, end, 1);
    put_rows(ck, "terminal", terminal_, begin, end, 1);
    put_rows(ck, "timeout", timeout_, begin, end, 1);
    put_rows(ck, "logp", logp_, begin, end, 1);
    ck.save(path);
  }

  // Appends a segment; its first row must be the next row of the buffer.
  void load_segment(const std::filesystem::path& path) {
    const auto ck = nn::Checkpoint::load(path);
    const auto begin = ck.get_scalar<std::int64_t>("begin");
    if (begin != static_cast<std::int64_t>(size()))
      throw DataError("'" + path.string() + "': replay segment starts at row " + std::to_string(begin) +
                      ", the buffer has " + std::to_string(size()) + " rows");
    const auto n = static_cast<std::size_t>(ck.tensor("reward").shape.at(0));
    get_rows(ck, "obs", obs_, n, dims_.obs);
    get_rows(ck, "act", act_, n, dims_.act);
    get_rows(ck, "next_obs", next_obs_, n, dims_.obs);
    get_rows(ck, "qpos", qpos_, n, dims_.qpos);
    get_rows(ck, "qvel", qvel_, n, dims_.qvel);
    get_rows(ck, "reward", reward_, n, 1);
    get_rows(ck, "terminal", terminal_, n, 1);
    get_rows(ck, "timeout", timeout_, n, 1);
    get_rows(ck, "logp", logp_, n, 1);
  }

  // Keeps the first `rows` rows (a resumed run drops what came after its last checkpoint).
  void truncate(std::size_t rows) {
    if (rows >= size()) return;
    obs_.resize(rows * static_cast<std::size_t>(dims_.obs));
    next_obs_.resize(rows * static_cast<std::size_t>(dims_.obs));
    act_.resize(rows * static_cast<std::size_t>(dims_.act));
    qpos_.resize(rows * static_cast<std::size_t>(dims_.qpos));
    qvel_.resize(rows * static_cast<std::size_t>(dims_.qvel));
    for (auto* v : {&reward_, &terminal_, &timeout_, &logp_}) v->resize(rows);
  }

 private:
  static Eigen::Map<const Eigen::RowVectorXf> row(const std::vector<float>& v, Eigen::Index k, Eigen::Index w) {
    return {v.data() + k * w, w};
  }
  template <class S>
  static void put_rows(nn::Checkpoint& ck, const std::string& name, const std::vector<S>& v, std::size_t b,
                       std::size_t e, int w) {
    const auto W = static_cast<std::size_t>(w);
    ck.put(name, v.data() + b * W, nn::Shape{static_cast<std::int64_t>(e - b), w});
  }
  template <class S>
  static void get_rows(const nn::Checkpoint& ck, const std::string& name, std::vector<S>& v, std::size_t n, int w) {
    const std::size_t old = v.size();
    v.resize(old + n * static_cast<std::size_t>(w));
    ck.get(name, v.data() + old, nn::Shape{static_cast<std::int64_t>(n), w});
  }

  Dims dims_;
  std::vector<float> obs_, act_, next_obs_, reward_, terminal_, timeout_, logp_;
  std::vector<double> qpos_, qvel_;
};

}  // namespace otdf::rl
