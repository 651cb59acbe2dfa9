// CVAE behavior model: training loss value and gradient, dataset log-likelihood (official and
// importance-weighted) against a direct evaluation, its exact gradient w.r.t. the action and,
// chained through the reparameterized policy sample, w.r.t. the policy parameters;
// determinism; fitting a multi-modal action distribution separates in- and out-of-support.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "../nn/gradcheck.hpp"
#include "otdf/core/simd.hpp"
#include "otdf/behavior/cvae.hpp"
#include "otdf/behavior/gaussian.hpp"
#include "otdf/nn/policies.hpp"

namespace behavior_test_cvae {

using namespace otdf;
using namespace otdf::nn;
using namespace otdf::behavior;
using testing::Mat;
using testing::max_grad_error;
using testing::random_matrix;

static_assert(BehaviorModel<CVAE<float>>);
static_assert(BehaviorModel<CVAE<double, ImportanceWeightedEstimator>>);
static_assert(BehaviorModel<GaussianBehavior<float>>);

namespace {
CvaeConfig small_config(int threads = 2) {
  CvaeConfig c;
  c.hidden = 12;
  c.samples = 4;
  c.tile_states = 2;  // several tiles per thread
  c.threads = threads;
  return c;
}

// Direct, single-threaded evaluation of the likelihood estimators from the definitions.
template <class Model>
Vector<double> reference_log_prob(Model& m, const Mat& s, const Mat& a, const Mat& eps, bool iw) {
  const Eigen::Index B = s.rows(), S = s.cols(), A = a.cols(), L = m.latent_dim();
  const int M = m.config().samples;
  const double var = m.config().beta / 4;
  Mat ein(B, S + A);
  ein << s, a;
  const Mat head = m.encoder().forward(ein);
  Vector<double> out(B);
  for (Eigen::Index i = 0; i < B; ++i) {
    std::vector<double> terms;
    for (int k = 0; k < M; ++k) {
      Mat din(1, S + L);
      double log_q = 0, log_p = 0;
      for (Eigen::Index l = 0; l < L; ++l) {
        const double ls = std::clamp(head(i, L + l), -4.0, 15.0), e = eps(i * M + k, l);
        const double z = head(i, l) + std::exp(ls) * e;
        din(0, S + l) = z;
        log_q += -0.5 * e * e - ls - 0.5 * std::log(2 * std::numbers::pi);
        log_p += -0.5 * z * z - 0.5 * std::log(2 * std::numbers::pi);
      }
      din.leftCols(S) = s.row(i);
      const Mat mu = m.max_action() * m.decoder().forward(din);
      double ll = 0;
      for (Eigen::Index d = 0; d < A; ++d)
        ll += -0.5 * std::log(2 * std::numbers::pi * var) - std::pow(a(i, d) - mu(0, d), 2) / (2 * var);
      terms.push_back(iw ? ll + log_p - log_q : ll);
    }
    const double mx = *std::max_element(terms.begin(), terms.end());
    double sum = 0;
    for (double t : terms) sum += std::exp(t - mx);
    out[i] = mx + std::log(sum) - (iw ? std::log(static_cast<double>(M)) : 0.0);
  }
  return out;
}

template <class Model>
void check_log_prob(bool iw) {
  Rng rng(21);
  Model m(3, 2, 1.5, small_config(), rng);
  const Mat s = random_matrix(7, 3, rng), eps = random_matrix(7 * 4, 4, rng);
  Mat a = random_matrix(7, 2, rng, 0.6);
  Mat da;
  const Vector<double> lp = m.log_prob_with_noise(s, a, eps, &da);
  const Vector<double> ref = reference_log_prob(m, s, a, eps, iw);
  for (int i = 0; i < 7; ++i) CHECK(lp[i] == doctest::Approx(ref[i]).epsilon(1e-12));
  // Exact gradient w.r.t. the action, through decoder likelihood and encoder samples.
  const Vector<double> w = random_matrix(7, 1, rng);
  auto loss = [&] { return m.log_prob_with_noise(s, a, eps).dot(w); };
  Mat dw = da;
  dw.array().colwise() *= w.array();
  CHECK(max_grad_error(a.data(), a.size(), dw.data(), loss) < 1e-7);
}
}  // namespace

TEST_CASE("official dataset_prob: value against the definition and exact action gradient") {
  check_log_prob<CVAE<double>>(false);
}

TEST_CASE("importance-weighted estimator: value against the definition and exact action gradient") {
  check_log_prob<CVAE<double, ImportanceWeightedEstimator>>(true);
}

TEST_CASE("CVAE training loss: MSE + 0.5 KL value and weight gradients") {
  Rng rng(5);
  CVAE<double> m(3, 2, 1.0, small_config(), rng);
  const Mat s = random_matrix(6, 3, rng), a = random_matrix(6, 2, rng, 0.5), eps = random_matrix(6, 4, rng);
  m.optimizer().zero_grad();
  const double l = m.loss_with_noise(s, a, eps);
  // Independent value: encoder -> z -> decoder by plain forward calls.
  Mat ein(6, 5);
  ein << s, a;
  const Mat head = m.encoder().forward(ein);
  double kl = 0;
  Mat din(6, 7);
  din.leftCols(3) = s;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 4; ++j) {
      const double mu = head(i, j), ls = std::clamp(head(i, 4 + j), -4.0, 15.0);
      kl += -0.5 * (1 + 2 * ls - mu * mu - std::exp(2 * ls)) / 24;
      din(i, 3 + j) = mu + std::exp(ls) * eps(i, j);
    }
  const double mse = (m.decoder().forward(din) - a).squaredNorm() / 12;
  CHECK(l == doctest::Approx(mse + 0.5 * kl).epsilon(1e-12));

