#pragma once
// OTDF (Lyu et al., ICLR 2025) composed at compile time from three policies:
//   using Agent = otdf::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>>;
//   Backbone  : the offline-RL algorithm (rl::IQL, rl::TD3BC, rl::CQL; concept rl::Backbone),
//   Behavior  : the target-domain dataset model log beta_hat(a|s) (behavior::CVAE, ...;
//               concept behavior::BehaviorModel),
//   FilterRule: the per-batch source selection, an object in Config::rule (concept
//               ot::BatchFilterRule): ot::TopFractionFilter (OTDF), ot::ThresholdClampFilter
//               (UOTDF), ot::KeepAll (IQL*), ot::TargetOnly (IQL), or a run-time choice of
//               them (ot::FilterRuleVariant, algo::PresetRule).
// One training step (algorithms.md §1.7, §2.3): sample B source and B target transitions
// (uniform with replacement, source first), run the filter rule on the source batch's OT
// scores, weight the kept source rows (target rows weight 1), train the backbone on
// [source_kept ; target] and add -reg_weight * mean log beta_hat(pi~(s)|s) to the actor loss.
// Which data a run uses follows from the rule: rule_uses_source() false = target rows only;
// rule_needs_scores() false = a baseline (no scores, no constraint, no behavior pre-training).
// The paper's baselines and ablations are configurations of the same agent (rule, reg_weight),
// not copies; algo/presets.hpp names them.
#include <algorithm>
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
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
#include "otdf/rl/transition_buffer.hpp"

namespace otdf::algo {

// What the agent does around the backbone (the filter rule is a separate object,
// OTDF::Config::rule).
struct AgentConfig {
  Index batch = 128;          // per domain
  double reg_weight = 0.5;    // lambda of the dataset constraint (algo::default_reg_weight per task)
  // Every row gets the batch's mean weight, so the Q loss is mean(w) * mean(err^2) (the
  // official UOTDF broadcasting, which its rule asks for by itself: ThresholdClampFilter::
  // batch_mean_weight). Off, and the rule not asking: per sample.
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

  void validate() const {
    detail::require(batch > 0, "batch must be positive");
    detail::require(reg_weight >= 0, "reg_weight must be >= 0");
    detail::require(max_action > 0, "max_action must be positive");
    detail::require(threads >= 0 && backbone_threads >= 0, "thread counts must be >= 0");
  }
};

// -reg_weight * mean_i log beta_hat(a_i | s_i) and its gradient w.r.t. a (the dataset
// constraint; the behavior model is frozen, only the action is differentiated).
template <behavior::BehaviorModel M>
struct DatasetConstraint {
  using T = typename M::Scalar;
  M* model = nullptr;
  Rng* rng = nullptr;
  T reg_weight = 0;
  T mean_log_prob = std::numeric_limits<T>::quiet_NaN();  // NaN until evaluated (TD3+BC: every 2nd step)
  int threads = 0;  // OpenMP threads of the model's log-likelihood (0: all)
  [[nodiscard]] bool active() const { return reg_weight != T(0); }
  T operator()(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, RowMatrix<T>& d_actions) {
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
  Index source_kept = 0;            // source rows with a positive weight (in the Q loss)
  Index batch_rows = 0;             // rows of the step's batch (UOTDF: 2 batch, rejected rows included)
  double mean_source_weight = 0;    // over those source rows (0 when none)
  double mean_log_prob = rl::StepLosses::none;  // mean log beta_hat(pi~(s)|s) when constrained
};

// The heavy members are defined after the class (not inline), so a program can instantiate an
// agent type once (`template class otdf::algo::OTDF<...>;` in one file) and declare it
// `extern template` everywhere else.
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
    typename M::Config behavior{};
    F rule{};  // which source rows a step keeps and their weights; also which data the run uses
  };

  // scores: one OT score per source transition (may be empty when the rule needs none).
  // With a rule that uses no source data, `source` is not read.
  OTDF(const data::TransitionDataset& source, const data::TransitionDataset& target, std::vector<double> scores,
       const Config& cfg, std::uint64_t seed);
  OTDF(const OTDF&) = delete;
  OTDF& operator=(const OTDF&) = delete;

  // Pre-trains the behavior model on the target data (skipped when the run has no
  // constraint). progress(done, total) is called every 100 steps, on_step(step, loss) after
  // every step (see behavior::FitConfig::on_step).
  behavior::FitResult pretrain_behavior(const std::function<void(long long, long long)>& progress = {},
                                        const std::function<void(long long, double)>& on_step = {});

  StepStats train_step();

  // Deterministic policy actions for a batch of raw observations.
  const RowMatrix<T>& policy_action(const ConstMatrixRef<T>& obs);

