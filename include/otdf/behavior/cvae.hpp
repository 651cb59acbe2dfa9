#pragma once
// The official OTDF behavior model (VAE_Policy in algo/OTDF.py): a conditional VAE
//   encoder concat(s, a) -> 750 -> 750 (ReLU) -> [mean | log_std] (log_std clamped to [-4, 15]),
//   latent L = 2 * action_dim,
//   decoder concat(s, z) -> 750 -> 750 (ReLU) -> A, tanh, * max_action,
// pre-trained on the target data with loss MSE(recon, a) + 0.5 * KL (both means), and the
// dataset log-likelihood used as the policy constraint (dataset_prob):
//   z_k = mu + sigma * eps_k (k < M = 10), l_k = sum_d log N(a_d; dec(s, z_k)_d, beta / 4),
//   log_prob = logsumexp_k l_k    (beta = 0.4).
// The official code also computes log q(z|s,a) and log p(z) but never uses them, and it has no
// -log M: so it is not an ELBO/IWAE estimate. ImportanceWeightedEstimator gives the proper
// log (1/M) sum_k p(a|s,z_k) p(z_k) / q(z_k|s,a) instead.
//
// log_prob also returns the exact gradient d log_prob / d a, through the decoder likelihood
// and through the encoder's reparameterized samples. It evaluates the M samples of a state as
// consecutive rows and processes tiles of states in parallel, each thread running the whole
// frozen decoder (forward + input gradient) on its tile with single-threaded GEMMs.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <numbers>
#include <vector>

#include <omp.h>

#include "otdf/behavior/concepts.hpp"
#include "otdf/behavior/fit.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/nn/optim.hpp"

namespace otdf::behavior {

// How the per-sample terms are combined: term_k = l_k + prior_weight * log p(z_k)
// + posterior_weight * log q(z_k | s, a); log_prob = logsumexp_k term_k + log_offset(M).
template <class E>
concept LikelihoodEstimator = requires(int m) {
  { E::prior_weight } -> std::convertible_to<double>;
  { E::posterior_weight } -> std::convertible_to<double>;
  { E::log_offset(m) } -> std::convertible_to<double>;
};

// dataset_prob exactly as the official code.
struct OfficialEstimator {
  static constexpr double prior_weight = 0.0;
  static constexpr double posterior_weight = 0.0;
  static double log_offset(int) { return 0.0; }
};

// Importance-weighted (IWAE) estimate of log p(a | s) with q(z | s, a) as proposal.
struct ImportanceWeightedEstimator {
  static constexpr double prior_weight = 1.0;
  static constexpr double posterior_weight = -1.0;
  static double log_offset(int m) { return -std::log(static_cast<double>(m)); }
};

struct CvaeConfig {
  Eigen::Index hidden = 750;
  Eigen::Index latent = 0;         // 0 means 2 * action_dim
  int samples = 10;                // M of dataset_prob
  double beta = 0.4;               // decoder variance beta / 4
  Eigen::Index tile_states = 48;   // states per parallel decoder tile in log_prob (fewer tiles = fewer weight packings)
  int threads = 0;                 // every product and tile team; 0: the caller's OpenMP threads
};

template <class T = float, LikelihoodEstimator E = OfficialEstimator>
class CVAE {
 public:
  using Scalar = T;
  using Estimator = E;
  static constexpr T log_std_min = T(-4);
  static constexpr T log_std_max = T(15);

  using Config = CvaeConfig;

  CVAE(Eigen::Index state_dim, Eigen::Index action_dim, T max_action, const Config& cfg, Rng& rng)
      : S_(state_dim), A_(action_dim), L_(cfg.latent > 0 ? cfg.latent : 2 * action_dim), max_action_(max_action),
        cfg_(cfg),
        encoder_({S_ + A_, cfg.hidden, cfg.hidden, 2 * L_}, rng),
        decoder_({S_ + L_, cfg.hidden, cfg.hidden, A_}, rng, nn::Activation::Tanh),
        opt_(nn::concat(nn::prefixed(encoder_.parameters(), "encoder"), nn::prefixed(decoder_.parameters(), "decoder")),
             nn::AdamConfig{1e-3}) {
    otdf::detail::require(state_dim > 0 && action_dim > 0 && cfg.hidden > 0 && cfg.samples > 0 && cfg.beta > 0 &&
                              cfg.tile_states > 0 && max_action > 0,
                          "CVAE: invalid sizes or config");
  }
  CVAE(const CVAE&) = delete;  // the optimizer holds views of the weights
  CVAE& operator=(const CVAE&) = delete;

