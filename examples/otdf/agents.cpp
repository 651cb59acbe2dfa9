// The program's agent types, instantiated here once (agents.hpp declares them extern
// template): one per backbone, the preset rule variant selecting otdf / uotdf / iql / iql-star
// at run time. Also the one place that turns a run directory's checkpoint into an agent behind
// the RunPolicy interface (run_policy.hpp), so eval, export and the Python module compile none.
#include "agents.hpp"
#include "official_names.hpp"
#include "run_policy.hpp"
#include "training.hpp"

template class otdf::algo::OTDF<otdf::rl::IQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
template class otdf::algo::OTDF<otdf::rl::TD3BC<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;
template class otdf::algo::OTDF<otdf::rl::CQL<float>, otdf::behavior::CVAE<float>, otdf::algo::PresetRule>;

namespace otdf::cli {

namespace {

template <class Agent>
class AgentRunPolicy final : public RunPolicy {
 public:
  explicit AgentRunPolicy(std::unique_ptr<Agent> agent) : agent_(std::move(agent)) {}
  [[nodiscard]] RowMatrix<float> act(const RowMatrix<float>& obs) override { return agent_->policy_action(obs); }
  using RunPolicy::act;
  [[nodiscard]] double max_action() const override { return agent_->config().agent.max_action; }
  [[nodiscard]] bool constrained() const override { return agent_->constrained(); }
  void for_each_official_parameter(bool backbone, bool behavior, const OfficialPut& put) override {
    if constexpr (std::is_same_v<typename Agent::Backbone, rl::IQL<float>>)
      cli::for_each_official_parameter(*agent_, backbone, behavior, put);
    else
      throw InvalidArgument("the official network names exist for the iql backbone only");
  }
  [[nodiscard]] std::pair<RowVector<float>, RowVector<float>> state_normalizer() const override {
    const auto& n = agent_->normalizer();
    return {n.mean, n.std};
  }
  [[nodiscard]] std::array<RowMatrix<float>, 3> critic_values(const RowMatrix<float>& obs,
                                                              const RowMatrix<float>& actions) override {
    if constexpr (std::is_same_v<typename Agent::Backbone, rl::IQL<float>>) {
      RowMatrix<float> s = obs;
      agent_->normalizer().apply(s);
      auto& bb = agent_->backbone();
      return {RowMatrix<float>(bb.q().q1.forward(s, actions)), RowMatrix<float>(bb.q().q2.forward(s, actions)),
              RowMatrix<float>(bb.v().forward(s))};
    } else {
      throw InvalidArgument("the official network names exist for the iql backbone only");
    }
  }

 private:
  std::unique_ptr<Agent> agent_;
};

}  // namespace

std::unique_ptr<RunPolicy> load_run_policy(const io::TrainConfig& c, const RunData& d, const fs::path& checkpoint) {
  return with_agent_type(c, [&](auto type) -> std::unique_ptr<RunPolicy> {
    using Agent = typename decltype(type)::type;
    return std::make_unique<AgentRunPolicy<Agent>>(load_agent<Agent>(c, d, checkpoint));
  });
}

}  // namespace otdf::cli