  // ---- complete training state -------------------------------------------------------
  void save(const std::filesystem::path& path) {
    nn::Checkpoint ck;
    save(ck);
    ck.save(path);
  }
  // Errors name the file.
  void load(const std::filesystem::path& path) {
    const nn::Checkpoint ck = nn::Checkpoint::load(path);
    try {
      load(ck);
    } catch (const DataError& e) {
      throw DataError("'" + path.string() + "': " + e.what());
    }
  }
  void save(nn::Checkpoint& ck);
  void load(const nn::Checkpoint& ck);

  // ---- what the run uses (from the rule and reg_weight) ----------------------------------
  [[nodiscard]] bool uses_source() const { return uses_source_; }  // samples source rows
  [[nodiscard]] bool uses_scores() const { return uses_scores_; }  // the rule reads OT scores
  // The dataset constraint is on: a score-based rule and reg_weight != 0.
  [[nodiscard]] bool constrained() const { return uses_scores_ && cfg_.agent.reg_weight != 0.0; }

  [[nodiscard]] long long steps() const { return steps_; }
  [[nodiscard]] bool behavior_pretrained() const { return behavior_pretrained_; }
  [[nodiscard]] const Config& config() const { return cfg_; }
  [[nodiscard]] const F& rule() const { return cfg_.rule; }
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
    if constexpr (requires { c.rule.validate(); }) c.rule.validate();
    return c;
  }

  Index select_source();

  Config cfg_;
  bool uses_source_, uses_scores_;
  Rng rng_;
  rl::TransitionBuffer<T> target_, source_;
  std::vector<double> scores_;
  rl::StateNormalizer<T> normalizer_;
  B backbone_;
  M model_;
  int model_threads_;
  DatasetConstraint<M> constraint_;
  long long steps_ = 0;
  bool behavior_pretrained_ = false;
  // per-step workspaces
  std::vector<Index> src_rows_, tar_rows_, kept_rows_, kept_pos_;
  std::vector<double> kept_weights_, batch_scores_;
  ot::BatchSelection selection_;
  rl::MixedBatch<T> batch_;
  RowMatrix<T> obs_;
};

// ---- members (not inline: see above) ------------------------------------------------------
template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
OTDF<B, M, F>::OTDF(const data::TransitionDataset& source, const data::TransitionDataset& target,
                    std::vector<double> scores, const Config& cfg, std::uint64_t seed)
    : cfg_(validated(cfg)),
      uses_source_(ot::rule_uses_source(cfg.rule)),
      uses_scores_(uses_source_ && ot::rule_needs_scores(cfg.rule)),
      rng_(seed),
      target_(target, cfg.agent.target_next_obs, "target dataset"),
      source_(uses_source_ ? rl::TransitionBuffer<T>(source, cfg.agent.source_next_obs, "source dataset")
                           : rl::TransitionBuffer<T>()),
      scores_(std::move(scores)),
      backbone_(target_.state_dim(), target_.action_dim(), static_cast<T>(cfg.agent.max_action), cfg.backbone, rng_),
      model_(target_.state_dim(), target_.action_dim(), static_cast<T>(cfg.agent.max_action), cfg.behavior, rng_),
      model_threads_(resolve_threads(cfg.agent.threads)) {
  if (uses_source_) {
    if (source_.state_dim() != target_.state_dim() || source_.action_dim() != target_.action_dim())
      throw DataError("source and target datasets differ in state or action dimension");
  }
  if (uses_scores_ && static_cast<Index>(scores_.size()) != source_.size())
    throw DataError("OT scores: " + std::to_string(scores_.size()) + " values for " + std::to_string(source_.size()) +
                    " source transitions");
  if (uses_scores_)
    for (std::size_t i = 0; i < scores_.size(); ++i)
      if (!std::isfinite(scores_[i]))
        throw DataError("OT scores: score " + std::to_string(i) + " is " + (std::isnan(scores_[i]) ? "NaN" : "infinite") +
                        " (the batch filter needs finite scores)");
  if (cfg_.agent.normalize_states) {
    std::vector<const rl::TransitionBuffer<T>*> bufs{&target_};
    if (uses_source_) bufs.push_back(&source_);
    normalizer_ = rl::state_statistics<T>(bufs);
    target_.normalize(normalizer_);
    if (uses_source_) source_.normalize(normalizer_);
  }
}

