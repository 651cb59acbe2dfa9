// Gaussian MLP behavior model: a second BehaviorModel. Likelihood value, exact action
// gradient, loss gradient, and maximum-likelihood fit of a linear-Gaussian dataset.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "../nn/gradcheck.hpp"
#include "otdf/behavior/gaussian.hpp"

namespace behavior_test_gaussian_behavior {

using namespace otdf;
using namespace otdf::nn;
using namespace otdf::behavior;
using testing::Mat;
using testing::max_grad_error;
using testing::random_matrix;

TEST_CASE("Gaussian behavior: log-likelihood, action gradient and loss gradient") {
  Rng rng(4);
  GaussianBehavior<double> m(3, 2, 1.0, {{16, 2}}, rng);
  const Mat s = random_matrix(6, 3, rng);
  Mat a = random_matrix(6, 2, rng);
  Mat da;
  const Vector<double> lp = m.log_prob(s, a, rng, &da);
  const Mat head = m.net().forward(s);
  for (int i = 0; i < 6; ++i) {
    double ref = 0;
    for (int d = 0; d < 2; ++d) {
      const double ls = std::clamp(head(i, 2 + d), -5.0, 2.0);
      ref += -0.5 * std::pow((a(i, d) - head(i, d)) / std::exp(ls), 2) - ls - 0.5 * std::log(2 * std::numbers::pi);
    }
    CHECK(lp[i] == doctest::Approx(ref).epsilon(1e-12));
  }
  auto total = [&] { return m.log_prob(s, a, rng).sum(); };
  CHECK(max_grad_error(a.data(), a.size(), da.data(), total) < 1e-7);

  m.net().zero_grad();
  m.loss(s, a);
  auto loss = [&] { return m.loss(s, a); };
  std::vector<Mat> grads;  // copied first: re-evaluating the loss accumulates gradients
  for (auto& p : m.parameters()) grads.push_back(Eigen::Map<Mat>(p.grad, p.rows, p.cols));
  std::size_t idx = 0;
  for (auto& p : m.parameters()) CHECK(max_grad_error(p.value, p.size(), grads[idx++].data(), loss, 100) < 1e-7);
}

TEST_CASE("Gaussian behavior fit recovers a linear-Gaussian policy") {
  Rng rng(9);
  const Eigen::Index N = 1000;
  RowMatrix<float> s(N, 1), a(N, 1);
  for (Eigen::Index i = 0; i < N; ++i) {
    s(i, 0) = static_cast<float>(rng.uniform(-1, 1));
    a(i, 0) = static_cast<float>(0.5 * s(i, 0) + 0.2 * rng.normal());
  }
  GaussianBehavior<float> m(1, 1, 1.0f, {{32, 2}}, rng);
  FitConfig cfg;
  cfg.steps = 1500;
  m.fit(s, a, rng, cfg);
  RowMatrix<float> q(1, 1), qa(1, 1);
  q << 0.4f;
  qa << 0.2f;  // the mean at s = 0.4
  const float at_mean = m.log_prob(q, qa, rng)[0];
  // Density of N(0.2, 0.2^2) at its mean: -log(0.2 sqrt(2 pi)) = 0.6905.
  CHECK(at_mean == doctest::Approx(0.6905).epsilon(0.15));
  qa << 0.8f;  // three standard deviations away
  CHECK(m.log_prob(q, qa, rng)[0] < at_mean - 3.0f);
}

}  // namespace behavior_test_gaussian_behavior
