#pragma once
// Fully connected layer y = x W^T + b with PyTorch's nn.Linear layout (W is out x in) and
// PyTorch's default initialization, so runs are comparable with the official code.
#include <cmath>

#include "otdf/core/error.hpp"
#include "otdf/core/gemm.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/parameter.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::nn {

// The layers' products go through core's GEMM (core/gemm.hpp); its vocabulary is nn's too.
using linalg::gemm;
using linalg::gemm_threads;
using linalg::GemmContext;
using linalg::GemmOperand;
using linalg::operand;
using linalg::PackedOperand;

template <class T = float>
class Linear {
 public:
  Linear() = default;

  // kaiming_uniform(a = sqrt(5)) on the weight equals U(-1/sqrt(in), 1/sqrt(in)); the bias
  // uses the same bound. Drawn weight first (row-major), then bias, as PyTorch does.
  Linear(Eigen::Index in, Eigen::Index out, Rng& rng)
      : weight_(out, in), bias_(out), weight_grad_(RowMatrix<T>::Zero(out, in)), bias_grad_(RowVector<T>::Zero(out)) {
    detail::require(in > 0 && out > 0, "Linear: sizes must be positive");
    const double bound = 1.0 / std::sqrt(static_cast<double>(in));
    for (Eigen::Index i = 0; i < weight_.size(); ++i) weight_.data()[i] = static_cast<T>(rng.uniform(-bound, bound));
    for (Eigen::Index i = 0; i < bias_.size(); ++i) bias_[i] = static_cast<T>(rng.uniform(-bound, bound));
  }

  [[nodiscard]] Eigen::Index in_features() const { return weight_.cols(); }
  [[nodiscard]] Eigen::Index out_features() const { return weight_.rows(); }

  RowMatrix<T>& weight() { return weight_; }
  [[nodiscard]] const RowMatrix<T>& weight() const { return weight_; }
  RowVector<T>& bias() { return bias_; }
  [[nodiscard]] const RowVector<T>& bias() const { return bias_; }
  RowMatrix<T>& weight_grad() { return weight_grad_; }
  [[nodiscard]] const RowMatrix<T>& weight_grad() const { return weight_grad_; }
  RowVector<T>& bias_grad() { return bias_grad_; }
  [[nodiscard]] const RowVector<T>& bias_grad() const { return bias_grad_; }

  // The B operands of the forward (W^T) and input-gradient (W) products, e.g. to pack once
  // (PackedOperand) for the overloads below that take them packed.
  [[nodiscard]] GemmOperand<T> forward_operand() const { return operand<T>(weight_).transposed(); }
  [[nodiscard]] GemmOperand<T> input_grad_operand() const { return operand<T>(weight_); }

  // y <- x W^T (the bias is added by the caller, fused with the activation).
  template <class Y>
  void matmul(const ConstMatrixRef<T>& x, Y& y, GemmContext<T>& ctx) const {
    gemm(ctx, operand<T>(x), forward_operand(), y, false);
  }
  // y <- x W^T + b: the bias initialises y and the product accumulates onto it (one pass
  // over y fewer than zero-fill + product + bias add). wt: forward_operand() or its packing.
  template <class Y, class WT = GemmOperand<T>>
  void affine(const ConstMatrixRef<T>& x, Y& y, GemmContext<T>& ctx, const WT* wt = nullptr) const {
    y.rowwise() = bias_;
    if (wt) gemm(ctx, operand<T>(x), *wt, y, true);
    else gemm(ctx, operand<T>(x), forward_operand(), y, true);
  }
  // y <- x W^T + b (convenience; allocates its packing buffers).
  void forward(const ConstMatrixRef<T>& x, RowMatrix<T>& y) const {
    GemmContext<T> ctx;
    ensure_shape(y, x.rows(), out_features());
    matmul(x, y, ctx);
    y.rowwise() += bias_;
  }
  // Accumulate dL/dW += dy^T x and dL/db += sum_rows dy (dy = dL/d(pre-activation)).
  void accumulate_grad(const ConstMatrixRef<T>& dy, const ConstMatrixRef<T>& x, GemmContext<T>& ctx) {
    gemm(ctx, operand<T>(dy).transposed(), operand<T>(x), weight_grad_, true);
    for (Eigen::Index r = 0; r < dy.rows(); ++r) bias_grad_ += dy.row(r);  // contiguous rows
  }
  // dx <- dy W. w: input_grad_operand() or its packing.
  template <class DX, class W = GemmOperand<T>>
  void input_grad(const ConstMatrixRef<T>& dy, DX& dx, GemmContext<T>& ctx, const W* w = nullptr) const {
    if (w) gemm(ctx, operand<T>(dy), *w, dx, false);
    else gemm(ctx, operand<T>(dy), input_grad_operand(), dx, false);
  }

  ParameterList<T> parameters() {
    return {{"weight", weight_.data(), weight_grad_.data(), weight_.rows(), weight_.cols()},
            {"bias", bias_.data(), bias_grad_.data(), 1, bias_.cols()}};
  }

 private:
  RowMatrix<T> weight_;
  RowVector<T> bias_;
  RowMatrix<T> weight_grad_;
  RowVector<T> bias_grad_;
};

}  // namespace otdf::nn
