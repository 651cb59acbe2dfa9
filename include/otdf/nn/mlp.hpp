#pragma once
// Multi-layer perceptron built from a list of widths {in, h1, ..., out}: Linear layers with
// a hidden activation (ReLU) and a configurable output activation. Forward caches the
// post-activation outputs in a workspace; backward turns dL/d(output) into weight gradients
// (unless frozen) and, when asked, dL/d(input).
//
// Two ways to call it:
//  * forward(x) / backward(dy): the network's own workspace, for training steps;
//  * forward(ws) / input_gradient(dy, ws) const: a caller-owned workspace and no weight
//    gradients, so several threads can evaluate one frozen network on different row tiles.
// Workspaces are resized only when the batch shape changes, so a training loop with a fixed
// batch size allocates nothing after its first step.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/nn/activations.hpp"
#include "otdf/nn/linear.hpp"
#include "otdf/nn/parameter.hpp"
#include "otdf/core/eigen.hpp"

namespace otdf::nn {

template <class T = float>
struct MlpWorkspace {
  RowMatrix<T> input;                // network input (callers may fill it in place)
  std::vector<RowMatrix<T>> out;     // post-activation output of each layer
  std::vector<RowMatrix<T>> grad;    // dL/d(pre-activation) of each layer
  RowMatrix<T> input_grad;           // dL/d(input)
  GemmContext<T> gemm;            // per-thread packing buffers of the products
};

// A network's weights packed for its products (PackedOperand per layer and direction): one
// packing shared by every tile and thread of a frozen evaluation. Valid until the weights change.
template <class T = float>
struct MlpPackedWeights {
  std::vector<PackedOperand<T>> forward;     // W^T of each layer
  std::vector<PackedOperand<T>> input_grad;  // W of each layer (empty unless packed for gradients)
  std::vector<std::pair<PackedOperand<T>*, Eigen::Index>> blocks;  // scratch of pack_weights
};

template <class T = float>
class MLP {
 public:
  using Scalar = T;
  using Workspace = MlpWorkspace<T>;

  MLP() = default;
  MLP(const std::vector<Eigen::Index>& widths, Rng& rng, Activation output = Activation::Identity,
      Activation hidden = Activation::ReLU)
      : output_(output), hidden_(hidden) {
    detail::require(widths.size() >= 2, "MLP: need at least input and output widths");
    for (std::size_t i = 0; i + 1 < widths.size(); ++i) layers_.emplace_back(widths[i], widths[i + 1], rng);
  }

  [[nodiscard]] Eigen::Index in_features() const { return layers_.front().in_features(); }
  [[nodiscard]] Eigen::Index out_features() const { return layers_.back().out_features(); }
  [[nodiscard]] std::size_t num_layers() const { return layers_.size(); }
  Linear<T>& layer(std::size_t i) { return layers_[i]; }
  [[nodiscard]] const Linear<T>& layer(std::size_t i) const { return layers_[i]; }
  [[nodiscard]] Activation activation(std::size_t i) const { return i + 1 == layers_.size() ? output_ : hidden_; }

  // Frozen networks compute no weight gradients (backward still gives input gradients).
  void set_frozen(bool f) { frozen_ = f; }
  [[nodiscard]] bool frozen() const { return frozen_; }

  // ---- own workspace (training) -----------------------------------------------------
  // The input buffer of the own workspace, shaped rows x in_features, to fill in place
  // (e.g. a concatenation) before forward_input().
  RowMatrix<T>& input_buffer(Eigen::Index rows) {
    ensure_shape(ws_.input, rows, in_features());
    return ws_.input;
  }
  const RowMatrix<T>& forward_input() { return forward(ws_); }
  const RowMatrix<T>& forward(const ConstMatrixRef<T>& x) {
    check_input(x.cols());
    input_buffer(x.rows()) = x;
    return forward(ws_);
  }
  [[nodiscard]] const RowMatrix<T>& output() const { return ws_.out.back(); }
  [[nodiscard]] const Workspace& workspace() const { return ws_; }

  // Backward of the last forward(x). Accumulates weight gradients unless frozen; returns
  // dL/d(input) if asked (valid until the next call), else nullptr.
  const RowMatrix<T>* backward(const ConstMatrixRef<T>& dout, bool want_input_grad = false) {
    backward_impl(dout, ws_, want_input_grad, frozen_ ? nullptr : &layers_);
    return want_input_grad ? &ws_.input_grad : nullptr;
  }

