#pragma once
// The official OTDF PyTorch names and shapes of an IQL-backbone agent's networks
// (reference algo/OTDF.py: OTDF.policy, .q_funcs, .target_q_funcs, .v_func, .vae_policy and
// their state_dict keys). One mapping for the trace checker (`otdf train --trace`) and for
// `otdf export`.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "otdf/core/eigen.hpp"

namespace otdf::cli {

// Calls put(name, shape, values) for every parameter tensor: name = "<module>/<state_dict key>"
// ("policy/network.network.0.weight"), shape as PyTorch's (Linear weight = (out, in)), values
// float32 in row-major order.
using OfficialPut = std::function<void(const std::string&, const std::vector<std::size_t>&, std::vector<float>)>;

namespace official {

// Rows [r0, r0 + n) of a layer under prefix.weight / prefix.bias.
template <class Layer>
void put_official_layer(const OfficialPut& put, const std::string& prefix, const Layer& l, Eigen::Index r0,
                        Eigen::Index n) {
  std::vector<float> w, b;
  for (Eigen::Index i = r0; i < r0 + n; ++i)
    for (Eigen::Index j = 0; j < l.in_features(); ++j) w.push_back(l.weight()(i, j));
  for (Eigen::Index i = r0; i < r0 + n; ++i) b.push_back(l.bias()[i]);
  put(prefix + ".weight", {static_cast<std::size_t>(n), static_cast<std::size_t>(l.in_features())}, std::move(w));
  put(prefix + ".bias", {static_cast<std::size_t>(n)}, std::move(b));
}

// An MLP as PyTorch's nn.Sequential(Linear, ReLU, Linear, ...): layer l is entry 2 l.
template <class Mlp>
void put_official_mlp(const OfficialPut& put, const std::string& prefix, const Mlp& m) {
  for (std::size_t l = 0; l < m.num_layers(); ++l)
    put_official_layer(put, prefix + "." + std::to_string(2 * l), m.layer(l), 0, m.layer(l).out_features());
}

// The IQL backbone's networks under their official module names (OTDF.policy, .q_funcs,
// .v_func; the target Qs are a TwinQ under "target_q_funcs").
template <class Policy>
void put_official_policy(const OfficialPut& put, Policy& actor) {
  put_official_mlp(put, "policy/network.network", actor.net());
}
template <class TwinQ>
void put_official_twin_q(const OfficialPut& put, const std::string& module, TwinQ& q) {
  put_official_mlp(put, module + "/network1.network", q.q1.net());
  put_official_mlp(put, module + "/network2.network", q.q2.net());
}
template <class Value>
void put_official_value(const OfficialPut& put, Value& v) {
  put_official_mlp(put, "v_func/network.network", v.net());
}

}  // namespace official

// The backbone's networks (policy, q_funcs, target_q_funcs, v_func) and/or the behavior
// model (vae_policy) of an agent with the IQL backbone and the CVAE.
template <class Agent>
void for_each_official_parameter(Agent& agent, bool backbone, bool behavior, const OfficialPut& put) {
  if (backbone) {
    auto& bb = agent.backbone();
    official::put_official_policy(put, bb.actor());
    official::put_official_twin_q(put, "q_funcs", bb.q());
    official::put_official_twin_q(put, "target_q_funcs", bb.q_target());
    official::put_official_value(put, bb.v());
  }
  if (behavior) {
    auto& m = agent.behavior_model();
    const auto& enc = m.encoder();
    const Eigen::Index L = m.latent_dim();
    official::put_official_layer(put, "vae_policy/encoder_shared.0", enc.layer(0), 0, enc.layer(0).out_features());
    official::put_official_layer(put, "vae_policy/encoder_shared.2", enc.layer(1), 0, enc.layer(1).out_features());
    official::put_official_layer(put, "vae_policy/mean", enc.layer(2), 0, L);  // our one head = [mean | log_std]
    official::put_official_layer(put, "vae_policy/log_std", enc.layer(2), L, L);
    official::put_official_mlp(put, "vae_policy/decoder", m.decoder());
  }
}

}  // namespace otdf::cli
