// A downstream project: uses the installed headers through find_package(otdf). The core target
// alone evaluates a policy on the project's own environment (env/episodes.hpp needs no MuJoCo).
#include <otdf/env/episodes.hpp>
#include <otdf/otdf.hpp>
#include <cmath>
#include <cstdio>

namespace {
// x' = x + a on a line, reward -|x'|, 5 steps from x = 1.
struct Line {
  Eigen::VectorXd x = Eigen::VectorXd::Ones(1);
  int t = 0;
  [[nodiscard]] int obs_dim() const { return 1; }
  [[nodiscard]] int act_dim() const { return 1; }
  [[nodiscard]] Eigen::VectorXd action_low() const { return -Eigen::VectorXd::Ones(1); }
  [[nodiscard]] Eigen::VectorXd action_high() const { return Eigen::VectorXd::Ones(1); }
  Eigen::VectorXd reset(otdf::Rng&) {
    x.setOnes();
    t = 0;
    return x;
  }
  otdf::env::StepResult step(const Eigen::VectorXd& a) {
    x += a;
    ++t;
    return {Eigen::Map<const Eigen::VectorXd>(x.data(), 1), -std::abs(x(0)), false, t == 5};
  }
};
}  // namespace

int main() {
  otdf::Rng rng(1);
  std::printf("otdf %s %f\n", otdf::version_string, rng.uniform());
  // a = -x / 2: x = 1/2, 1/4, ... so the return is -(1/2 + 1/4 + ... + 1/32) = -31/32
  const auto res = otdf::env::evaluate_episodes(Line{}, [](const otdf::RowMatrix<double>& obs) {
    return otdf::RowMatrix<double>(-0.5 * obs);
  }, 3, rng, 1);
  std::printf("return %.6f\n", res.mean_return);
  return res.mean_return == -31.0 / 32.0 ? 0 : 1;
}