  // ---- caller-owned workspace (frozen evaluation, reentrant) ------------------------
  // packed (optional): this network's weights from pack_weights, the same results.
  const RowMatrix<T>& forward(Workspace& ws, const MlpPackedWeights<T>* packed = nullptr) const {
    check_input(ws.input.cols());
    check_packed(packed, false);
    prepare(ws, ws.input.rows());
    const RowMatrix<T>* x = &ws.input;
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      layers_[l].affine(*x, ws.out[l], ws.gemm, packed ? &packed->forward[l] : nullptr);
      apply_activation(activation(l), ws.out[l]);
      x = &ws.out[l];
    }
    return ws.out.back();
  }
  const RowMatrix<T>& input_gradient(const ConstMatrixRef<T>& dout, Workspace& ws,
                                     const MlpPackedWeights<T>* packed = nullptr) const {
    check_packed(packed, true);
    backward_impl(dout, ws, true, nullptr, packed);
    return ws.input_grad;
  }
  // Packs the weights for forward (and input_gradient if asked) on up to `threads` threads
  // (default: all OpenMP threads outside a parallel region); storage is reused.
  void pack_weights(MlpPackedWeights<T>& p, bool for_input_gradient, int threads = gemm_threads()) const {
    p.forward.resize(layers_.size());
    p.input_grad.resize(for_input_gradient ? layers_.size() : 0);
    p.blocks.clear();
    const auto add = [&](PackedOperand<T>& op, const GemmOperand<T>& b) {
      op.prepare(b);
      for (Eigen::Index i = 0; i < op.blocks(); ++i) p.blocks.emplace_back(&op, i);
    };
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      add(p.forward[l], layers_[l].forward_operand());
      if (for_input_gradient) add(p.input_grad[l], layers_[l].input_grad_operand());
    }
    // The blocks are independent: shared out over the threads.
    const auto n = static_cast<std::ptrdiff_t>(p.blocks.size());
#pragma omp parallel for num_threads(std::max(1, threads)) schedule(dynamic, 1) if (n > 1)
    for (std::ptrdiff_t i = 0; i < n; ++i) {
      const auto& [op, block] = p.blocks[static_cast<std::size_t>(i)];
      op->pack_block(block);
    }
  }

  // ---- parameters ---------------------------------------------------------------------
  ParameterList<T> parameters() {
    ParameterList<T> out;
    for (std::size_t l = 0; l < layers_.size(); ++l)
      for (auto& p : layers_[l].parameters()) {
        p.name = "layer" + std::to_string(l) + "." + p.name;
        out.push_back(p);
      }
    return out;
  }
  void zero_grad() {
    for (auto& l : layers_) {
      l.weight_grad().setZero();
      l.bias_grad().setZero();
    }
  }
  void soft_update_from(MLP& source, T tau) { soft_update(parameters(), source.parameters(), tau); }
  void save(Checkpoint& ck, const std::string& prefix) { save_parameters(ck, prefix, parameters()); }
  void load(const Checkpoint& ck, const std::string& prefix) { load_parameters(ck, prefix, parameters()); }

 private:
  void check_input(Eigen::Index cols) const {
    if (cols != in_features())
      throw InvalidArgument("MLP: input has " + std::to_string(cols) + " columns, expected " +
                            std::to_string(in_features()));
  }
  void prepare(Workspace& ws, Eigen::Index rows) const {
    ws.out.resize(layers_.size());
    ws.grad.resize(layers_.size());
    for (std::size_t l = 0; l < layers_.size(); ++l) ensure_shape(ws.out[l], rows, layers_[l].out_features());
  }

  void check_packed(const MlpPackedWeights<T>* p, bool for_input_gradient) const {
    if (!p) return;
    const auto& ops = for_input_gradient ? p->input_grad : p->forward;
    bool ok = ops.size() == layers_.size();
    for (std::size_t l = 0; ok && l < layers_.size(); ++l)
      ok = ops[l].view().data == layers_[l].weight().data();
    if (!ok)
      throw InvalidArgument(std::string("MLP: packed weights are not this network's") +
                            (for_input_gradient ? " (pack_weights(p, true) for input_gradient)" : ""));
  }
  // Weight gradients go to `sink` (this network's own layers) unless it is null.
  void backward_impl(const ConstMatrixRef<T>& dout, Workspace& ws, bool want_input_grad,
                     std::vector<Linear<T>>* sink, const MlpPackedWeights<T>* packed = nullptr) const {
    const std::size_t L = layers_.size();
    const Eigen::Index rows = ws.out.back().rows();
    if (dout.rows() != rows || dout.cols() != out_features())
      throw InvalidArgument("MLP::backward: gradient shape does not match the last forward");
    for (std::size_t l = 0; l < L; ++l) ensure_shape(ws.grad[l], rows, layers_[l].out_features());
    ws.grad[L - 1] = dout;
    for (std::size_t l = L; l-- > 0;) {
      activation_backward(activation(l), ws.grad[l], ws.out[l]);
      const RowMatrix<T>& x = l ? ws.out[l - 1] : ws.input;
      if (sink) (*sink)[l].accumulate_grad(ws.grad[l], x, ws.gemm);
      const PackedOperand<T>* w = packed ? &packed->input_grad[l] : nullptr;
      if (l) {
        layers_[l].input_grad(ws.grad[l], ws.grad[l - 1], ws.gemm, w);
      } else if (want_input_grad) {
        ensure_shape(ws.input_grad, rows, in_features());
        layers_[0].input_grad(ws.grad[0], ws.input_grad, ws.gemm, w);
      }
    }
  }

  std::vector<Linear<T>> layers_;
  Activation output_ = Activation::Identity;
  Activation hidden_ = Activation::ReLU;
  bool frozen_ = false;
  Workspace ws_;
};

}  // namespace otdf::nn
