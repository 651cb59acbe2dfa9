#pragma once
// `otdf train --trace FILE --trace-steps K [--trace-from S]`: a record of steps S+1..S+K of a
// real run that tests/reference/check_official.py replays through the official OTDF PyTorch code.
//
// It holds every network's parameters under the official state_dict names and shapes
// (policy, q_funcs, target_q_funcs, v_func, vae_policy) at construction (S = 0), or after step
// S together with the three Adam optimizers' moments under the same names (S > 0: the state a
// replay needs to continue a run where advantages are large enough for the clip), the first
// P = min(K, vae_steps) CVAE pre-training steps (batch, encoder noise, loss; none when S > 0)
// and the CVAE after P steps and after all of pre-training, then for each of the K traced
// training steps the sampled source batch before filtering (with its OT scores), the target
// batch, where the kept source rows sit in the sampled batch, every random draw the step
// consumed (policy reparameterization noise, the CVAE's latent noise in dataset_prob), the
// step's losses and actor learning rate, and finally the parameters after step S+K. The layout
// is documented in docs/algorithms.md ("Equivalence with the official code").
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"
#include "otdf/data/h5file.hpp"
#include "otdf/io/config.hpp"
#include "otdf/ot/filtering.hpp"
#include "otdf/rl/iql.hpp"
#include "official_names.hpp"

namespace otdf::cli {

// A float32 array with its shape, appended to step by step.
struct TraceArray {
  std::vector<std::size_t> shape;  // without the leading step axis while recording
  std::vector<float> values;
};

class TrainTrace {
 public:
  TrainTrace(std::filesystem::path path, long long steps, long long from = 0)
      : path_(std::move(path)), steps_(steps), from_(from) {
    detail::require(steps_ >= 1, "--trace-steps must be >= 1");
    detail::require(from_ >= 0, "--trace-from must be >= 0");
  }

  [[nodiscard]] long long from() const { return from_; }
  [[nodiscard]] long long last_step() const { return from_ + steps_; }

  // ---- recording -----------------------------------------------------------------------
  template <class Agent>
  void record_attributes(Agent& agent, const io::TrainConfig& c) {
    const auto& a = agent.config().agent;
    const auto& b = agent.config().backbone;
    strings_["algo"] = c.algo;
    strings_["robot"] = c.robot;
    strings_["shift"] = c.shift;
    strings_["actor_weighting"] = to_string(b.actor_weighting);
    ints_["state_dim"] = agent.target().state_dim();
    ints_["action_dim"] = agent.target().action_dim();
    ints_["batch_size"] = a.batch;
    ints_["trace_steps"] = steps_;
    ints_["trace_from"] = from_;
    // The trace's rules are TopFractionFilter (otdf) and KeepAll (iql-star: xi 1, no weights).
    const ot::TopFractionFilter* top = nullptr;
    if constexpr (requires { agent.rule().template get_if<ot::TopFractionFilter>(); })
      top = agent.rule().template get_if<ot::TopFractionFilter>();
    else if constexpr (std::is_same_v<std::decay_t<decltype(agent.rule())>, ot::TopFractionFilter>)
      top = &agent.rule();
    ints_["vae_steps"] = agent.constrained() ? a.behavior_fit.steps : 0;
    ints_["weight"] = top && top->weighted;
    ints_["noreg"] = !agent.constrained();
    ints_["hidden_sizes"] = b.hidden.width;
    numbers_["max_action"] = a.max_action;
    numbers_["proportion"] = top ? top->proportion : 1.0;
    numbers_["reg_weight"] = agent.constrained() ? a.reg_weight : 0.0;
    numbers_["gamma"] = b.gamma;
    numbers_["tau"] = b.tau;
    numbers_["lam"] = b.expectile;
    numbers_["temp"] = b.temperature;
    numbers_["exp_adv_max"] = b.exp_adv_max;
    numbers_["actor_lr"] = b.actor_lr;
    numbers_["critic_lr"] = b.q_lr;
    numbers_["vae_lr"] = a.behavior_fit.lr;
    numbers_["max_step"] = static_cast<double>(b.max_steps);
    ints_["samples"] = agent.behavior_model().config().samples;
    ints_["latent_dim"] = agent.behavior_model().latent_dim();
    ints_["vae_hidden"] = agent.behavior_model().config().hidden;
    pretrain_total_ = agent.constrained() ? a.behavior_fit.steps : 0;
    next_actor_lr_ = agent.backbone().actor_lr();
  }

