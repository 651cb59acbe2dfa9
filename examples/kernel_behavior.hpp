#pragma once
// A user-defined behavior model for the examples and tests: a conditional kernel density
// estimate of the target data (Nadaraya-Watson), written against the BehaviorModel concept only:
//
//   beta(a | s) = sum_j w_j(s) N(a; a_j, diag h_a^2),   w_j(s) = softmax_j(-|(s - s_j) / h_s|^2 / 2)
//
// over up to Config::max_points reference transitions (s_j, a_j) drawn from the fitted data.
// Bandwidths: Scott's rule h = sigma * n^(-1/(d+4)) per dimension (d = state_dim + action_dim),
// times Config::bandwidth_scale. log_prob is exact and deterministic (the rng is unused), and its
// action gradient is exact:
//   d log beta(a|s) / d a = sum_j r_j (a_j - a) / h_a^2,   r_j = the posterior responsibility of j.
// Fitting is one pass (pick the reference points, set the bandwidths). OTDF::pretrain_behavior
// calls fit in chunks of <= 100 steps, and the concept asks that chunks draw the random stream of
// one call: so a fit on the data already fitted (the same buffer) keeps the fit and draws
// nothing; a fit on other data replaces it. The checkpoint keeps the reference points and
// bandwidths, so a resumed run needs no refit.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include "otdf/behavior/concepts.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace example {

template <class T = float>
class KernelBehavior {
 public:
  using Scalar = T;
  struct Config {
    otdf::Index max_points = 512;  // reference transitions kept from the fitted data
    double bandwidth_scale = 1.0;  // times Scott's rule
    double min_bandwidth = 1e-3;   // per dimension, guards constant columns
  };

  KernelBehavior(otdf::Index state_dim, otdf::Index action_dim, T /*max_action: unused*/, const Config& cfg,
                 otdf::Rng& /*rng: nothing random at construction*/)
      : S_(state_dim), A_(action_dim), cfg_(cfg) {
    otdf::detail::require(state_dim > 0 && action_dim > 0 && cfg.max_points > 0 && cfg.bandwidth_scale > 0,
                          "KernelBehavior: invalid sizes or config");
  }

  [[nodiscard]] otdf::Index state_dim() const { return S_; }
  [[nodiscard]] otdf::Index action_dim() const { return A_; }
  [[nodiscard]] otdf::Index points() const { return ref_s_.rows(); }
  [[nodiscard]] const otdf::Vector<T>& state_bandwidth() const { return hs_; }
  [[nodiscard]] const otdf::Vector<T>& action_bandwidth() const { return ha_; }

