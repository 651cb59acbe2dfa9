#pragma once
// Adam with torch.optim.Adam semantics (single-tensor path of PyTorch 1.13) and the
// closed-form cosine-annealing learning-rate schedule.
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/parameter.hpp"

namespace otdf::nn {

struct AdamConfig {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;  // L2 style: g <- g + wd * p (torch Adam, not AdamW)
};

template <class T = float>
class Adam {
 public:
  Adam() = default;
  Adam(ParameterList<T> params, AdamConfig cfg = {}) : params_(std::move(params)), cfg_(cfg) {
    detail::require(cfg_.lr >= 0 && cfg_.eps >= 0 && cfg_.beta1 >= 0 && cfg_.beta1 < 1 && cfg_.beta2 >= 0 &&
                        cfg_.beta2 < 1 && cfg_.weight_decay >= 0,
                    "Adam: invalid hyper-parameters");
    for (const auto& p : params_) {
      m_.push_back(Eigen::Array<T, Eigen::Dynamic, 1>::Zero(p.size()));
      v_.push_back(Eigen::Array<T, Eigen::Dynamic, 1>::Zero(p.size()));
    }
  }

  // One update from the current gradients:
  //   g += wd*p; m = b1*m + (1-b1)*g; v = b2*v + (1-b2)*g^2;
  //   p -= lr/(1-b1^t) * m / (sqrt(v)/sqrt(1-b2^t) + eps)
  // (eps is added after dividing sqrt(v) by the bias correction, exactly as PyTorch).
  void step() {
    ++t_;
    const double bc1 = 1.0 - std::pow(cfg_.beta1, static_cast<double>(t_));
    const double bc2 = 1.0 - std::pow(cfg_.beta2, static_cast<double>(t_));
    const T step_size = static_cast<T>(cfg_.lr / bc1);
    const T bc2_sqrt = static_cast<T>(std::sqrt(bc2));
    const T b1 = static_cast<T>(cfg_.beta1), b2 = static_cast<T>(cfg_.beta2);
    // 1 - beta in double, then rounded (PyTorch's alpha/value scalars): in float, 1 - 0.999f
    // is 0.0009999871, 1.3e-5 off 0.001.
    const T omb1 = static_cast<T>(1.0 - cfg_.beta1), omb2 = static_cast<T>(1.0 - cfg_.beta2);
    const T eps = static_cast<T>(cfg_.eps), wd = static_cast<T>(cfg_.weight_decay);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      auto p = params_[i].values();
      auto g = params_[i].grads();
      auto& m = m_[i];
      auto& v = v_[i];
      if (wd != T(0)) {
        m = b1 * m + omb1 * (g + wd * p);
        v = b2 * v + omb2 * (g + wd * p).square();
      } else {
        m = b1 * m + omb1 * g;
        v = b2 * v + omb2 * g.square();
      }
      p -= step_size * m / (v.sqrt() / bc2_sqrt + eps);
    }
  }

  void zero_grad() { nn::zero_grad(params_); }

  [[nodiscard]] double lr() const { return cfg_.lr; }
  void set_lr(double lr) { cfg_.lr = lr; }
  [[nodiscard]] long long steps() const { return t_; }
  [[nodiscard]] const AdamConfig& config() const { return cfg_; }
  [[nodiscard]] const ParameterList<T>& parameters() const { return params_; }
  // m and v per parameter, in the order of parameters() (torch's exp_avg, exp_avg_sq).
  [[nodiscard]] const std::vector<Eigen::Array<T, Eigen::Dynamic, 1>>& first_moments() const { return m_; }
  [[nodiscard]] const std::vector<Eigen::Array<T, Eigen::Dynamic, 1>>& second_moments() const { return v_; }

  // Moments, step count and learning rate (the parameters themselves are saved by their network).
  void save(Checkpoint& ck, const std::string& prefix) const {
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const Shape shape{params_[i].rows, params_[i].cols};
      ck.put(prefix + ".m." + params_[i].name, m_[i].data(), shape);
      ck.put(prefix + ".v." + params_[i].name, v_[i].data(), shape);
    }
    ck.put_scalar(prefix + ".step", static_cast<std::int64_t>(t_));
    ck.put_scalar(prefix + ".lr", cfg_.lr);
  }
  void load(const Checkpoint& ck, const std::string& prefix) {
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const Shape shape{params_[i].rows, params_[i].cols};
      ck.get(prefix + ".m." + params_[i].name, m_[i].data(), shape);
      ck.get(prefix + ".v." + params_[i].name, v_[i].data(), shape);
    }
    t_ = ck.get_scalar<std::int64_t>(prefix + ".step");
    cfg_.lr = ck.get_scalar<double>(prefix + ".lr");
  }

 private:
  ParameterList<T> params_;
  AdamConfig cfg_;
  std::vector<Eigen::Array<T, Eigen::Dynamic, 1>> m_, v_;
  long long t_ = 0;
};

// lr_t = eta_min + (base_lr - eta_min) * (1 + cos(pi * t / T_max)) / 2, t = scheduler steps
// taken so far. PyTorch's CosineAnnealingLR applies a recursive form of this closed formula.
class CosineAnnealingLR {
 public:
  CosineAnnealingLR(double base_lr, long long t_max, double eta_min = 0.0)
      : base_(base_lr), eta_min_(eta_min), t_max_(t_max) {
    detail::require(t_max > 0, "CosineAnnealingLR: T_max must be positive");
  }
  [[nodiscard]] double lr_at(long long t) const {
    return eta_min_ + (base_ - eta_min_) * 0.5 *
                          (1.0 + std::cos(std::numbers::pi * static_cast<double>(t) / static_cast<double>(t_max_)));
  }
  [[nodiscard]] double lr() const { return lr_at(t_); }
  // Advance one step and set the optimizer's learning rate.
  template <class Opt>
  void step(Opt& opt) {
    ++t_;
    opt.set_lr(lr());
  }
  [[nodiscard]] long long steps() const { return t_; }
  void set_steps(long long t) { t_ = t; }
  void save(Checkpoint& ck, const std::string& prefix) const {
    ck.put_scalar(prefix + ".step", static_cast<std::int64_t>(t_));
  }
  void load(const Checkpoint& ck, const std::string& prefix) { t_ = ck.get_scalar<std::int64_t>(prefix + ".step"); }

 private:
  double base_, eta_min_;
  long long t_max_;
  long long t_ = 0;
};

}  // namespace otdf::nn
