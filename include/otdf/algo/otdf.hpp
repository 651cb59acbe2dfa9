#pragma once
// OTDF (Lyu et al., ICLR 2025) composed at compile time from three policies:
//   using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>>;
//   Backbone  : the offline-RL algorithm (rl::IQL, rl::TD3BC, rl::CQL),
//   Behavior  : the target-domain dataset model log beta_hat(a|s) (behavior::CVAE, ...),
//   FilterRule: the per-batch source selection (ot::TopFractionFilter: OTDF;
//               ot::ThresholdClampFilter: UOTDF).
// One training step (algorithms.md §1.7, §2.3): sample B source and B target transitions
// (uniform with replacement, source first), run the filter rule on the source batch's OT
// scores, weight the kept source rows (target rows weight 1), train the backbone on
// [source_kept ; target] and add -reg_weight * mean log beta_hat(pi~(s)|s) to the actor loss.
// The paper's baselines and ablations are configurations of the same agent (AgentConfig::algo,
// proportion, weighted, reg_weight), not copies.
#include <algorithm>
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "otdf/behavior/concepts.hpp"
#include "otdf/behavior/cvae.hpp"
#include "otdf/behavior/gaussian.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset.hpp"
#include "otdf/data/features.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/ot/filtering.hpp"
#include "otdf/rl/backbone.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/replay.hpp"

namespace otdf::algo {

using rl::Index;
using nn::ConstMatrixRef;
using nn::Matrix;
using nn::Vector;

// Which data and which OTDF parts a run uses.
//   otdf    : source + target, filter rule on OT scores, weights, dataset constraint
//   uotdf   : the same parts with the UOTDF rule (use algo::UOTDF, ThresholdClampFilter)
//   iql     : target data only, no constraint (the paper's "IQL" baseline, for any backbone)
//   iql_star: source + target, no filter, no weights, no constraint ("IQL*")
enum class Algo { otdf, uotdf, iql, iql_star };

inline Algo parse_algo(std::string_view s) {
  if (s == "otdf") return Algo::otdf;
  if (s == "uotdf") return Algo::uotdf;
  if (s == "iql") return Algo::iql;
  if (s == "iql-star" || s == "iql_star") return Algo::iql_star;
  throw InvalidArgument("algo must be otdf, uotdf, iql or iql-star, got '" + std::string(s) + "'");
}
inline const char* to_string(Algo a) {
  switch (a) {
    case Algo::otdf: return "otdf";
    case Algo::uotdf: return "uotdf";
    case Algo::iql: return "iql";
    case Algo::iql_star: return "iql-star";
  }
  return "?";
}

// The policy coefficient lambda per task: 0.1 for the HalfCheetah kinematic task (official
// run.sh), 0.5 otherwise (official default; other per-task values are unpublished in code).
inline double default_reg_weight(std::string_view robot, std::string_view shift) {
  return robot == "halfcheetah" && shift == "kinematic" ? 0.1 : 0.5;
}

struct AgentConfig {
  Algo algo = Algo::otdf;
  Index batch = 128;          // per domain
  double proportion = 0.8;    // xi of TopFractionFilter (the value the official code runs with)
  bool weighted = true;       // exp(normalized score) weights on the kept source rows
  double reg_weight = 0.5;    // see default_reg_weight
  double uotdf_threshold = 1.0, uotdf_clamp = 5.0;  // ThresholdClampFilter
  // Reproduces the official UOTDF broadcasting quirk: every row gets the batch's mean weight
  // (its (2B,1,1) weight times (2B,1) errors averages to mean(w) * mean(err^2)). Off: per sample.
  bool broadcast_mean_weight = false;
  double max_action = 1.0;
  data::NextObs source_next_obs = data::NextObs::stored;
  data::NextObs target_next_obs = data::NextObs::stored;  // shifted: the official target loader
  bool normalize_states = false;  // CORL (s - mean) / (std + 1e-3) over the training data
  // Threads of the behavior model's log-likelihood (0: all OpenMP threads) and of the
  // backbone's small GEMMs (230 x 256 matrices gain little from threads and lose a lot when
  // cores are shared, so 1 by default). Results depend only on these counts.
  int threads = 0;
  int backbone_threads = 1;
  behavior::FitConfig behavior_fit{};  // 1e4 steps, batch 128, lr 1e-3