  // Parameters of the given networks under group/<official name> (official_names.hpp).
  template <class Agent>
  void snapshot(Agent& agent, const std::string& group, bool backbone, bool behavior) {
    for_each_official_parameter(agent, backbone, behavior,
                                [&](const std::string& name, const std::vector<std::size_t>& shape, std::vector<float> v) {
                                  arrays_[group + "/" + name] = TraceArray{shape, std::move(v)};
                                });
  }

  // After pre-training step t (from 0): its batch, noise and loss; the CVAE after step P.
  template <class Agent>
  void on_pretrain_step(Agent& agent, long long t, double loss) {
    if (t >= pretrain_traced()) return;
    auto& m = agent.behavior_model();
    append("pretrain/states", m.last_fit_states());
    append("pretrain/actions", m.last_fit_actions());
    append("pretrain/noise", m.last_fit_noise());
    pretrain_loss_.push_back(loss);
    if (t + 1 == pretrain_traced()) snapshot(agent, "pretrain/params_after", false, true);
  }
  [[nodiscard]] long long pretrain_traced() const { return from_ > 0 ? 0 : std::min(steps_, pretrain_total_); }

  // After training step `step` (from 1).
  template <class Agent, class Stats>
  void on_train_step(Agent& agent, long long step, const Stats& st) {
    if (step == from_) return record_start(agent);
    if (step <= from_ || step > last_step()) return;
    const auto scores = agent.scores();
    const auto& src = agent.source();
    const auto& tar = agent.target();
    const auto src_rows = agent.last_source_rows();
    if (!src_rows.empty()) {
      append_rows("steps/src", src, src_rows);
      if (!scores.empty())
        for (auto r : src_rows) src_cost_.push_back(scores[static_cast<std::size_t>(r)]);
      for (auto p : agent.last_kept_positions()) kept_index_.push_back(p);
      kept_count_ = static_cast<std::size_t>(agent.last_kept_positions().size());
    }
    append_rows("steps/tar", tar, agent.last_target_rows());
    if (agent.constrained()) {
      append("steps/policy_noise", agent.backbone().actor().noise());
      const auto& eps = agent.behavior_model().last_log_prob_noise();
      const std::size_t M = static_cast<std::size_t>(agent.behavior_model().config().samples);
      append("steps/vae_noise", eps, {static_cast<std::size_t>(eps.rows()) / M, M, static_cast<std::size_t>(eps.cols())});
    }
    losses_["steps/actor_lr"].push_back(next_actor_lr_);  // the rate this step's actor update used
    next_actor_lr_ = agent.backbone().actor_lr();         // after its scheduler step
    losses_["steps/v_loss"].push_back(st.losses.v);
    losses_["steps/q_loss"].push_back(st.losses.q);
    losses_["steps/actor_loss"].push_back(st.losses.actor);
    losses_["steps/mean_log_prob"].push_back(st.mean_log_prob);
    if (step == last_step()) snapshot(agent, "final", true, false);
  }

  // Writes the file (temp file, then rename). Call after step K.
  void write() const {
    h5::write_file(path_, [&](h5::File& f) {
      for (const auto& [name, a] : arrays_) {
        std::vector<std::size_t> shape = a.shape;
        if (is_per_step(name)) shape.insert(shape.begin(), a.values.size() / product(a.shape));
        f.write(name, a.values.data(), shape);
      }
      if (!pretrain_loss_.empty()) f.write("pretrain/loss", pretrain_loss_.data(), {pretrain_loss_.size()});
      if (!src_cost_.empty()) f.write("steps/src_cost", src_cost_.data(), {src_cost_.size() / kept_batch(), kept_batch()});
      if (!kept_index_.empty()) f.write("steps/kept_index", kept_index_.data(), {kept_index_.size() / kept_count_, kept_count_});
      for (const auto& [name, v] : losses_) f.write(name, v.data(), {v.size()});
      f.set_attribute("/", "format", std::string("otdf-trace-1"));
      for (const auto& [k, v] : strings_) f.set_attribute("/", k, v);
      for (const auto& [k, v] : ints_) f.set_attribute("/", k, v);
      for (const auto& [k, v] : numbers_) f.set_attribute("/", k, v);
      f.set_attribute("/", "pretrain_steps_traced", static_cast<std::int64_t>(pretrain_loss_.size()));
    });
  }

