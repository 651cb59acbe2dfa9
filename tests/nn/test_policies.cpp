// Policies and critics: finite-difference checks of every loss path (sampled action with
// fixed noise, log-probability, BC term on tanh(mean), Q w.r.t. action), the log-prob formula
// against a direct evaluation, the hard log_std clamp and determinism of sampling.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "gradcheck.hpp"
#include "otdf/nn/policies.hpp"
// The umbrella headers compile on their own (and the sanitizer build covers them).
#include "otdf/nn/nn.hpp"
#include "otdf/otdf.hpp"

namespace nn_test_policies {

using namespace otdf;
using namespace otdf::nn;
using testing::Mat;
using testing::max_grad_error;
using testing::random_matrix;

namespace {
constexpr double kTol = 1e-7;

// Checks dL/dparams of `policy` for L = loss() where grads were produced by `backprop`.
template <class Net, class Loss, class Backprop>
void check_param_grads(Net& net, Loss&& loss, Backprop&& backprop) {
  net.zero_grad();
  backprop();
  for (auto& p : net.parameters()) {
    CAPTURE(p.name);
    const Mat g = Eigen::Map<Mat>(p.grad, p.rows, p.cols);
    CHECK(max_grad_error(p.value, p.size(), g.data(), loss, 400) < kTol);
  }
}
}  // namespace

TEST_CASE("tanh-Gaussian policy: gradient of a loss on the reparameterized sample") {
  Rng rng(1);
  TanhGaussianPolicy<double> pi(4, 3, 2.0, rng, {16, 2});
  const Mat s = random_matrix(6, 4, rng), eps = random_matrix(6, 3, rng), r = random_matrix(6, 3, rng);
  auto loss = [&] {
    pi.forward(s);
    return (pi.sample_with_noise(eps).array() * r.array()).sum();
  };
  check_param_grads(pi, loss, [&] {
    loss();
    pi.add_grad_sample(r);
    pi.backward();
  });
}

TEST_CASE("tanh-Gaussian policy: log-probability value and gradient") {
  Rng rng(2);
  TanhGaussianPolicy<double> pi(4, 3, 1.0, rng, {16, 2});
  const Mat s = random_matrix(5, 4, rng), eps = random_matrix(5, 3, rng);
  const Vector<double> w = random_matrix(5, 1, rng);
  pi.forward(s);
  const Mat a = pi.sample_with_noise(eps);
  const Vector<double> lp = pi.log_prob();
  // Direct: log N(x; mu, sigma) - log(1 - tanh(x)^2) with x = atanh(a).
  for (int i = 0; i < 5; ++i) {
    double ref = 0;
    for (int d = 0; d < 3; ++d) {
      const double sd = std::exp(pi.log_std()(i, d)), x = pi.mean()(i, d) + sd * eps(i, d);
      ref += -0.5 * std::pow((x - pi.mean()(i, d)) / sd, 2) - std::log(sd) - 0.5 * std::log(2 * std::numbers::pi) -
             std::log(1 - std::tanh(x) * std::tanh(x));
    }
    CHECK(lp[i] == doctest::Approx(ref).epsilon(1e-10));
  }
  auto loss = [&] {
    pi.forward(s);
    pi.sample_with_noise(eps);
    return pi.log_prob().dot(w);
  };
  check_param_grads(pi, loss, [&] {
    loss();
    pi.add_grad_log_prob(w);
    pi.backward();
  });
}

TEST_CASE("the tanh correction stays finite where 1 - tanh^2 underflows") {
  Rng rng(3);
  TanhGaussianPolicy<float> pi(2, 1, 1.0f, rng, {8, 1});
  RowMatrix<float> s(1, 2);
  s << 0.1f, 0.2f;
  pi.forward(s);
  RowMatrix<float> eps(1, 1);
  eps << 3000.0f;  // pre-tanh far in the tail
  pi.sample_with_noise(eps);
  CHECK(std::isfinite(pi.log_prob()[0]));
}

TEST_CASE("BC term on tanh(mean): value and gradient (the official IQL/OTDF actor)") {
  Rng rng(4);
  TanhGaussianPolicy<double> pi(4, 2, 1.5, rng, {16, 2});
  const Mat s = random_matrix(7, 4, rng), a = random_matrix(7, 2, rng, 0.5);
  Vector<double> w = random_matrix(7, 1, rng).cwiseAbs();
  pi.forward(s);
  const double v = pi.add_bc_loss(a, w);
  double ref = 0;
  for (int i = 0; i < 7; ++i)
    for (int d = 0; d < 2; ++d) ref += w[i] * std::pow(1.5 * std::tanh(pi.mean()(i, d)) - a(i, d), 2);
  CHECK(v == doctest::Approx(ref / 7).epsilon(1e-12));
  auto loss = [&] {
    pi.forward(s);
    return pi.add_bc_loss(a, w);
  };
  check_param_grads(pi, loss, [&] {
    pi.forward(s);
    pi.add_bc_loss(a, w);
    pi.backward();
  });
  // Combined losses (BC on the mean + a term on the sample) backpropagate in one pass.
  const Mat eps = random_matrix(7, 2, rng), r = random_matrix(7, 2, rng);
  auto combined = [&] {
    pi.forward(s);
    const double bc = pi.add_bc_loss(a, Vector<double>());
    return bc + (pi.sample_with_noise(eps).array() * r.array()).sum();
  };
  check_param_grads(pi, combined, [&] {
    combined();
    pi.add_grad_sample(r);
    pi.backward();
  });
}

TEST_CASE("log_std is hard-clamped to [-20, 2] with zero gradient outside") {
  Rng rng(5);
  TanhGaussianPolicy<double> pi(3, 2, 1.0, rng, {8, 1});
  auto& head = pi.net().layer(1);
  head.weight().row(2).setZero();  // raw log_std of dim 0 := bias = 5 (clamped to 2)
  head.bias()[2] = 5.0;
  head.bias()[3] = -0.5;
  const Mat s = random_matrix(4, 3, rng), eps = random_matrix(4, 2, rng);
  pi.forward(s);
  CHECK((pi.log_std().col(0).array() == 2.0).all());
  CHECK((pi.log_std().col(1).array() > -20.0).all());
  pi.zero_grad();
  pi.sample_with_noise(eps);
  pi.add_grad_sample(Mat::Ones(4, 2));
  pi.add_grad_log_prob(Vector<double>::Ones(4));
  pi.backward();
  CHECK(head.bias_grad()[2] == 0.0);
  CHECK(head.bias_grad()[3] != 0.0);
}

TEST_CASE("sampling is deterministic given the generator") {
  Rng init(6);
  TanhGaussianPolicy<float> pi(4, 3, 1.0f, init);
  Rng xr(0);
  const RowMatrix<float> s = random_matrix(10, 4, xr).cast<float>();
  Rng r1(100), r2(100);
  pi.forward(s);
  const RowMatrix<float> a1 = pi.sample(r1);
  const RowMatrix<float> a2 = pi.sample(r2);
  CHECK((a1 - a2).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(a1.cwiseAbs().maxCoeff() <= 1.0f);
  const RowMatrix<float> a3 = pi.sample(r1);
  CHECK((a1 - a3).cwiseAbs().maxCoeff() > 0.0f);
  CHECK((pi.deterministic_action() - pi.mean().array().tanh().matrix()).cwiseAbs().maxCoeff() == 0.0f);
}

TEST_CASE("Q network: gradients w.r.t. weights and action; TwinQ min and soft update") {
  Rng rng(7);
  QNetwork<double> q(4, 2, rng, {16, 2});
  const Mat s = random_matrix(5, 4, rng);
  Mat a = random_matrix(5, 2, rng);
  const Mat r = random_matrix(5, 1, rng);
  auto loss = [&] { return (q.forward(s, a).array() * r.array()).sum(); };
  loss();
  q.zero_grad();
  const Mat da = *q.backward(r, true);
  CHECK(max_grad_error(a.data(), a.size(), da.data(), loss) < kTol);
  check_param_grads(q, loss, [&] {
    loss();
    q.backward(r);
  });

  TwinQ<double> twin(4, 2, rng, {16, 2}), target(4, 2, rng, {16, 2});
  const Mat m = twin.min(s, a);
  const Mat q1 = twin.q1.forward(s, a), q2 = twin.q2.forward(s, a);
  CHECK((m - q1.cwiseMin(q2)).norm() == 0.0);
  CHECK(twin.parameters().size() == 12);
  CHECK(twin.parameters()[6].name == "q2.layer0.weight");
  const double before = target.q1.net().layer(0).weight()(0, 0);
  target.soft_update_from(twin, 0.005);
  CHECK(target.q1.net().layer(0).weight()(0, 0) ==
        doctest::Approx(0.005 * twin.q1.net().layer(0).weight()(0, 0) + 0.995 * before));
}

TEST_CASE("deterministic actor and value network gradients") {
  Rng rng(8);
  DeterministicActor<double> actor(4, 3, 2.0, rng, {16, 2});
  const Mat s = random_matrix(5, 4, rng), r = random_matrix(5, 3, rng);
  auto loss = [&] { return (actor.forward(s).array() * r.array()).sum(); };
  CHECK(actor.forward(s).cwiseAbs().maxCoeff() <= 2.0);
  check_param_grads(actor, loss, [&] {
    loss();
    actor.backward(r);
  });
  ValueNetwork<double> v(4, rng, {16, 2});
  const Mat rv = random_matrix(5, 1, rng);
  auto vloss = [&] { return (v.forward(s).array() * rv.array()).sum(); };
  check_param_grads(v, vloss, [&] {
    vloss();
    v.backward(rv);
  });
}

}  // namespace nn_test_policies
