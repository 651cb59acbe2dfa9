// User-defined behavior models against the BehaviorModel concept: the minimal skeleton
// (user_model_skeleton.hpp) satisfies it, models missing a part do not, and the example's
// kernel density model (examples/kernel_behavior.hpp) has the exact action gradient.
#include <doctest/doctest.h>

#include "../../examples/kernel_behavior.hpp"
#include "../nn/gradcheck.hpp"
#include "otdf/behavior/cvae.hpp"
#include "otdf/behavior/gaussian.hpp"
#include "user_model_skeleton.hpp"

namespace behavior_test_user_model {

using namespace otdf;
using namespace otdf::behavior;

static_assert(BehaviorModel<user::UniformBehavior>);
static_assert(BehaviorModel<example::KernelBehavior<float>>);
static_assert(BehaviorModel<CVAE<float>> && BehaviorModel<GaussianBehavior<float>>);

namespace {
// The skeleton with one part missing each.
struct NoConfig : user::UniformBehavior {
  using Config = void;
};
struct OldConstructor {  // the pre-concept form (s, a, rng): not constructible as a backbone is
  using Scalar = float;
  struct Config {};
  OldConstructor(Index, Index, Rng&) {}
  [[nodiscard]] Index state_dim() const { return 1; }
  [[nodiscard]] Index action_dim() const { return 1; }
  FitResult fit(const ConstMatrixRef<float>&, const ConstMatrixRef<float>&, Rng&, const FitConfig&) { return {}; }
  const Vector<float>& log_prob(const ConstMatrixRef<float>&, const ConstMatrixRef<float>&, Rng&, RowMatrix<float>*) {
    return v;
  }
  void save(nn::Checkpoint&, const std::string&) const {}
  void load(const nn::Checkpoint&, const std::string&) {}
  Vector<float> v;
};
struct NoSave : OldConstructor {
  NoSave(Index s, Index a, float, const Config&, Rng& r) : OldConstructor(s, a, r) {}
  void save() = delete;
};
struct ConfigWithoutDefault : OldConstructor {  // OTDF's config holds a Config{}: refused by the concept
  struct Config {
    explicit Config(int) {}
  };
  ConfigWithoutDefault(Index s, Index a, float, const Config&, Rng& r) : OldConstructor(s, a, r) {}
};
static_assert(std::constructible_from<ConfigWithoutDefault, Index, Index, float, const ConfigWithoutDefault::Config&, Rng&>);
}  // namespace
static_assert(!BehaviorModel<NoConfig>);
static_assert(!BehaviorModel<OldConstructor>);
static_assert(!BehaviorModel<NoSave>);
static_assert(!BehaviorModel<ConfigWithoutDefault>);

TEST_CASE("the skeleton: constant log-likelihood, zero gradient") {
  Rng rng(1);
  user::UniformBehavior m(3, 2, 1.0f, {}, rng);
  RowMatrix<float> s = RowMatrix<float>::Zero(4, 3), a = RowMatrix<float>::Zero(4, 2), g;
  const auto& lp = m.log_prob(s, a, rng, &g);
  CHECK(lp.size() == 4);
  CHECK(lp[0] == doctest::Approx(-2 * std::log(2.0)));
  CHECK(g.isZero());
}

TEST_CASE("kernel density behavior model: exact d log beta / d a, normalized in a, checkpoint") {
  Rng rng(7);
  const Index S = 3, A = 2, N = 200;
  const auto states = nn::testing::random_matrix(N, S, rng), actions = nn::testing::random_matrix(N, A, rng, 0.5);
  example::KernelBehavior<double>::Config cfg;
  cfg.max_points = 120;
  example::KernelBehavior<double> m(S, A, 1.0, cfg, rng);
  const FitResult fr = m.fit(states, actions, rng, FitConfig{});
  CHECK(m.points() == 120);
  CHECK(std::isfinite(fr.final_loss));

  RowMatrix<double> s = states.topRows(10), a = actions.topRows(10) + nn::testing::random_matrix(10, A, rng, 0.1), g;
  m.log_prob(s, a, rng, &g);
  const double err = nn::testing::max_grad_error(a.data(), a.size(), g.data(), [&] { return m.log_prob(s, a, rng).sum(); });
  CHECK(err < 1e-7);

  // beta(.|s) integrates to 1 over the action (A = 1 grid check)
  example::KernelBehavior<double> m1(1, 1, 1.0, cfg, rng);
  m1.fit(states.leftCols(1), actions.leftCols(1), rng, FitConfig{});
  const Index K = 4001;
  RowMatrix<double> s1 = RowMatrix<double>::Constant(K, 1, 0.3), a1(K, 1);
  for (Index k = 0; k < K; ++k) a1(k, 0) = -5.0 + 10.0 * static_cast<double>(k) / static_cast<double>(K - 1);
  const auto& lp1 = m1.log_prob(s1, a1, rng);
  CHECK(lp1.array().exp().sum() * (10.0 / static_cast<double>(K - 1)) == doctest::Approx(1.0).epsilon(1e-4));

  nn::Checkpoint ck;
  m.save(ck, "behavior");
  example::KernelBehavior<double> r(S, A, 1.0, cfg, rng);
  r.load(ck, "behavior");
  CHECK(r.log_prob(s, a, rng) == m.log_prob(s, a, rng));
}

TEST_CASE("kernel density behavior model: a fit in chunks draws the random stream of one fit (the concept's rule)") {
  Rng data_rng(8);
  const auto states = nn::testing::random_matrix(150, 3, data_rng), actions = nn::testing::random_matrix(150, 2, data_rng, 0.5);
  example::KernelBehavior<double>::Config cfg;
  cfg.max_points = 100;
  Rng once_rng(1), chunks_rng(1), unused(0);
  example::KernelBehavior<double> once(3, 2, 1.0, cfg, unused), chunked(3, 2, 1.0, cfg, unused);
  FitConfig whole, chunk;
  whole.steps = 300;
  chunk.steps = 100;
  long long steps_reported = 0;
  chunk.on_step = [&](long long, double) { ++steps_reported; };
  once.fit(states, actions, once_rng, whole);
  for (int c = 0; c < 3; ++c) chunked.fit(states, actions, chunks_rng, chunk);
  CHECK(once_rng.next() == chunks_rng.next());  // the same draws
  CHECK(chunked.log_prob(states, actions, unused) == once.log_prob(states, actions, unused));
  CHECK(steps_reported == 1);  // one pass, reported once; later chunks keep the fit
  // other data: a new fit
  const RowMatrix<double> shifted = states.array() + 1.0;
  chunked.fit(shifted, actions, chunks_rng, FitConfig{});
  CHECK(chunked.log_prob(states, actions, unused) != once.log_prob(states, actions, unused));
}

}  // namespace behavior_test_user_model