  [[nodiscard]] Eigen::Index state_dim() const { return S_; }
  [[nodiscard]] Eigen::Index action_dim() const { return A_; }
  [[nodiscard]] Eigen::Index latent_dim() const { return L_; }
  [[nodiscard]] T max_action() const { return max_action_; }
  [[nodiscard]] const CvaeConfig& config() const { return cfg_; }
  nn::MLP<T>& encoder() { return encoder_; }
  nn::MLP<T>& decoder() { return decoder_; }
  nn::Adam<T>& optimizer() { return opt_; }
  nn::ParameterList<T> parameters() { return opt_.parameters(); }

  // ---- pre-training -------------------------------------------------------------------
  // Training loss MSE(recon, a) + 0.5 KL with the given encoder noise eps (B x L);
  // accumulates its gradient into the weights and returns its value.
  T loss_with_noise(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, const ConstMatrixRef<T>& eps) {
    const ThreadScope threads(cfg_.threads);  // the products' team (0: the caller's)
    const Eigen::Index B = check_batch(states, actions);
    otdf::detail::require(eps.rows() == B && eps.cols() == L_, "CVAE: noise must be B x latent_dim");
    RowMatrix<T>& ein = encoder_.input_buffer(B);
    ein.leftCols(S_) = states;
    ein.rightCols(A_) = actions;
    posterior(encoder_.forward_input());
    otdf::ensure_shape(z_, B, L_);
    z_ = (mu_.array() + std_.array() * eps.array()).matrix();
    RowMatrix<T>& din = decoder_.input_buffer(B);
    din.leftCols(S_) = states;
    din.rightCols(L_) = z_;
    const RowMatrix<T>& out = decoder_.forward_input();

    const T nBA = static_cast<T>(B * A_), nBL = static_cast<T>(B * L_);
    otdf::ensure_shape(dout_, B, A_);
    dout_ = max_action_ * out - actions;  // recon - a
    const T mse = dout_.squaredNorm() / nBA;
    const T kl = T(-0.5) * (T(1) + T(2) * log_std_.array() - mu_.array().square() - std_.array().square()).sum() / nBL;
    dout_ *= T(2) * max_action_ / nBA;
    const RowMatrix<T>& dx = *decoder_.backward(dout_, true);
    const auto dz = dx.rightCols(L_).array();
    otdf::ensure_shape(dhead_, B, 2 * L_);
    // d(0.5 KL)/d mu = 0.5 mu / (B L); d(0.5 KL)/d log_std = 0.5 (sigma^2 - 1) / (B L).
    dhead_.leftCols(L_) = (dz + T(0.5) * mu_.array() / nBL).matrix();
    dhead_.rightCols(L_) =
        ((dz * eps.array() * std_.array() + T(0.5) * (std_.array().square() - T(1)) / nBL) * mask_.array()).matrix();
    encoder_.backward(dhead_);
    return mse + T(0.5) * kl;
  }

  // One Adam step on a batch (noise drawn from rng); returns the loss before the step.
  T train_step(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng& rng) {
    otdf::ensure_shape(eps_train_, states.rows(), L_);
    fill_normal(eps_train_, rng);
    opt_.zero_grad();
    const T loss = loss_with_noise(states, actions, eps_train_);
    opt_.step();
    return loss;
  }

  FitResult fit(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng& rng, FitConfig cfg = {}) {
    check_batch(states, actions);
    opt_.set_lr(cfg.lr);
    return detail::fit_loop<T>(states, actions, rng, cfg, batch_s_, batch_a_, "CVAE",
                               [&](const RowMatrix<T>& s, const RowMatrix<T>& a) { return train_step(s, a, rng); });
  }

  // The last pre-training batch and its encoder noise (for traces of the training run).
  [[nodiscard]] const RowMatrix<T>& last_fit_states() const { return batch_s_; }
  [[nodiscard]] const RowMatrix<T>& last_fit_actions() const { return batch_a_; }
  [[nodiscard]] const RowMatrix<T>& last_fit_noise() const { return eps_train_; }

  // ---- dataset log-likelihood ---------------------------------------------------------
  // Per-row log-likelihood (B); d_actions (if not null) receives d log_prob_i / d a_i.
  // Draws B * M * L standard normals from rng (row (i, k) = i * M + k).
  const Vector<T>& log_prob(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, Rng& rng,
                            RowMatrix<T>* d_actions = nullptr) {
    otdf::ensure_shape(eps_lp_, states.rows() * cfg_.samples, L_);
    fill_normal(eps_lp_, rng);
    return log_prob_with_noise(states, actions, eps_lp_, d_actions);
  }

  // The latent noise of the last log_prob call: row i * M + k = state i, sample k.
  [[nodiscard]] const RowMatrix<T>& last_log_prob_noise() const { return eps_lp_; }