  [[nodiscard]] bool uses_source() const { return algo != Algo::iql; }
  [[nodiscard]] bool filters() const { return algo == Algo::otdf || algo == Algo::uotdf; }
  [[nodiscard]] bool constrained() const { return filters() && reg_weight != 0.0; }
  void validate() const {
    detail::require(batch > 0, "batch must be positive");
    detail::require(proportion > 0 && proportion <= 1, "proportion must be in (0, 1]");
    detail::require(reg_weight >= 0, "reg_weight must be >= 0");
    detail::require(max_action > 0, "max_action must be positive");
    detail::require(threads >= 0 && backbone_threads >= 0, "thread counts must be >= 0");
  }
};

// ---- how each policy is built from the configuration -----------------------------------
template <class M>
struct BehaviorTraits {
  using Config = std::monostate;
};
template <class T, class E>
struct BehaviorTraits<behavior::CVAE<T, E>> {
  using Config = behavior::CvaeConfig;
  static behavior::CVAE<T, E> make(Index s, Index a, double max_action, Rng& rng, const Config& c) {
    return behavior::CVAE<T, E>(s, a, static_cast<T>(max_action), rng, c);
  }
};
template <class T>
struct BehaviorTraits<behavior::GaussianBehavior<T>> {
  using Config = nn::HiddenLayers;
  static behavior::GaussianBehavior<T> make(Index s, Index a, double, Rng& rng, const Config& c) {
    return behavior::GaussianBehavior<T>(s, a, rng, c);
  }
};

template <class F>
F make_filter_rule(const AgentConfig& c) {
  if constexpr (std::is_same_v<F, ot::TopFractionFilter>) return F{c.proportion, c.weighted};
  else if constexpr (std::is_same_v<F, ot::ThresholdClampFilter>) return F{c.uotdf_threshold, c.uotdf_clamp};
  else return F{};
}

// -reg_weight * mean_i log beta_hat(a_i | s_i) and its gradient w.r.t. a (the dataset
// constraint; the behavior model is frozen, only the action is differentiated).
template <behavior::BehaviorModel M>
struct DatasetConstraint {
  using T = typename M::Scalar;
  M* model = nullptr;
  Rng* rng = nullptr;
  T reg_weight = 0;
  T mean_log_prob = 0;
  int threads = 0;  // OpenMP threads of the model's log-likelihood (0: all)
  [[nodiscard]] bool active() const { return reg_weight != T(0); }
  T operator()(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Matrix<T>& d_actions) {
    const ThreadScope scope(threads);
    const Vector<T>& lp = model->log_prob(states, actions, *rng, &d_actions);
    const T B = static_cast<T>(states.rows());
    mean_log_prob = lp.mean();
    d_actions *= -reg_weight / B;
    return -reg_weight * mean_log_prob;
  }
};

// What one step did, for logging.
struct StepStats {
  rl::StepLosses losses;
  Index source_kept = 0;            // source rows in the step's batch
  Index batch_rows = 0;             // source_kept + target rows
  double mean_source_weight = 0;    // over the kept source rows (0 when none)
  double mean_log_prob = rl::StepLosses::none;  // mean log beta_hat(pi~(s)|s) when constrained
};

template <rl::Backbone B, behavior::BehaviorModel M = behavior::CVAE<typename B::Scalar>,
          ot::BatchFilterRule F = ot::TopFractionFilter>
class OTDF {
 public:
  using T = typename B::Scalar;
  using Backbone = B;
  using Behavior = M;
  using FilterRule = F;
  static_assert(std::is_same_v<T, typename M::Scalar>, "backbone and behavior model must share the scalar type");

  struct Config {
    AgentConfig agent{};
    typename B::Config backbone{};
    typename BehaviorTraits<M>::Config behavior{};
  };

  OTDF(const data::TransitionDataset& source, const data::TransitionDataset& target, std::vector<double> scores,
       const Config& cfg, std::uint64_t seed)
      : cfg_(validated(cfg)),
        rng_(seed),
        target_(target, cfg.agent.target_next_obs, "target dataset"),
        source_(cfg.agent.uses_source() ? rl::TransitionBuffer<T>(source, cfg.agent.source_next_obs, "source dataset")
                                        : rl::TransitionBuffer<T>()),
        scores_(std::move(scores)),
        backbone_(target_.state_dim(), target_.action_dim(), static_cast<T>(cfg.agent.max_action),
                  cfg.backbone, rng_),
        model_(BehaviorTraits<M>::make(target_.state_dim(), target_.action_dim(), cfg.agent.max_action, rng_,
                                       cfg.behavior)),
        rule_(make_filter_rule<F>(cfg.agent)),
        model_threads_(resolve_threads(cfg.agent.threads)) {
    if (cfg_.agent.uses_source()) {
      if (source_.state_dim() != target_.state_dim() || source_.action_dim() != target_.action_dim())
        throw DataError("source and target datasets differ in state or action dimension");
    }
    if (cfg_.agent.filters() && static_cast<Index>(scores_.size()) != source_.size())
      throw DataError("OT scores: " + std::to_string(scores_.size()) + " values for " +
                      std::to_string(source_.size()) + " source transitions");
    if (cfg_.agent.algo == Algo::uotdf && std::is_same_v<F, ot::TopFractionFilter>)
      throw InvalidArgument("algo uotdf needs the UOTDF filter rule (otdf::algo::UOTDF<...>)");
    if (cfg_.agent.normalize_states) {
      std::vector<const rl::TransitionBuffer<T>*> bufs{&target_};
      if (cfg_.agent.uses_source()) bufs.push_back(&source_);
      normalizer_ = rl::state_statistics<T>(bufs);
      target_.normalize(normalizer_);
      if (cfg_.agent.uses_source()) source_.normalize(normalizer_);
    }
  }
  OTDF(const OTDF&) = delete;
  OTDF& operator=(const OTDF&) = delete;

