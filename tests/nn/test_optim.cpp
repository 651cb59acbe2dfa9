// Adam against hand-computed PyTorch steps, cosine annealing against PyTorch's recursive
// form, Polyak updates and gradient zeroing.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "otdf/nn/optim.hpp"

namespace nn_test_optim {

using namespace otdf;
using namespace otdf::nn;

namespace {
struct Scalars {
  double p[2] = {1.0, -2.0};
  double g[2] = {0.0, 0.0};
  ParameterList<double> params() { return {{"p", p, g, 1, 2}}; }
};
}  // namespace

TEST_CASE("Adam matches hand-computed torch.optim.Adam steps") {
  Scalars s;
  AdamConfig cfg;
  cfg.lr = 0.1;
  Adam<double> opt(s.params(), cfg);
  const double grads[3][2] = {{0.5, -1.0}, {-0.25, 2.0}, {0.1, 0.0}};
  double p_ref[2] = {1.0, -2.0}, m[2] = {0, 0}, v[2] = {0, 0};
  for (int t = 1; t <= 3; ++t) {
    for (int j = 0; j < 2; ++j) {
      s.g[j] = grads[t - 1][j];
      m[j] = 0.9 * m[j] + 0.1 * grads[t - 1][j];
      v[j] = 0.999 * v[j] + 0.001 * grads[t - 1][j] * grads[t - 1][j];
      const double mhat_scale = 0.1 / (1 - std::pow(0.9, t));
      p_ref[j] -= mhat_scale * m[j] / (std::sqrt(v[j]) / std::sqrt(1 - std::pow(0.999, t)) + 1e-8);
    }
    opt.step();
    CHECK(s.p[0] == doctest::Approx(p_ref[0]).epsilon(1e-14));
    CHECK(s.p[1] == doctest::Approx(p_ref[1]).epsilon(1e-14));
  }
  // First step moves each coordinate by ~lr (m_hat / sqrt(v_hat) = sign(g)).
  CHECK(opt.steps() == 3);
}

TEST_CASE("float Adam takes 1 - beta in double, rounded once (PyTorch's scalar alpha/value)") {
  // From zero moments one step gives m = fl(1 - b1) g and v = fl(1 - b2) g^2 with the scalars
  // rounded from double; 1.0f - 0.999f would give 0.0009999871 instead of 0.001f.
  float p[2] = {1.0f, -2.0f}, g[2] = {1.0f, 0.5f};
  Adam<float> opt(ParameterList<float>{{"p", p, g, 1, 2}}, AdamConfig{});
  opt.step();
  Checkpoint ck;
  opt.save(ck, "adam");
  float m[2], v[2];
  ck.get("adam.m.p", m, Shape{1, 2});
  ck.get("adam.v.p", v, Shape{1, 2});
  const float omb1 = static_cast<float>(1.0 - 0.9), omb2 = static_cast<float>(1.0 - 0.999);
  REQUIRE(omb2 != 1.0f - 0.999f);  // the two forms differ in float
  for (int j = 0; j < 2; ++j) {
    CHECK(m[j] == omb1 * g[j]);
    CHECK(v[j] == omb2 * (g[j] * g[j]));
  }
}

TEST_CASE("Adam adds eps after the bias-corrected sqrt(v), as PyTorch") {
  // With |g| = eps the first update is lr * g / (|g| + eps) = lr / 2; adding eps before the
  // bias correction would give lr * 1e-8 / (1e-8 + 1e-8 / sqrt(1e-3)) instead.
  Scalars s;
  s.g[0] = 1e-8;
  s.g[1] = -1e-8;
  AdamConfig cfg;
  cfg.lr = 0.01;
  Adam<double> opt(s.params(), cfg);
  opt.step();
  CHECK(s.p[0] == doctest::Approx(1.0 - 0.005).epsilon(1e-12));
  CHECK(s.p[1] == doctest::Approx(-2.0 + 0.005).epsilon(1e-12));
}

TEST_CASE("Adam weight decay is L2 on the gradient (torch Adam, not AdamW)") {
  Scalars s;
  s.g[0] = 0.0;
  s.g[1] = 0.0;
  AdamConfig cfg;
  cfg.lr = 0.1;
  cfg.weight_decay = 0.5;
  Adam<double> opt(s.params(), cfg);
  opt.step();
  // g_eff = 0.5 * p, so the first step is -lr * sign(p).
  CHECK(s.p[0] == doctest::Approx(0.9).epsilon(1e-7));
  CHECK(s.p[1] == doctest::Approx(-1.9).epsilon(1e-7));
  s.g[0] = 3.0;
  opt.zero_grad();
  CHECK(s.g[0] == 0.0);
}

TEST_CASE("Adam rejects bad hyper-parameters") {
  Scalars s;
  AdamConfig cfg;
  cfg.beta1 = 1.0;
  CHECK_THROWS_AS(Adam<double>(s.params(), cfg), InvalidArgument);
}

TEST_CASE("cosine annealing: closed form equals PyTorch's recursive form") {
  const double base = 3e-4;
  const long long T = 100;
  CosineAnnealingLR sched(base, T);
  Scalars s;
  Adam<double> opt(s.params(), AdamConfig{base});
  CHECK(sched.lr() == base);
  double rec = base;
  for (long long t = 1; t <= T; ++t) {
    sched.step(opt);
    rec = rec * (1 + std::cos(std::numbers::pi * t / T)) / (1 + std::cos(std::numbers::pi * (t - 1) / T));
    CHECK(opt.lr() == doctest::Approx(rec).epsilon(1e-9).scale(1e-12));
  }
  CHECK(sched.lr_at(T / 2) == doctest::Approx(base / 2));
  CHECK(std::abs(sched.lr_at(T)) < 1e-18);
}

TEST_CASE("Polyak update and hard copy") {
  double a[3] = {1, 2, 3}, b[3] = {10, 20, 30}, ga[3], gb[3];
  ParameterList<double> target{{"w", a, ga, 1, 3}}, source{{"w", b, gb, 1, 3}};
  soft_update(target, source, 0.005);
  CHECK(a[0] == doctest::Approx(0.005 * 10 + 0.995 * 1));
  CHECK(a[2] == doctest::Approx(0.005 * 30 + 0.995 * 3));
  copy_values(target, source);
  CHECK(a[1] == 20.0);
  double c[2], gc[2];
  CHECK_THROWS_AS(soft_update(target, ParameterList<double>{{"w", c, gc, 1, 2}}, 0.5), InvalidArgument);
}

}  // namespace nn_test_optim
