// Transition buffers: stored vs shifted next observations, not_done, gathering with weights,
// uniform sampling through an explicit Rng, CORL state statistics; StepLosses logging.
#include <doctest/doctest.h>

#include <xtensor/xbuilder.hpp>

#include "otdf/data/dataset.hpp"
#include "otdf/rl/backbone.hpp"
#include "otdf/rl/transition_buffer.hpp"

namespace rl_test_replay {

using namespace otdf;
using namespace otdf::rl;

namespace {
data::TransitionDataset tiny(std::size_t n) {
  data::TransitionDataset d;
  d.observations = xt::empty<float>({n, std::size_t{2}});
  d.next_observations = xt::empty<float>({n, std::size_t{2}});
  d.actions = xt::empty<float>({n, std::size_t{1}});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  for (std::size_t i = 0; i < n; ++i) {
    d.observations(i, 0) = static_cast<float>(i);
    d.observations(i, 1) = static_cast<float>(10 * i);
    d.next_observations(i, 0) = static_cast<float>(100 + i);  // differs from observations[i+1]
    d.next_observations(i, 1) = static_cast<float>(200 + i);
    d.actions(i, 0) = static_cast<float>(-static_cast<double>(i));
    d.rewards(i) = static_cast<float>(0.5 * static_cast<double>(i));
  }
  d.terminals(2) = 1.0f;
  return d;
}
}  // namespace

TEST_CASE("TransitionBuffer: stored and shifted next observations, not_done") {
  const auto d = tiny(5);
  TransitionBuffer<double> stored(d), shifted(d, data::NextObs::shifted);
  CHECK(stored.size() == 5);
  CHECK(shifted.size() == 4);  // the official target loader drops the last row
  CHECK(stored.next_states()(1, 0) == 101.0);
  CHECK(shifted.next_states()(1, 0) == 2.0);  // observations[i + 1]
  CHECK(shifted.next_states()(3, 1) == 40.0);
  CHECK(stored.not_done()[2] == 0.0);
  CHECK(stored.not_done()[1] == 1.0);
  CHECK(shifted.rewards()[3] == 1.5);
  CHECK_THROWS_AS(TransitionBuffer<float>(tiny(1), data::NextObs::shifted), DataError);
}

TEST_CASE("gather and sample_rows") {
  const auto d = tiny(6);
  TransitionBuffer<float> buf(d);
  MixedBatch<float> b;
  b.resize(4, 2, 1);
  const Index rows[2] = {4, 1};
  const double w[2] = {0.25, 0.5};
  buf.gather(rows, w, b, 0);
  buf.gather(rows, {}, b, 2);
  CHECK(b.states(0, 1) == 40.0f);
  CHECK(b.actions(1, 0) == -1.0f);
  CHECK(b.next_states(2, 0) == 104.0f);
  CHECK(b.weights[0] == 0.25f);
  CHECK(b.weights[1] == 0.5f);
  CHECK(b.weights[3] == 1.0f);
  const double bad[1] = {1.0};
  CHECK_THROWS_AS(buf.gather(rows, bad, b, 0), InvalidArgument);

  // same seed -> same rows; rows cover [0, n) about uniformly
  Rng r1(3), r2(3);
  std::vector<Index> a, c;
  sample_rows(r1, 6, 6000, a);
  sample_rows(r2, 6, 6000, c);
  CHECK(a == c);
  std::vector<int> count(6, 0);
  for (Index i : a) {
    REQUIRE(i >= 0);
    REQUIRE(i < 6);
    ++count[static_cast<std::size_t>(i)];
  }
  for (int k : count) CHECK(std::abs(k - 1000) < 150);  // ~5 sigma
  CHECK_THROWS_AS(sample_rows(r1, 0, 3, a), InvalidArgument);
}

TEST_CASE("state_statistics: population mean and std + 1e-3 over several buffers; normalization") {
  const auto d = tiny(4);
  TransitionBuffer<double> a(d), b(d, data::NextObs::shifted);
  const TransitionBuffer<double>* bufs[] = {&a, &b};
  const auto st = state_statistics<double>(bufs);
  // column 0 over {0,1,2,3} and {0,1,2}: mean 9/7
  const double m = 9.0 / 7.0;
  double var = 0;
  for (double x : {0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0}) var += (x - m) * (x - m) / 7.0;
  CHECK(st.mean[0] == doctest::Approx(m));
  CHECK(st.std[0] == doctest::Approx(std::sqrt(var) + 1e-3));
  CHECK(st.mean[1] == doctest::Approx(10 * m));
  a.normalize(st);
  CHECK(a.states()(3, 0) == doctest::Approx((3 - m) / (std::sqrt(var) + 1e-3)));
  CHECK(a.next_states()(0, 0) == doctest::Approx((100 - m) / (std::sqrt(var) + 1e-3)));
}

TEST_CASE("StepLosses::for_each reports only the filled fields") {
  StepLosses l;
  l.q = 1.5;
  l.actor = -2;
  std::vector<std::string> names;
  l.for_each([&](const char* n, double) { names.emplace_back(n); });
  CHECK(names == std::vector<std::string>{"q_loss", "actor_loss"});
}

}  // namespace rl_test_replay