  // Pre-trains the behavior model on the target data (skipped when the run has no
  // constraint). progress(done, total) is called every 100 steps, on_step(step, loss) after
  // every step (see behavior::FitConfig::on_step).
  behavior::FitResult pretrain_behavior(const std::function<void(long long, long long)>& progress = {},
                                        const std::function<void(long long, double)>& on_step = {}) {
    behavior::FitResult r;
    if (!cfg_.agent.constrained()) return r;
    const behavior::FitConfig& fc = cfg_.agent.behavior_fit;
    constexpr long long chunk = 100;  // fitting in chunks draws the same stream as one call
    double tail = 0;
    const ThreadScope scope(model_threads_);
    for (long long done = 0; done < fc.steps;) {
      behavior::FitConfig part = fc;
      part.steps = std::min(chunk, fc.steps - done);
      if (on_step) part.on_step = [&on_step, done](long long t, double loss) { on_step(done + t, loss); };
      r = model_.fit(target_.states(), target_.actions(), rng_, part);
      done += part.steps;
      tail = r.final_loss;
      if (progress) progress(done, fc.steps);
    }
    behavior_pretrained_ = true;
    return {tail, fc.steps};
  }

  StepStats train_step() {
    const AgentConfig& c = cfg_.agent;
    StepStats st;
    Index n_src = 0;
    if (c.uses_source()) {
      rl::sample_rows(rng_, source_.size(), c.batch, src_rows_);
      n_src = select_source();
    }
    rl::sample_rows(rng_, target_.size(), c.batch, tar_rows_);
    batch_.resize(n_src + c.batch, target_.state_dim(), target_.action_dim());
    if (n_src) source_.gather(kept_rows_, kept_weights_, batch_, 0);
    target_.gather(tar_rows_, {}, batch_, n_src);
    if (c.broadcast_mean_weight) batch_.weights.setConstant(batch_.weights.mean());

    constraint_ = {&model_, &rng_, c.constrained() ? static_cast<T>(c.reg_weight) : T(0), T(0), model_threads_};
    {
      const ThreadScope scope(c.backbone_threads);
      st.losses = backbone_.train_step(batch_, rng_, constraint_);
    }
    if (constraint_.active()) st.mean_log_prob = static_cast<double>(constraint_.mean_log_prob);
    st.source_kept = n_src;
    st.batch_rows = batch_.rows();
    double wsum = 0;
    for (double w : kept_weights_) wsum += w;
    st.mean_source_weight = n_src ? wsum / static_cast<double>(n_src) : 0.0;
    ++steps_;
    return st;
  }

  // Deterministic policy actions for a batch of raw observations.
  const Matrix<T>& policy_action(const ConstMatrixRef<T>& obs) {
    if (!normalizer_.active()) return backbone_.act(obs);
    obs_ = obs;
    normalizer_.apply(obs_);
    return backbone_.act(obs_);
  }

  // ---- complete training state -------------------------------------------------------
  void save(const std::filesystem::path& path) {
    nn::Checkpoint ck;
    save(ck);
    ck.save(path);
  }
  void load(const std::filesystem::path& path) { load(nn::Checkpoint::load(path)); }

  void save(nn::Checkpoint& ck) {
    backbone_.save(ck, "backbone");
    save_behavior(ck, "behavior");
    ck.put_rng("agent.rng", rng_);
    ck.put_scalar("agent.steps", static_cast<std::int64_t>(steps_));
    ck.put_scalar("agent.behavior_pretrained", static_cast<std::int64_t>(behavior_pretrained_));
    ck.put_scalar("agent.source_rows", static_cast<std::int64_t>(source_.size()));
    ck.put_scalar("agent.target_rows", static_cast<std::int64_t>(target_.size()));
  }
  void load(const nn::Checkpoint& ck) {
    if (ck.get_scalar<std::int64_t>("agent.source_rows") != source_.size() ||
        ck.get_scalar<std::int64_t>("agent.target_rows") != target_.size())
      throw DataError("checkpoint was written for datasets of other sizes");
    backbone_.load(ck, "backbone");
    load_behavior(ck, "behavior");
    ck.get_rng("agent.rng", rng_);
    steps_ = ck.get_scalar<std::int64_t>("agent.steps");
    behavior_pretrained_ = ck.get_scalar<std::int64_t>("agent.behavior_pretrained") != 0;
  }

