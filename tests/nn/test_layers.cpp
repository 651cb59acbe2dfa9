// Layers, activations and MLP: PyTorch init statistics, finite-difference gradient checks in
// double, freezing, determinism and the no-reallocation property of the workspaces.
#include <doctest/doctest.h>

#include <omp.h>

#include <cmath>

#include "gradcheck.hpp"
#include "otdf/nn/mlp.hpp"

namespace nn_test_layers {

using namespace otdf;
using namespace otdf::nn;
using testing::Mat;
using testing::max_grad_error;
using testing::random_matrix;

TEST_CASE("Linear init is U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weight and bias") {
  Rng rng(3);
  Linear<double> l(400, 300, rng);
  const double bound = 1.0 / 20.0;
  CHECK(l.weight().cwiseAbs().maxCoeff() <= bound);
  CHECK(l.bias().cwiseAbs().maxCoeff() <= bound);
  // Uniform moments: mean 0, variance bound^2 / 3.
  const double mean = l.weight().mean();
  const double var = (l.weight().array() - mean).square().mean();
  CHECK(std::abs(mean) < 3 * bound / std::sqrt(3.0 * 120000));
  CHECK(var == doctest::Approx(bound * bound / 3).epsilon(0.02));
  CHECK(l.weight().cwiseAbs().maxCoeff() > 0.99 * bound);
  CHECK(l.weight_grad().isZero());
}

TEST_CASE("Linear forward is x W^T + b") {
  Rng rng(1);
  Linear<double> l(3, 2, rng);
  Mat x(2, 3);
  x << 1, 2, 3, -1, 0, 0.5;
  Mat y;
  l.forward(x, y);
  for (int i = 0; i < 2; ++i)
    for (int o = 0; o < 2; ++o) {
      double ref = l.bias()[o];
      for (int k = 0; k < 3; ++k) ref += x(i, k) * l.weight()(o, k);
      CHECK(y(i, o) == doctest::Approx(ref).epsilon(1e-14));
    }
}

namespace {
// L = sum(R .* act(x + b)) against the analytic backward, per activation.
template <class Act>
double activation_grad_error() {
  Rng rng(7);
  Mat x = random_matrix(5, 4, rng), r = random_matrix(5, 4, rng);
  RowVector<double> b = random_matrix(1, 4, rng);
  auto loss = [&] {
    Mat y = x;
    Act::apply(y, b);
    return (y.array() * r.array()).sum();
  };
  Mat y = x;
  Act::apply(y, b);
  Mat d = r;
  Act::backward(d, y);  // dL/dx
  return max_grad_error(x.data(), x.size(), d.data(), loss);
}
}  // namespace

TEST_CASE("activation gradients match finite differences") {
  CHECK(activation_grad_error<Identity>() < 1e-7);
  CHECK(activation_grad_error<ReLU>() < 1e-7);
  CHECK(activation_grad_error<Tanh>() < 1e-7);
  Mat y(1, 3);
  y << -1, 0, 2;
  ReLU::apply(y, RowVector<double>::Zero(3));
  CHECK(y(0, 0) == 0.0);
  CHECK(y(0, 2) == 2.0);
}

TEST_CASE("MLP gradients (weights, biases, input) match finite differences") {
  for (Activation out : {Activation::Identity, Activation::Tanh, Activation::ReLU}) {
    CAPTURE(activation_name(out));
    Rng rng(11);
    MLP<double> net({4, 7, 6, 3}, rng, out);
    Mat x = random_matrix(5, 4, rng), r = random_matrix(5, 3, rng);
    auto loss = [&] { return (net.forward(x).array() * r.array()).sum(); };
    net.forward(x);
    net.zero_grad();
    const Mat dx = *net.backward(r, true);
    for (auto& p : net.parameters()) {
      CAPTURE(p.name);
      const Mat g = Eigen::Map<Mat>(p.grad, p.rows, p.cols);  // copy: the check re-runs forward
      CHECK(max_grad_error(p.value, p.size(), g.data(), loss) < 1e-7);
    }
    CHECK(max_grad_error(x.data(), x.size(), dx.data(), loss) < 1e-7);
  }
}

TEST_CASE("backward accumulates weight gradients until zero_grad") {
  Rng rng(2);
  MLP<double> net({3, 5, 2}, rng);
  Mat x = random_matrix(4, 3, rng), r = random_matrix(4, 2, rng);
  net.forward(x);
  net.backward(r);
  const Mat once = net.layer(0).weight_grad();
  net.forward(x);
  net.backward(r);
  CHECK((net.layer(0).weight_grad() - 2 * once).norm() < 1e-12);
  net.zero_grad();
  CHECK(net.layer(0).weight_grad().isZero());
}

TEST_CASE("a frozen MLP computes input gradients but no weight gradients") {
  Rng rng(5);
  MLP<double> net({3, 8, 2}, rng, Activation::Tanh);
  Mat x = random_matrix(6, 3, rng), r = random_matrix(6, 2, rng);
  net.forward(x);
  const Mat dx_trained = *net.backward(r, true);
  net.zero_grad();
  net.set_frozen(true);
  net.forward(x);
  const Mat dx_frozen = *net.backward(r, true);
  CHECK(net.layer(0).weight_grad().isZero());
  CHECK(net.layer(1).bias_grad().isZero());
  CHECK((dx_frozen - dx_trained).norm() == 0.0);

  // The reentrant path with a caller-owned workspace gives the same numbers.
  MlpWorkspace<double> ws;
  ws.input = x;
  CHECK((net.forward(ws) - net.forward(x)).norm() == 0.0);
  CHECK((net.input_gradient(r, ws) - dx_frozen).norm() == 0.0);
}

TEST_CASE("packed weights give the same outputs and input gradients, and must be the network's own") {
  for (const bool threads : {false, true}) {
    CAPTURE(threads);
    Rng rng(6);
    MLP<float> net({29, 750, 750, 6}, rng, Activation::Tanh), other({29, 750, 750, 6}, rng, Activation::Tanh);
    const RowMatrix<float> x = random_matrix(390, 29, rng).cast<float>();
    const RowMatrix<float> r = random_matrix(390, 6, rng).cast<float>();
    MlpWorkspace<float> plain, packed_ws;
    plain.input = x;
    packed_ws.input = x;
    const RowMatrix<float> y = net.forward(plain), dx = net.input_gradient(r, plain);
    MlpPackedWeights<float> packed;
    if (threads) {
      net.pack_weights(packed, true);  // a team packs the blocks
    } else {
      const int before = omp_get_max_threads();
      omp_set_num_threads(1);
      net.pack_weights(packed, true);
      omp_set_num_threads(before);
    }
    CHECK(net.forward(packed_ws, &packed) == y);
    CHECK(net.input_gradient(r, packed_ws, &packed) == dx);
    // the packing reads the weights when made: packed again after a change, it follows them
    net.layer(1).weight()(3, 4) += 0.5f;
    net.pack_weights(packed, false);
    const RowMatrix<float> y_changed = net.forward(plain);
    CHECK(net.forward(packed_ws, &packed) == y_changed);
    CHECK(y_changed != y);
    // packed without gradients, or for another network: refused
    CHECK_THROWS_AS(net.input_gradient(r, packed_ws, &packed), InvalidArgument);
    other.pack_weights(packed, true);
    CHECK_THROWS_AS(net.forward(packed_ws, &packed), InvalidArgument);
  }
}

TEST_CASE("same seed gives bit-identical networks and outputs") {
  Rng a(42), b(42), c(43);
  MLP<float> n1({10, 32, 4}, a), n2({10, 32, 4}, b), n3({10, 32, 4}, c);
  Rng xr(1);
  RowMatrix<float> x = random_matrix(16, 10, xr).cast<float>();
  CHECK((n1.forward(x) - n2.forward(x)).cwiseAbs().maxCoeff() == 0.0f);
  CHECK((n1.forward(x) - n3.forward(x)).cwiseAbs().maxCoeff() > 0.0f);
}

TEST_CASE("workspaces are allocated once per batch shape") {
  Rng rng(9);
  MLP<float> net({12, 64, 64, 3}, rng);
  RowMatrix<float> x = random_matrix(32, 12, rng).cast<float>();
  RowMatrix<float> r = random_matrix(32, 3, rng).cast<float>();
  auto pointers = [&] {
    std::vector<const void*> p{net.workspace().input.data(), net.workspace().input_grad.data()};
    for (const auto& m : net.workspace().out) p.push_back(m.data());
    for (const auto& m : net.workspace().grad) p.push_back(m.data());
    for (std::size_t t = 0; t < net.workspace().gemm.threads(); ++t) p.push_back(net.workspace().gemm.storage(t));
    return p;
  };
  net.forward(x);
  net.backward(r, true);
  const auto first = pointers();
  CHECK(net.workspace().gemm.threads() >= 1);
  for (int step = 0; step < 5; ++step) {
    x(0, 0) += 1.0f;
    net.forward(x);
    net.backward(r, true);
    CHECK(pointers() == first);
  }
}

TEST_CASE("MLP rejects inputs of the wrong width") {
  Rng rng(1);
  MLP<float> net({4, 8, 2}, rng);
  RowMatrix<float> x(3, 5);
  x.setZero();
  CHECK_THROWS_AS(net.forward(x), InvalidArgument);
  CHECK_THROWS_AS(MLP<float>({4}, rng), InvalidArgument);
}

TEST_CASE("gemm: every operand layout, split over threads, equals Eigen's product") {
  Rng rng(13);
  // 200 x 100 x 150 is below the default work per thread: min_work_per_thread = 0 forces the
  // split over 2 and 3 threads, which is what this test is about.
  const Mat a = random_matrix(200, 100, rng), b = random_matrix(100, 150, rng);
  const Mat at = a.transpose(), bt = b.transpose();
  const Mat ref = a * b;
  GemmContext<double> ctx;
  for (int threads : {1, 2, 3})
    for (int layout = 0; layout < 4; ++layout) {
      CAPTURE(threads);
      CAPTURE(layout);
      const auto A = layout & 1 ? operand<double>(at).transposed() : operand<double>(a);
      const auto B = layout & 2 ? operand<double>(bt).transposed() : operand<double>(b);
      Mat c = Mat::Constant(200, 150, 5.0);
      gemm(ctx, A, B, c, false, threads, 0.0);
      CHECK(ctx.threads() >= static_cast<std::size_t>(threads));  // the product was really split
      CHECK((c - ref).cwiseAbs().maxCoeff() < 1e-12);
      gemm(ctx, A, B, c, true, threads, 0.0);
      CHECK((c - 2 * ref).cwiseAbs().maxCoeff() < 1e-12);
    }
  // Blocks of a larger matrix (outer stride != cols) as operands and destination.
  Mat big = random_matrix(120, 60, rng), out = Mat::Zero(200, 100);
  Eigen::Ref<Mat> dst = out.block(0, 5, 200, 50);
  gemm(ctx, operand<double>(a), operand<double>(big.block(10, 3, 100, 50)), dst, false, 2);
  CHECK((out.block(0, 5, 200, 50) - a * big.block(10, 3, 100, 50)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(out.col(0).isZero());
}

}  // namespace nn_test_layers