  const Vector<T>& log_prob_with_noise(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions,
                                       const ConstMatrixRef<T>& eps, RowMatrix<T>* d_actions = nullptr) {
    const Eigen::Index B = check_batch(states, actions);
    const int M = cfg_.samples;
    otdf::detail::require(eps.rows() == B * M && eps.cols() == L_, "CVAE::log_prob: noise must be (B*M) x latent_dim");

    const bool grad = d_actions != nullptr;
    const int nt = resolve_threads(cfg_.threads);
    const ThreadScope threads(nt);  // the encoder's products too, not only the decoder tiles
    // The decoder's weights packed once per call for all tiles (each tile's products packed
    // their own copy before: 12 packings of each 750 x 750 weight per call with 6 tiles).
    decoder_.pack_weights(dec_packed_, grad, nt);

    otdf::ensure_shape(enc_ws_.input, B, S_ + A_);
    enc_ws_.input.leftCols(S_) = states;
    enc_ws_.input.rightCols(A_) = actions;
    posterior(encoder_.forward(enc_ws_));

    otdf::ensure_shape(value_, B, 1);
    if (grad) {
      otdf::ensure_shape(dhead_lp_, B, 2 * L_);
      otdf::ensure_shape(da_direct_, B, A_);
    }
    const Eigen::Index n_tiles = tile_count(B, nt);
    if (static_cast<Eigen::Index>(tiles_.size()) != n_tiles) tiles_.resize(static_cast<std::size_t>(n_tiles));
    // Each tile has its own workspace and runs sequential products, so its result does not
    // depend on which thread takes it: dynamic scheduling stays bit-reproducible and lets a
    // thread that is not descheduled take over the remaining tiles.
#pragma omp parallel for num_threads(nt) schedule(dynamic, 1)
    for (Eigen::Index t = 0; t < n_tiles; ++t)
      decode_tile(states, actions, eps, t * B / n_tiles, (t + 1) * B / n_tiles, grad, tiles_[static_cast<std::size_t>(t)]);

    if (grad) {
      const RowMatrix<T>& dx = encoder_.input_gradient(dhead_lp_, enc_ws_);
      otdf::ensure_shape(*d_actions, B, A_);
      d_actions->noalias() = dx.rightCols(A_) + da_direct_;
    }
    return value_;
  }

  // ---- checkpoints --------------------------------------------------------------------
  void save(nn::Checkpoint& ck, const std::string& prefix) {
    nn::save_parameters(ck, prefix, parameters());
    opt_.save(ck, prefix + ".adam");
  }
  void load(const nn::Checkpoint& ck, const std::string& prefix) {
    nn::load_parameters(ck, prefix, parameters());
    opt_.load(ck, prefix + ".adam");
  }

 private:
  struct Tile {
    nn::MlpWorkspace<T> ws;
    RowMatrix<T> dout;    // d log_prob / d(decoder output), one row per (state, sample)
    RowMatrix<T> weight;  // softmax weights of the samples, one row per state
    Vector<T> term;
    otdf::RowVector<T> diff, dz;  // per-sample scratch rows
  };

  Eigen::Index check_batch(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions) const {
    otdf::detail::require(states.cols() == S_ && actions.cols() == A_ && states.rows() == actions.rows() &&
                              states.rows() > 0,
                          "CVAE: expected B x " + std::to_string(S_) + " states and B x " + std::to_string(A_) +
                              " actions");
    return states.rows();
  }