 private:
  // The state after step S > 0: every network, and the Adam moments of policy, Qs and V.
  template <class Agent>
  void record_start(Agent& agent) {
    snapshot(agent, "init", true, true);
    if (agent.constrained()) snapshot(agent, "train_init", false, true);
    auto& bb = agent.backbone();
    snapshot_moments(bb.actor(), bb.actor_optimizer(),
                     [](const OfficialPut& put, auto& net) { official::put_official_policy(put, net); });
    snapshot_moments(bb.q(), bb.q_optimizer(),
                     [](const OfficialPut& put, auto& net) { official::put_official_twin_q(put, "q_funcs", net); });
    snapshot_moments(bb.v(), bb.v_optimizer(),
                     [](const OfficialPut& put, auto& net) { official::put_official_value(put, net); });
    const long long n = bb.actor_optimizer().steps();
    detail::require(bb.q_optimizer().steps() == n && bb.v_optimizer().steps() == n,
                    "trace: the IQL optimizers have taken different step counts");
    ints_["optimizer_steps"] = n;
    next_actor_lr_ = bb.actor_lr();
  }

  // An optimizer's exp_avg and exp_avg_sq under the official parameter names: a copy of the
  // network holding the moment in place of its weights goes through the weights' own mapping.
  template <class Net, class Opt, class PutNet>
  void snapshot_moments(const Net& net, const Opt& opt, PutNet put_net) {
    const std::pair<const char*, const std::vector<Eigen::Array<float, Eigen::Dynamic, 1>>*> moments[] = {
        {"init_optimizer/exp_avg/", &opt.first_moments()}, {"init_optimizer/exp_avg_sq/", &opt.second_moments()}};
    for (const auto& [group, values] : moments) {
      Net holder = net;
      auto params = holder.parameters();
      detail::require(params.size() == values->size(), "trace: optimizer and network differ in tensor count");
      for (std::size_t i = 0; i < params.size(); ++i) {
        detail::require(params[i].name == opt.parameters()[i].name && params[i].size() == (*values)[i].size(),
                        "trace: optimizer tensor '" + opt.parameters()[i].name + "' is not the network's");
        params[i].values() = (*values)[i];
      }
      put_net([&, g = std::string(group)](const std::string& name, const std::vector<std::size_t>& shape,
                                          std::vector<float> v) { arrays_[g + name] = TraceArray{shape, std::move(v)}; },
              holder);
    }
  }

  static std::size_t product(const std::vector<std::size_t>& s) {
    std::size_t p = 1;
    for (auto d : s) p *= d;
    return p;
  }
  // Arrays recorded once per step get a leading step axis; parameter snapshots do not.
  static bool is_per_step(const std::string& name) {
    return name.rfind("steps/", 0) == 0 || name == "pretrain/states" || name == "pretrain/actions" ||
           name == "pretrain/noise";
  }
  [[nodiscard]] std::size_t kept_batch() const { return static_cast<std::size_t>(ints_.at("batch_size")); }

  template <class M>
  void append(const std::string& name, const M& m, std::vector<std::size_t> shape = {}) {
    if (shape.empty()) shape = {static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols())};
    TraceArray& a = arrays_[name];
    a.shape = shape;
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j) a.values.push_back(static_cast<float>(m(i, j)));
  }

  template <class Buffer, class Rows>
  void append_rows(const std::string& prefix, const Buffer& b, const Rows& rows) {
    auto take = [&](const std::string& name, const auto& m, bool vector) {  // m: a matrix or a column vector
      TraceArray& a = arrays_[prefix + name];
      a.shape = vector ? std::vector<std::size_t>{rows.size()}
                       : std::vector<std::size_t>{rows.size(), static_cast<std::size_t>(m.cols())};
      for (auto r : rows)
        for (Eigen::Index j = 0; j < m.cols(); ++j) a.values.push_back(static_cast<float>(m(r, j)));
    };
    take("_state", b.states(), false);
    take("_action", b.actions(), false);
    take("_next_state", b.next_states(), false);
    take("_reward", b.rewards(), true);
    take("_not_done", b.not_done(), true);
  }

  std::filesystem::path path_;
  long long steps_;
  long long from_;
  long long pretrain_total_ = 0;
  double next_actor_lr_ = 0;
  std::map<std::string, TraceArray> arrays_;
  std::map<std::string, std::vector<double>> losses_;
  std::vector<double> pretrain_loss_, src_cost_;
  std::vector<std::int64_t> kept_index_;
  std::size_t kept_count_ = 0;
  std::map<std::string, std::string> strings_;
  std::map<std::string, std::int64_t> ints_;
  std::map<std::string, double> numbers_;
};

}  // namespace otdf::cli