  // Keeps min(N, max_points) rows drawn without replacement (partial Fisher-Yates on rng) and
  // sets the bandwidths; final_loss = the mean negative log-likelihood of cfg.batch fitted rows.
  otdf::behavior::FitResult fit(const otdf::ConstMatrixRef<T>& states, const otdf::ConstMatrixRef<T>& actions,
                                otdf::Rng& rng, const otdf::behavior::FitConfig& cfg = {}) {
    const otdf::Index n = states.rows();
    otdf::detail::require(n > 0 && actions.rows() == n && states.cols() == S_ && actions.cols() == A_,
                          "KernelBehavior::fit: expected N x state_dim states and N x action_dim actions");
    const FittedData data{states.data(), actions.data(), n};
    if (points() > 0 && data == fitted_) return {last_loss_, cfg.steps};  // a later chunk of the same fit
    fitted_ = data;
    const otdf::Index m = std::min(n, cfg_.max_points);
    std::vector<otdf::Index> idx(static_cast<std::size_t>(n));
    std::iota(idx.begin(), idx.end(), otdf::Index{0});
    for (otdf::Index i = 0; i < m; ++i)
      std::swap(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(i + static_cast<otdf::Index>(rng.below(static_cast<std::uint64_t>(n - i))))]);
    ref_s_.resize(m, S_);
    ref_a_.resize(m, A_);
    for (otdf::Index i = 0; i < m; ++i) {
      ref_s_.row(i) = states.row(idx[static_cast<std::size_t>(i)]);
      ref_a_.row(i) = actions.row(idx[static_cast<std::size_t>(i)]);
    }
    const double factor = cfg_.bandwidth_scale * std::pow(static_cast<double>(m), -1.0 / static_cast<double>(S_ + A_ + 4));
    hs_ = bandwidths(ref_s_, factor);
    ha_ = bandwidths(ref_a_, factor);
    const otdf::Index b = std::min<otdf::Index>(m, std::max<otdf::Index>(1, cfg.batch));
    const otdf::Vector<T>& lp = log_prob(ref_s_.topRows(b), ref_a_.topRows(b), rng, nullptr);
    last_loss_ = -static_cast<double>(lp.mean());
    if (cfg.on_step) cfg.on_step(0, last_loss_);  // one step: nothing to iterate
    return {last_loss_, cfg.steps};
  }

  // Per-row log beta(a_i | s_i); d_actions (when given) = d log beta / d a (B x A).
  const otdf::Vector<T>& log_prob(const otdf::ConstMatrixRef<T>& states, const otdf::ConstMatrixRef<T>& actions,
                                  otdf::Rng& /*unused: exact*/, otdf::RowMatrix<T>* d_actions = nullptr) {
    otdf::detail::require(points() > 0, "KernelBehavior::log_prob: fit the model first");
    const otdf::Index B = states.rows(), M = points();
    otdf::detail::require(actions.rows() == B && states.cols() == S_ && actions.cols() == A_,
                          "KernelBehavior::log_prob: expected B x state_dim states and B x action_dim actions");
    value_.resize(B);
    if (d_actions) d_actions->resize(B, A_);
    const T log_norm = -ha_.array().log().sum() - static_cast<T>(0.5 * static_cast<double>(A_) * std::log(2.0 * std::numbers::pi));
    std::vector<T> ws(static_cast<std::size_t>(M)), wa(static_cast<std::size_t>(M));
    for (otdf::Index i = 0; i < B; ++i) {
      for (otdf::Index j = 0; j < M; ++j) {
        ws[static_cast<std::size_t>(j)] = T(-0.5) * ((states.row(i) - ref_s_.row(j)).array() / hs_.transpose().array()).square().sum();
        wa[static_cast<std::size_t>(j)] = T(-0.5) * ((actions.row(i) - ref_a_.row(j)).array() / ha_.transpose().array()).square().sum();
      }
      // log w_j = ws_j - logsumexp(ws); log beta = logsumexp_j(log w_j + wa_j) + log_norm
      const T lse_s = logsumexp(ws);
      for (otdf::Index j = 0; j < M; ++j) wa[static_cast<std::size_t>(j)] += ws[static_cast<std::size_t>(j)];
      const T lse = logsumexp(wa);
      value_[i] = lse - lse_s + log_norm;
      if (d_actions) {
        auto g = d_actions->row(i);
        g.setZero();
        for (otdf::Index j = 0; j < M; ++j) {
          const T r = std::exp(wa[static_cast<std::size_t>(j)] - lse);  // responsibility of point j
          g += r * (ref_a_.row(j) - actions.row(i));
        }
        g.array() /= ha_.transpose().array().square();
      }
    }
    return value_;
  }

  void save(otdf::nn::Checkpoint& ck, const std::string& prefix) const {
    ck.put_scalar(prefix + ".points", static_cast<std::int64_t>(points()));
    if (points() == 0) return;
    ck.put(prefix + ".states", ref_s_);
    ck.put(prefix + ".actions", ref_a_);
    ck.put(prefix + ".state_bandwidth", hs_);
    ck.put(prefix + ".action_bandwidth", ha_);
  }
  void load(const otdf::nn::Checkpoint& ck, const std::string& prefix) {
    const auto m = ck.get_scalar<std::int64_t>(prefix + ".points");
    ref_s_.resize(m, S_);
    ref_a_.resize(m, A_);
    hs_.resize(S_);
    ha_.resize(A_);
    if (m == 0) return;
    ck.get(prefix + ".states", ref_s_);
    ck.get(prefix + ".actions", ref_a_);
    ck.get(prefix + ".state_bandwidth", hs_);
    ck.get(prefix + ".action_bandwidth", ha_);
  }

 private:
  otdf::Vector<T> bandwidths(const otdf::RowMatrix<T>& x, double factor) const {
    otdf::Vector<T> h(x.cols());
    for (otdf::Index k = 0; k < x.cols(); ++k) {
      const auto c = x.col(k).template cast<double>();
      const double mean = c.mean();
      const double sd = x.rows() > 1 ? std::sqrt((c.array() - mean).square().sum() / static_cast<double>(x.rows() - 1)) : 1.0;
      h[k] = static_cast<T>(std::max(cfg_.min_bandwidth, sd * factor));
    }
    return h;
  }
  static T logsumexp(const std::vector<T>& v) {
    const T mx = *std::max_element(v.begin(), v.end());
    T s = 0;
    for (T x : v) s += std::exp(x - mx);
    return mx + std::log(s);
  }

  // Which data the fit came from (buffer identity: OTDF passes its target buffer to every chunk).
  struct FittedData {
    const T* states = nullptr;
    const T* actions = nullptr;
    otdf::Index rows = 0;
    bool operator==(const FittedData&) const = default;
  };

  otdf::Index S_, A_;
  Config cfg_;
  otdf::RowMatrix<T> ref_s_, ref_a_;
  otdf::Vector<T> hs_, ha_, value_;
  FittedData fitted_;
  double last_loss_ = 0;
};

static_assert(otdf::behavior::BehaviorModel<KernelBehavior<float>>);
static_assert(otdf::behavior::BehaviorModel<KernelBehavior<double>>);

}  // namespace example