  [[nodiscard]] long long steps() const { return steps_; }
  [[nodiscard]] bool behavior_pretrained() const { return behavior_pretrained_; }
  [[nodiscard]] const Config& config() const { return cfg_; }
  B& backbone() { return backbone_; }
  M& behavior_model() { return model_; }
  Rng& rng() { return rng_; }
  [[nodiscard]] const rl::MixedBatch<T>& last_batch() const { return batch_; }
  [[nodiscard]] std::span<const Index> last_source_rows() const { return src_rows_; }  // sampled, before the filter
  [[nodiscard]] std::span<const Index> last_kept_rows() const { return kept_rows_; }
  // Positions of the kept rows within the sampled source batch, in batch order.
  [[nodiscard]] std::span<const Index> last_kept_positions() const { return kept_pos_; }
  [[nodiscard]] std::span<const Index> last_target_rows() const { return tar_rows_; }
  [[nodiscard]] const rl::TransitionBuffer<T>& source() const { return source_; }
  [[nodiscard]] std::span<const double> scores() const { return scores_; }  // OT score per source row
  [[nodiscard]] const rl::TransitionBuffer<T>& target() const { return target_; }
  [[nodiscard]] const rl::StateNormalizer<T>& normalizer() const { return normalizer_; }

 private:
  static const Config& validated(const Config& c) {
    c.agent.validate();
    return c;
  }

  // The filter rule on the sampled source batch's scores -> kept rows and their weights.
  Index select_source() {
    kept_rows_.clear();
    kept_weights_.clear();
    kept_pos_.clear();
    if (!cfg_.agent.filters()) {  // IQL*: every sampled row, weight 1
      kept_rows_.assign(src_rows_.begin(), src_rows_.end());
      kept_weights_.assign(src_rows_.size(), 1.0);
      for (std::size_t i = 0; i < src_rows_.size(); ++i) kept_pos_.push_back(static_cast<Index>(i));
      return static_cast<Index>(kept_rows_.size());
    }
    batch_scores_.resize(src_rows_.size());
    for (std::size_t i = 0; i < src_rows_.size(); ++i) batch_scores_[i] = scores_[static_cast<std::size_t>(src_rows_[i])];
    rule_.select(batch_scores_, selection_);
    for (std::size_t j = 0; j < selection_.kept.size(); ++j) {
      kept_rows_.push_back(src_rows_[static_cast<std::size_t>(selection_.kept[j])]);
      kept_pos_.push_back(static_cast<Index>(selection_.kept[j]));
      kept_weights_.push_back(selection_.weights[j]);
    }
    return static_cast<Index>(kept_rows_.size());
  }

  void save_behavior(nn::Checkpoint& ck, const std::string& p) {
    if constexpr (requires { model_.save(ck, p); }) model_.save(ck, p);
    else nn::save_parameters(ck, p, model_.parameters());  // frozen after pre-training
  }
  void load_behavior(const nn::Checkpoint& ck, const std::string& p) {
    if constexpr (requires { model_.load(ck, p); }) model_.load(ck, p);
    else nn::load_parameters(ck, p, model_.parameters());
  }

  Config cfg_;
  Rng rng_;
  rl::TransitionBuffer<T> target_, source_;
  std::vector<double> scores_;
  rl::StateNormalizer<T> normalizer_;
  B backbone_;
  M model_;
  F rule_;
  int model_threads_;
  DatasetConstraint<M> constraint_;
  long long steps_ = 0;
  bool behavior_pretrained_ = false;
  // per-step workspaces
  std::vector<Index> src_rows_, tar_rows_, kept_rows_, kept_pos_;
  std::vector<double> kept_weights_, batch_scores_;
  ot::BatchSelection selection_;
  rl::MixedBatch<T> batch_;
  Matrix<T> obs_;
};

// UOTDF (the authors' follow-up): the same agent with the threshold/clamp rule; use with
// AgentConfig::algo = Algo::uotdf and scores from ot::ScoreOptions::uotdf_defaults().
template <rl::Backbone B, behavior::BehaviorModel M = behavior::CVAE<typename B::Scalar>>
using UOTDF = OTDF<B, M, ot::ThresholdClampFilter>;

}  // namespace otdf::algo

namespace otdf {
using algo::OTDF;
using algo::UOTDF;
}  // namespace otdf
