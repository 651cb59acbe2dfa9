// Deterministic probe of the arithmetic: a few SAC and IQL updates on fixed batches, GEMMs of
// awkward sizes (nn::gemm and Eigen's own product), Eigen reductions and transcendental maps,
// and an OTDF Sinkhorn scoring of toy data. Prints one FNV-1a hash of every result's bytes
// and the build's metadata. tests/portable/run.sh builds it with different -march values
// and compares the hashes: equal in portable mode (OTDF_PORTABLE), different otherwise.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "otdf/core/build_info.hpp"
#include "otdf/core/random.hpp"
#include "otdf/core/gemm.hpp"
#include "otdf/ot/costs.hpp"
#include "otdf/ot/deviation_scores.hpp"
#include "otdf/rl/iql.hpp"
#include "otdf/rl/sac.hpp"
#include "../rl/rl_test_util.hpp"

namespace {

struct Hash {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  template <class T>
  void value(T v) { bytes(&v, sizeof v); }
  template <class M>
  void matrix(const M& m) {
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j) value(m(i, j));
  }
  template <class T>
  void params(const otdf::nn::ParameterList<T>& ps) {
    for (const auto& p : ps) bytes(p.value, sizeof(T) * static_cast<std::size_t>(p.size()));
  }
};

template <class T>
otdf::RowMatrix<T> random_matrix(Eigen::Index r, Eigen::Index c, otdf::Rng& rng) {
  otdf::RowMatrix<T> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.normal());
  return m;
}

void probe_gemm(Hash& h, otdf::Rng& rng) {
  using otdf::nn::operand;
  otdf::nn::GemmContext<float> ctx;
  // Awkward sizes: not multiples of any vector width, inner dimension beyond one k block.
  for (auto [m, k, n] : {std::array<Eigen::Index, 3>{37, 301, 19}, {230, 273, 257}, {129, 1031, 67}}) {
    const auto a = random_matrix<float>(m, k, rng), b = random_matrix<float>(k, n, rng), bt = random_matrix<float>(n, k, rng);
    otdf::RowMatrix<float> c(m, n), d(m, n);
    otdf::nn::gemm(ctx, operand<float>(a), operand<float>(b), c, false, 1);
    otdf::nn::gemm(ctx, operand<float>(a), operand<float>(bt).transposed(), d, false, 1);
    h.matrix(c);
    h.matrix(d);
    otdf::RowMatrix<float> e = a * b;  // Eigen's own GEMM
    h.matrix(e);
    Eigen::VectorXf x = Eigen::VectorXf::Map(a.data(), k);
    h.value(x.sum());
    h.value(x.squaredNorm());
    h.value(x.array().exp().sum());
    h.value(x.array().tanh().sum());
    h.value(x.dot(Eigen::VectorXf::Map(b.data(), k)));
    Eigen::VectorXf g = b.transpose() * x;  // GEMV
    h.matrix(g);
  }
}

void probe_sac(Hash& h) {
  otdf::Rng rng(11);
  const Eigen::Index S = 17, A = 6, B = 64;
  otdf::rl::SacConfig cfg;
  cfg.batch = B;
  otdf::rl::Sac<float> sac(S, A, 1.0f, rng, cfg);
  otdf::rl::TransitionBatch<float> b;
  b.obs = random_matrix<float>(B, S, rng);
  b.next_obs = random_matrix<float>(B, S, rng);
  b.act = random_matrix<float>(B, A, rng).array().tanh().matrix();
  b.reward = random_matrix<float>(B, 1, rng).col(0);
  b.terminal = otdf::Vector<float>::Zero(B);
  for (int step = 0; step < 5; ++step) {
    const auto st = sac.update(b, rng);
    h.value(st.q_loss);
    h.value(st.policy_loss);
    h.value(st.alpha);
  }
  h.params(sac.policy().parameters());
  h.params(sac.critic().parameters());
}

void probe_iql(Hash& h) {
  otdf::Rng rng(12);
  const Eigen::Index S = 17, A = 6;
  otdf::rl::IQL<float> iql(S, A, 1.0f, otdf::rl::IqlConfig{}, rng);
  const auto b = otdf::rl::testing::random_batch<float>(230, S, A, rng);
  for (int step = 0; step < 5; ++step) {
    const auto l = iql.train_step(b, rng);
    h.value(l.q);
    h.value(l.v);
    h.value(l.actor);
  }
  h.params(iql.parameters());
}

void probe_sinkhorn(Hash& h) {
  otdf::Rng rng(13);
  const auto xs = random_matrix<double>(700, 40, rng), xt = random_matrix<double>(300, 40, rng);
  otdf::ot::ScoreOptions opt;
  opt.chunk = 350;
  opt.threads = 1;
  const auto r = otdf::ot::deviation_scores(xs, xt, otdf::ot::Cosine{}, otdf::ot::Sinkhorn{}, opt);
  h.matrix(r.score);
  const auto q = otdf::ot::deviation_scores(xs, xt, otdf::ot::SqEuclidean{}, otdf::ot::Sinkhorn{}, opt);
  h.matrix(q.score);
}

}  // namespace

int main() {
  otdf::Rng rng(7);
  Hash all;
  const auto run = [&](const char* name, auto&& f) {
    Hash one;
    f(one);
    all.value(one.h);
    std::printf("%-9s %016llx\n", name, static_cast<unsigned long long>(one.h));
  };
  run("gemm", [&](Hash& h) { probe_gemm(h, rng); });
  run("sac", [&](Hash& h) { probe_sac(h); });
  run("iql", [&](Hash& h) { probe_iql(h); });
  run("sinkhorn", [&](Hash& h) { probe_sinkhorn(h); });
  std::printf("build: %s\n", otdf::build_info_line().c_str());
  std::printf("hash %016llx\n", static_cast<unsigned long long>(all.h));
  return 0;
}