  static void fill_normal(RowMatrix<T>& m, Rng& rng) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.normal());
  }

  // Encoder head -> mu, clamped log_std, std and the clamp's gradient mask.
  void posterior(const RowMatrix<T>& head) {
    const Eigen::Index B = head.rows();
    otdf::ensure_shape(mu_, B, L_);
    otdf::ensure_shape(log_std_, B, L_);
    otdf::ensure_shape(std_, B, L_);
    otdf::ensure_shape(mask_, B, L_);
    mu_ = head.leftCols(L_);
    const auto raw = head.rightCols(L_).array();
    log_std_ = raw.cwiseMax(log_std_min).cwiseMin(log_std_max).matrix();
    std_ = log_std_.array().exp().matrix();
    mask_ = ((raw >= log_std_min) && (raw <= log_std_max)).template cast<T>().matrix();
  }

  // Tiles: a multiple of the thread count, about tile_states states each, balanced.
  [[nodiscard]] Eigen::Index tile_count(Eigen::Index B, int nt) const {
    const Eigen::Index per_round = nt * cfg_.tile_states;
    return std::min<Eigen::Index>(B, nt * ((B + per_round - 1) / per_round));
  }

  // States [i0, i1): decoder on their M samples each, estimator terms, and (if grad) the
  // gradients w.r.t. the encoder heads (rows of dhead_lp_) and the direct action term.
  void decode_tile(const ConstMatrixRef<T>& states, const ConstMatrixRef<T>& actions, const ConstMatrixRef<T>& eps,
                   Eigen::Index i0, Eigen::Index i1, bool grad, Tile& tile) {
    const int M = cfg_.samples;
    const Eigen::Index rows = (i1 - i0) * M;
    RowMatrix<T>& in = tile.ws.input;
    otdf::ensure_shape(in, rows, S_ + L_);
    for (Eigen::Index i = i0; i < i1; ++i)
      for (int k = 0; k < M; ++k) {
        const Eigen::Index r = (i - i0) * M + k;
        in.row(r).head(S_) = states.row(i);
        in.row(r).tail(L_) = mu_.row(i).array() + std_.row(i).array() * eps.row(i * M + k).array();
      }
    const RowMatrix<T>& out = decoder_.forward(tile.ws, &dec_packed_);

    const T var = static_cast<T>(cfg_.beta / 4.0);
    const T inv_var = T(1) / var;
    const T log_norm = static_cast<T>(-0.5 * std::log(2.0 * std::numbers::pi * cfg_.beta / 4.0));
    const T half_log_2pi = static_cast<T>(0.5 * std::log(2.0 * std::numbers::pi));
    const T wp = static_cast<T>(E::prior_weight), wq = static_cast<T>(E::posterior_weight);
    const T offset = static_cast<T>(E::log_offset(M));
    if (grad) {
      otdf::ensure_shape(tile.dout, rows, A_);
      otdf::ensure_shape(tile.weight, i1 - i0, M);
      otdf::ensure_shape(tile.diff, 1, A_);
      otdf::ensure_shape(tile.dz, 1, L_);
    }
    otdf::ensure_shape(tile.term, M, 1);
    for (Eigen::Index i = i0; i < i1; ++i) {
      const Eigen::Index r0 = (i - i0) * M;
      for (int k = 0; k < M; ++k) {
        const auto diff = actions.row(i).array() - max_action_ * out.row(r0 + k).array();
        T term = static_cast<T>(A_) * log_norm - T(0.5) * inv_var * diff.square().sum();
        if (wp != T(0)) term += wp * (-T(0.5) * in.row(r0 + k).tail(L_).squaredNorm() - static_cast<T>(L_) * half_log_2pi);
        if (wq != T(0))
          term += wq * (-T(0.5) * eps.row(i * M + k).squaredNorm() - log_std_.row(i).sum() -
                        static_cast<T>(L_) * half_log_2pi);
        tile.term[k] = term;
      }
      const T mx = tile.term.maxCoeff();
      const T lse = mx + std::log((tile.term.array() - mx).exp().sum());
      value_[i] = lse + offset;
      if (!grad) continue;
      da_direct_.row(i).setZero();
      for (int k = 0; k < M; ++k) {
        const T g = std::exp(tile.term[k] - lse);  // d log_prob / d term_k (softmax weight)
        tile.diff = actions.row(i) - max_action_ * out.row(r0 + k);
        tile.dout.row(r0 + k) = (g * inv_var * max_action_) * tile.diff;  // d/d(decoder output)
        da_direct_.row(i) -= (g * inv_var) * tile.diff;
        tile.weight(i - i0, k) = g;
      }
    }
    if (!grad) return;
    const RowMatrix<T>& dx = decoder_.input_gradient(tile.dout, tile.ws, &dec_packed_);
    for (Eigen::Index i = i0; i < i1; ++i) {
      const Eigen::Index r0 = (i - i0) * M;
      auto dmu = dhead_lp_.row(i).head(L_);
      auto dls = dhead_lp_.row(i).tail(L_);
      dmu.setZero();
      dls.setZero();
      for (int k = 0; k < M; ++k) {
        tile.dz = dx.row(r0 + k).tail(L_);
        if (wp != T(0)) tile.dz -= (wp * tile.weight(i - i0, k)) * in.row(r0 + k).tail(L_);  // d log p(z)/dz = -z
        dmu += tile.dz;
        dls += tile.dz.cwiseProduct(eps.row(i * M + k));
      }
      // through z = mu + sigma * eps, and log q's total derivative -1 w.r.t. log_std
      dls = ((dls.array() * std_.row(i).array() - wq) * mask_.row(i).array()).matrix();
    }
  }

  Eigen::Index S_, A_, L_;
  T max_action_;
  CvaeConfig cfg_;
  nn::MLP<T> encoder_, decoder_;
  nn::Adam<T> opt_;
  // training workspaces
  RowMatrix<T> mu_, log_std_, std_, mask_, z_, dout_, dhead_, eps_train_, batch_s_, batch_a_;
  // log_prob workspaces (written by disjoint rows from the tile threads)
  nn::MlpWorkspace<T> enc_ws_;
  nn::MlpPackedWeights<T> dec_packed_;
  std::vector<Tile> tiles_;
  Vector<T> value_;
  RowMatrix<T> dhead_lp_, da_direct_, eps_lp_;
};

}  // namespace otdf::behavior