template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
behavior::FitResult OTDF<B, M, F>::pretrain_behavior(const std::function<void(long long, long long)>& progress,
                                                     const std::function<void(long long, double)>& on_step) {
  behavior::FitResult r;
  if (!constrained()) return r;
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

template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
StepStats OTDF<B, M, F>::train_step() {
  const AgentConfig& c = cfg_.agent;
  StepStats st;
  Index n_src = 0;
  if (uses_source_) {
    rl::sample_rows(rng_, source_.size(), c.batch, src_rows_);
    n_src = select_source();
  }
  rl::sample_rows(rng_, target_.size(), c.batch, tar_rows_);
  batch_.resize(n_src + c.batch, target_.state_dim(), target_.action_dim());
  if (n_src) source_.gather(kept_rows_, kept_weights_, batch_, 0);
  target_.gather(tar_rows_, {}, batch_, n_src);
  if (c.broadcast_mean_weight || ot::rule_batch_mean_weight(cfg_.rule))
    batch_.weights.setConstant(batch_.weights.mean());

  constraint_ = {&model_, &rng_, constrained() ? static_cast<T>(c.reg_weight) : T(0),
                 std::numeric_limits<T>::quiet_NaN(), model_threads_};
  {
    const ThreadScope scope(c.backbone_threads);
    st.losses = backbone_.train_step(batch_, rng_, constraint_);
  }
  if (constraint_.active()) st.mean_log_prob = static_cast<double>(constraint_.mean_log_prob);
  // Kept: the source rows in the Q loss (UOTDF's rejected rows stay in the batch with weight 0).
  double wsum = 0;
  Index weighted = 0;
  for (double w : kept_weights_)
    if (w > 0) {
      wsum += w;
      ++weighted;
    }
  st.source_kept = weighted;
  st.batch_rows = batch_.rows();
  st.mean_source_weight = weighted ? wsum / static_cast<double>(weighted) : 0.0;
  ++steps_;
  return st;
}

template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
const RowMatrix<typename B::Scalar>& OTDF<B, M, F>::policy_action(const ConstMatrixRef<T>& obs) {
  if (!normalizer_.active()) return backbone_.act(obs);
  obs_ = obs;
  normalizer_.apply(obs_);
  return backbone_.act(obs_);
}

// Checkpoint keys: backbone.*, behavior.* (the model's own keys), agent.*.
template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
void OTDF<B, M, F>::save(nn::Checkpoint& ck) {
  backbone_.save(ck, "backbone");
  model_.save(ck, "behavior");
  ck.put_rng("agent.rng", rng_);
  ck.put_scalar("agent.steps", static_cast<std::int64_t>(steps_));
  ck.put_scalar("agent.behavior_pretrained", static_cast<std::int64_t>(behavior_pretrained_));
  ck.put_scalar("agent.source_rows", static_cast<std::int64_t>(source_.size()));
  ck.put_scalar("agent.target_rows", static_cast<std::int64_t>(target_.size()));
}

template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
void OTDF<B, M, F>::load(const nn::Checkpoint& ck) {
  const auto source_rows = ck.get_scalar<std::int64_t>("agent.source_rows");
  const auto target_rows = ck.get_scalar<std::int64_t>("agent.target_rows");
  if (source_rows != source_.size() || target_rows != target_.size())
    throw DataError("checkpoint was written for datasets of other sizes (source " + std::to_string(source_rows) +
                    " and target " + std::to_string(target_rows) + " rows; these have " +
                    std::to_string(source_.size()) + " and " + std::to_string(target_.size()) + ")");
  backbone_.load(ck, "backbone");
  model_.load(ck, "behavior");
  ck.get_rng("agent.rng", rng_);
  steps_ = ck.get_scalar<std::int64_t>("agent.steps");
  behavior_pretrained_ = ck.get_scalar<std::int64_t>("agent.behavior_pretrained") != 0;
}

// The filter rule on the sampled source batch's scores -> kept rows and their weights. A rule
// that needs no scores (KeepAll) gets zeros of the batch's length.
template <rl::Backbone B, behavior::BehaviorModel M, ot::BatchFilterRule F>
Index OTDF<B, M, F>::select_source() {
  kept_rows_.clear();
  kept_weights_.clear();
  kept_pos_.clear();
  batch_scores_.resize(src_rows_.size());
  if (uses_scores_)
    for (std::size_t i = 0; i < src_rows_.size(); ++i) batch_scores_[i] = scores_[static_cast<std::size_t>(src_rows_[i])];
  else
    std::fill(batch_scores_.begin(), batch_scores_.end(), 0.0);
  cfg_.rule.select(batch_scores_, selection_);
  for (std::size_t j = 0; j < selection_.kept.size(); ++j) {
    kept_rows_.push_back(src_rows_[static_cast<std::size_t>(selection_.kept[j])]);
    kept_pos_.push_back(static_cast<Index>(selection_.kept[j]));
    kept_weights_.push_back(selection_.weights[j]);
  }
  return static_cast<Index>(kept_rows_.size());
}

// UOTDF (the authors' follow-up): the same agent with the threshold/clamp rule; use with
// scores from ot::ScoreOptions::uotdf_defaults().
template <rl::Backbone B, behavior::BehaviorModel M = behavior::CVAE<typename B::Scalar>>
using UOTDF = OTDF<B, M, ot::ThresholdClampFilter>;

}  // namespace otdf::algo

namespace otdf {
using algo::OTDF;
using algo::UOTDF;
}  // namespace otdf
