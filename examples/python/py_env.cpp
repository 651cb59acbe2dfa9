// The MuJoCo environments (env::GymEnv with the OTDF shifts) behind otdf.make_env's
// Gymnasium-API wrapper, and the batched evaluator behind otdf.evaluate (env::evaluate: the
// episodes side by side, the policy called once per step on all of them).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "otdf/core/random.hpp"
#include "otdf/env/gym_env.hpp"
#include "otdf/env/normalized_score.hpp"
#include "otdf/env/rollout.hpp"
#include "py_common.hpp"

namespace otdf::py {

namespace {

// One robot in one domain with its own reset stream: reset(seed) restarts the stream at
// Rng(seed), reset() continues it (Gymnasium's seeding contract).
class Environment {
 public:
  Environment(const std::string& robot, const std::string& shift, int max_episode_steps, const std::string& inertia)
      : robot_(robot), shift_(shift.empty() ? "none" : shift),
        env_(env::robot_from_name(robot),
             env::EnvOptions{{env::named_shift(env::robot_from_name(robot), shift_)},
                             inertia_of(inertia), checked_steps(max_episode_steps)}),
        domain_(env::domain_from_name(shift_)) {}

  pyb::array_t<double> reset(std::optional<std::uint64_t> seed) {
    if (seed) rng_.reseed(*seed);
    started_ = true;
    return to_numpy_vector(env_.reset(rng_));
  }

  pyb::tuple step(const DoubleArray& action) {
    if (!started_) throw pyb::value_error("call reset() before step()");
    if (action.ndim() > 1) throw pyb::value_error("step: the action must be 1-D, got " + std::to_string(action.ndim()) + " dimensions");
    const auto r = env_.step(Eigen::Map<const Eigen::VectorXd>(action.data(), action.size()));
    return pyb::make_tuple(to_numpy_vector(r.obs), r.reward, r.terminal, r.timeout);
  }

  [[nodiscard]] const env::GymEnv& prototype() const { return env_; }
  [[nodiscard]] env::Domain domain() const { return domain_; }
  [[nodiscard]] const std::string& robot() const { return robot_; }
  [[nodiscard]] const std::string& shift() const { return shift_; }

 private:
  // legacy: the inertia the D4RL / OTDF data were collected with (docs/harness.md).
  static env::Inertia inertia_of(const std::string& name) {
    if (name == "legacy") return env::Inertia::legacy;
    if (name == "exact") return env::Inertia::exact;
    throw pyb::value_error("inertia must be legacy or exact, got '" + name + "'");
  }
  static int checked_steps(int n) {
    if (n < 1) throw pyb::value_error("max_episode_steps must be >= 1, got " + std::to_string(n));
    return n;
  }
  std::string robot_, shift_;
  env::GymEnv env_;
  env::Domain domain_;
  Rng rng_;
  bool started_ = false;
};

RowMatrix<double> call_python_policy(const pyb::object& fn, const RowMatrix<double>& obs) {
  const pyb::gil_scoped_acquire gil;
  const DoubleArray a = pyb::cast<DoubleArray>(fn(to_numpy_matrix(obs)));
  if (a.ndim() != 2)
    throw pyb::value_error("evaluate: the policy must return a (batch, act_dim) array, got " + std::to_string(a.ndim()) +
                           " dimensions");
  return matrix_view(a, "the policy's actions");
}

// The raw evaluation; otdf.evaluate (__init__.py) adds the summary statistics' names.
pyb::dict evaluate(const pyb::object& policy, const Environment& e, int episodes, std::uint64_t seed, int threads) {
  if (episodes < 1) throw pyb::value_error("episodes must be >= 1, got " + std::to_string(episodes));
  NativePolicy* native = pyb::isinstance<NativePolicy>(policy) ? pyb::cast<NativePolicy*>(policy) : nullptr;
  std::function<RowMatrix<double>(const RowMatrix<double>&)> act = [&](const RowMatrix<double>& obs) {
    check_signals();
    return native ? native->act(obs) : call_python_policy(policy, obs);
  };
  env::EvalResult r;
  {
    const pyb::gil_scoped_release release;
    r = env::evaluate(e.prototype(), act, e.domain(), episodes, Rng(seed), threads);
  }
  return pyb::dict(pyb::arg("returns") = r.returns, pyb::arg("normalized") = r.normalized,
                   pyb::arg("lengths") = r.lengths, pyb::arg("mean_return") = r.mean_return,
                   pyb::arg("std_return") = r.std_return, pyb::arg("mean_normalized") = r.mean_normalized,
                   pyb::arg("mujoco_warnings") = r.mujoco_warnings.total());
}

}  // namespace

void bind_env(pyb::module_& m) {
  using pyb::arg;
  pyb::class_<Environment>(m, "_Env")
      .def(pyb::init<const std::string&, const std::string&, int, const std::string&>(), arg("robot"),
           arg("shift") = "none", arg("max_episode_steps") = 1000, arg("inertia") = "legacy")
      .def("reset", &Environment::reset, arg("seed") = pyb::none())
      .def("step", &Environment::step, arg("action"))
      .def_property_readonly("robot", &Environment::robot)
      .def_property_readonly("shift", &Environment::shift)
      .def_property_readonly("obs_dim", [](const Environment& e) { return e.prototype().obs_dim(); })
      .def_property_readonly("act_dim", [](const Environment& e) { return e.prototype().act_dim(); })
      .def_property_readonly("action_low", [](const Environment& e) { return to_numpy_vector(e.prototype().action_low()); })
      .def_property_readonly("action_high", [](const Environment& e) { return to_numpy_vector(e.prototype().action_high()); })
      .def_property_readonly("dt", [](const Environment& e) { return e.prototype().dt(); });
  m.def("_evaluate", &evaluate, arg("policy"), arg("env"), arg("episodes"), arg("seed"), arg("threads") = 0);
}

}  // namespace otdf::py