  m.optimizer().zero_grad();
  m.loss_with_noise(s, a, eps);
  // (re-evaluating the loss accumulates into the gradient buffers, so copy them first)
  auto loss = [&] { return m.loss_with_noise(s, a, eps); };
  std::vector<Mat> grads;
  for (auto& p : m.parameters()) grads.push_back(Eigen::Map<Mat>(p.grad, p.rows, p.cols));
  std::size_t idx = 0;
  for (auto& p : m.parameters()) {
    CAPTURE(p.name);
    CHECK(max_grad_error(p.value, p.size(), grads[idx++].data(), loss, 60) < 1e-7);
  }
}

TEST_CASE("encoder log_std clamp [-4, 15]: no gradient through a clamped log_std") {
  Rng rng(6);
  CVAE<double> m(2, 1, 1.0, small_config(), rng);
  auto& head = m.encoder().layer(2);
  head.weight().row(2).setZero();  // raw log_std of latent 0 := -10 -> clamped to -4
  head.bias()[2] = -10.0;
  const Mat s = random_matrix(3, 2, rng), a = random_matrix(3, 1, rng, 0.5), eps = random_matrix(3, 2, rng);
  m.optimizer().zero_grad();
  m.loss_with_noise(s, a, eps);
  CHECK(head.bias_grad()[2] == 0.0);
  CHECK(head.bias_grad()[3] != 0.0);
}

TEST_CASE("chain rule: policy -> reparameterized action -> CVAE log-likelihood") {
  Rng rng(8);
  CVAE<double> cvae(3, 2, 1.0, small_config(), rng);
  TanhGaussianPolicy<double> pi(3, 2, 1.0, rng, {10, 2});
  const Mat s = random_matrix(5, 3, rng), pol_eps = random_matrix(5, 2, rng), vae_eps = random_matrix(5 * 4, 4, rng);
  // L = -0.5 * mean_i log beta(pi~(s_i) | s_i), the OTDF policy regularizer.
  auto loss = [&] {
    pi.forward(s);
    const Mat a = pi.sample_with_noise(pol_eps);
    return -0.5 * cvae.log_prob_with_noise(s, a, vae_eps).mean();
  };
  pi.zero_grad();
  pi.forward(s);
  const Mat a = pi.sample_with_noise(pol_eps);
  Mat da;
  cvae.log_prob_with_noise(s, a, vae_eps, &da);
  pi.add_grad_sample(-0.5 / 5 * da);
  pi.backward();
  for (auto& p : pi.parameters()) {
    CAPTURE(p.name);
    const Mat g = Eigen::Map<Mat>(p.grad, p.rows, p.cols);
    CHECK(max_grad_error(p.value, p.size(), g.data(), loss, 200) < 1e-7);
  }
}

namespace {
// One training step on `rows` random (s, a) pairs (S-dim states, 3-dim actions), then
// [log_prob | d log_prob / da] of the first `eval_rows` of them.
RowMatrix<float> step_then_log_prob(const CvaeConfig& c, Eigen::Index S, Eigen::Index rows, Eigen::Index eval_rows,
                                    std::uint64_t seed) {
  Rng rng(seed);
  CVAE<float> m(S, 3, 1.0f, c, rng);
  const RowMatrix<float> s = random_matrix(rows, S, rng).cast<float>();
  const RowMatrix<float> a = (0.5 * random_matrix(rows, 3, rng)).cast<float>();
  m.train_step(s, a, rng);
  RowMatrix<float> da;
  const Vector<float> lp = m.log_prob(s.topRows(eval_rows), a.topRows(eval_rows), rng, &da);
  RowMatrix<float> out(eval_rows, 4);
  out << lp, da;
  return out;
}
}  // namespace

TEST_CASE("same seed and thread count give bit-identical likelihoods and gradients") {
  CvaeConfig c;
  c.hidden = 32;
  c.threads = 2;
  const RowMatrix<float> a = step_then_log_prob(c, 5, 37, 37, 3), b = step_then_log_prob(c, 5, 37, 37, 3);
  CHECK((a - b).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(a.allFinite());
}

TEST_CASE("the thread count (CvaeConfig::threads, 1 to 3) does not change a bit, with products big enough to split") {
  // Official width and batch: the encoder products (256 x 750 x 750) are split over threads.
  // Every GEMM path here sums each output in a fixed order (packed kernels, gemm_portable);
  // only Eigen's own GEMM (non-x86 builds without OTDF_PORTABLE) depends on the split.
#if !defined(OTDF_PORTABLE)
  if (simd::kernel_isa == simd::KernelIsa::portable) return;
#endif
  auto run = [](int threads) {
    CvaeConfig c;  // the official 750-wide networks
    c.threads = threads;
    return step_then_log_prob(c, 11, 256, 60, 9);
  };
  const RowMatrix<float> one = run(1);
  REQUIRE(one.allFinite());
  for (int t : {2, 3}) CHECK((run(t) - one).cwiseAbs().maxCoeff() == 0.0f);
}

TEST_CASE("CVAE fitted to a multi-modal action distribution separates in- and out-of-support actions") {
  // 2-D actions from four modes at (+-0.5, +-0.5), small noise, independent of the state.
  Rng rng(2024);
  const Eigen::Index N = 2000;
  const double modes[4][2] = {{0.5, 0.5}, {-0.5, 0.5}, {0.5, -0.5}, {-0.5, -0.5}};
  RowMatrix<float> s(N, 2), a(N, 2);
  for (Eigen::Index i = 0; i < N; ++i) {
    const auto m = rng.below(4);
    s(i, 0) = static_cast<float>(rng.uniform(-1, 1));
    s(i, 1) = static_cast<float>(rng.uniform(-1, 1));
    a(i, 0) = static_cast<float>(modes[m][0] + 0.03 * rng.normal());
    a(i, 1) = static_cast<float>(modes[m][1] + 0.03 * rng.normal());
  }
  CvaeConfig cfg;
  cfg.hidden = 64;
  cfg.beta = 0.02;  // decoder std 0.07: the likelihood resolves the 0.3 support margin
  CVAE<float> model(2, 2, 1.0f, cfg, rng);
  FitConfig fit;
  fit.steps = 2500;
  const FitResult r = model.fit(s, a, rng, fit);
  CHECK(std::isfinite(r.final_loss));

  // Query sets: in-support = fresh draws from the modes; out-of-support = uniform in the
  // box [-1, 1]^2 at distance >= 0.3 from every mode.
  const Eigen::Index Q = 200;
  RowMatrix<float> qs(Q, 2), in(Q, 2), out(Q, 2);
  for (Eigen::Index i = 0; i < Q; ++i) {
    qs(i, 0) = static_cast<float>(rng.uniform(-1, 1));
    qs(i, 1) = static_cast<float>(rng.uniform(-1, 1));
    const auto m = rng.below(4);
    in(i, 0) = static_cast<float>(modes[m][0] + 0.03 * rng.normal());
    in(i, 1) = static_cast<float>(modes[m][1] + 0.03 * rng.normal());
    for (;;) {
      const double x = rng.uniform(-1, 1), y = rng.uniform(-1, 1);
      double d = 10;
      for (const auto& md : modes) d = std::min(d, std::hypot(x - md[0], y - md[1]));
      if (d >= 0.3) {
        out(i, 0) = static_cast<float>(x);
        out(i, 1) = static_cast<float>(y);
        break;
      }
    }
  }
  const Vector<float> lin = model.log_prob(qs, in, rng);
  const Vector<float> lout = model.log_prob(qs, out, rng);
  std::vector<float> vin(lin.data(), lin.data() + Q), vout(lout.data(), lout.data() + Q);
  std::sort(vin.begin(), vin.end());
  std::sort(vout.begin(), vout.end());
  MESSAGE("log-lik in-support median " << vin[Q / 2] << ", out-of-support median " << vout[Q / 2]
                                       << ", in 10% quantile " << vin[Q / 10] << ", out 90% quantile "
                                       << vout[9 * Q / 10]);
  CHECK(lin.mean() - lout.mean() >= 5.0f);
  CHECK(vin[Q / 2] - vout[Q / 2] >= 5.0f);  // not just on average: the medians separate too
}

TEST_CASE("CVAE checkpoint round trip") {
  Rng rng(1);
  CVAE<float> a(3, 2, 1.0f, small_config(), rng), b(3, 2, 1.0f, small_config(), rng);
  const RowMatrix<float> s = random_matrix(4, 3, rng).cast<float>(), act = (0.3 * random_matrix(4, 2, rng)).cast<float>();
  a.train_step(s, act, rng);
  Checkpoint ck;
  a.save(ck, "vae");
  b.load(ck, "vae");
  Rng r1(5), r2(5);
  const Vector<float> la = a.log_prob(s, act, r1), lb = b.log_prob(s, act, r2);
  CHECK((la - lb).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(b.optimizer().steps() == 1);
}

TEST_CASE("CVAE rejects mismatched batches") {
  Rng rng(1);
  CVAE<float> m(3, 2, 1.0f, small_config(), rng);
  RowMatrix<float> s(4, 3), a(4, 3);
  s.setZero();
  a.setZero();
  CHECK_THROWS_AS(m.log_prob(s, a, rng), InvalidArgument);
  CHECK_THROWS_AS(m.fit(s, a, rng), InvalidArgument);
}

}  // namespace behavior_test_cvae
