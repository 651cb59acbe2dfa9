// Checkpoints: round trip of networks + optimizer + RNG + scalars, bit-identical resume, and
// every corrupt-file error (wrong shape, bad checksum, truncated, bad magic/version).
#include <doctest/doctest.h>

#include <limits>

#include "../error_of.hpp"

#include <filesystem>
#include <fstream>
#include <string>

#include "gradcheck.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/nn/optim.hpp"

namespace nn_test_checkpoint {

using namespace otdf;
using namespace otdf::nn;

namespace {
std::filesystem::path temp_file(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("otdf_nn_ckpt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

std::vector<char> read_all(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write_all(const std::filesystem::path& p, const std::vector<char>& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Trainer {
  Rng rng;
  MLP<float> net;
  Adam<float> opt;
  explicit Trainer(std::uint64_t seed)
      : rng(seed), net({5, 16, 16, 2}, rng), opt(net.parameters(), AdamConfig{1e-2}) {}
  void steps(int n) {
    for (int s = 0; s < n; ++s) {
      RowMatrix<float> x(8, 5);
      for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.normal());
      const RowMatrix<float> y = net.forward(x);
      opt.zero_grad();
      net.backward(2.0f * y / 16.0f);  // d/dy of mean(y^2)
      opt.step();
    }
  }
  void save(const std::filesystem::path& p) {
    Checkpoint ck;
    net.save(ck, "net");
    opt.save(ck, "opt");
    ck.put_rng("rng", rng);
    ck.put_scalar("step", std::int64_t{42});
    ck.save(p);
  }
  void load(const std::filesystem::path& p) {
    const Checkpoint ck = Checkpoint::load(p);
    net.load(ck, "net");
    opt.load(ck, "opt");
    ck.get_rng("rng", rng);
    CHECK(ck.get_scalar<std::int64_t>("step") == 42);
  }
};

using otdf::test::error_of;
}  // namespace

TEST_CASE("checkpoint round trip resumes training bit-identically") {
  const auto path = temp_file("resume.ckpt");
  Trainer a(7);
  a.steps(5);
  a.save(path);
  a.steps(5);

  Trainer b(99);  // different init and RNG: everything must come from the file
  b.load(path);
  b.steps(5);
  CHECK(b.opt.steps() == a.opt.steps());
  for (std::size_t l = 0; l < a.net.num_layers(); ++l) {
    CHECK((a.net.layer(l).weight() - b.net.layer(l).weight()).cwiseAbs().maxCoeff() == 0.0f);
    CHECK((a.net.layer(l).bias() - b.net.layer(l).bias()).cwiseAbs().maxCoeff() == 0.0f);
  }
  CHECK(a.rng.next() == b.rng.next());
  std::filesystem::remove_all(path.parent_path());
}

TEST_CASE("checkpoint keeps dtypes, shapes and names") {
  const auto path = temp_file("types.ckpt");
  Checkpoint ck;
  RowMatrix<double> m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  ck.put("m", m);
  ck.put_scalar("u", std::uint64_t{1} << 60);
  ck.put_scalar("f", 1.5f);
  ck.save(path);
  const Checkpoint r = Checkpoint::load(path);
  CHECK(r.names() == std::vector<std::string>{"f", "m", "u"});
  RowMatrix<double> back(2, 3);
  r.get("m", back);
  CHECK(back == m);
  CHECK(r.get_scalar<std::uint64_t>("u") == (std::uint64_t{1} << 60));
  CHECK(r.get_scalar<float>("f") == 1.5f);
  CHECK(error_of([&] { (void)r.get_scalar<double>("f"); }).find("expected dtype float64, found float32") !=
        std::string::npos);
  CHECK(error_of([&] { (void)r.get_scalar<float>("missing"); }).find("no tensor 'missing'") != std::string::npos);
  std::filesystem::remove_all(path.parent_path());
}

TEST_CASE("loading into a network of another shape names the tensor and both shapes") {
  const auto path = temp_file("shape.ckpt");
  Rng rng(1);
  MLP<float> small({5, 16, 2}, rng), other({5, 17, 2}, rng);
  Checkpoint ck;
  small.save(ck, "q1");
  ck.save(path);
  const Checkpoint r = Checkpoint::load(path);
  const std::string msg = error_of([&] { other.load(r, "q1"); });
  CHECK(msg.find("'q1.layer0.weight'") != std::string::npos);
  CHECK(msg.find("expected shape [17, 5], found [16, 5]") != std::string::npos);
  CHECK_THROWS_AS(other.load(r, "q1"), DataError);
  std::filesystem::remove_all(path.parent_path());
}

TEST_CASE("a refused network load changes nothing: shapes and values are checked before any copy") {
  Rng rng(3);
  MLP<float> saved({5, 16, 2}, rng), target({5, 16, 3}, rng);  // layer 0 fits, layer 1 does not
  Checkpoint ck;
  saved.save(ck, "net");
  const RowMatrix<float> w0 = target.layer(0).weight();
  CHECK_THROWS_AS(target.load(ck, "net"), DataError);
  CHECK(target.layer(0).weight() == w0);  // before: layer 0 was already overwritten

  // A diverged run's NaN (or infinite) weight is refused, naming the tensor and the entry.
  MLP<float> diverged({5, 16, 2}, rng), fresh({5, 16, 2}, rng);
  diverged.layer(1).weight()(1, 3) = std::numeric_limits<float>::quiet_NaN();
  Checkpoint bad;
  diverged.save(bad, "net");
  const RowMatrix<float> f0 = fresh.layer(0).weight();
  const std::string msg = error_of([&] { fresh.load(bad, "net"); });
  CHECK(msg.find("tensor 'net.layer1.weight' entry 19 is NaN") != std::string::npos);
  CHECK(fresh.layer(0).weight() == f0);
  diverged.layer(1).weight()(1, 3) = -std::numeric_limits<float>::infinity();
  Checkpoint inf;
  diverged.save(inf, "net");
  CHECK(error_of([&] { fresh.load(inf, "net"); }).find("entry 19 is infinite") != std::string::npos);
}

TEST_CASE("corrupt checkpoint files are IoErrors that say what is wrong") {
  const auto path = temp_file("corrupt.ckpt");
  Rng rng(1);
  MLP<float> net({5, 16, 2}, rng);
  Checkpoint ck;
  net.save(ck, "net");
  ck.save(path);
  const std::vector<char> good = read_all(path);
  REQUIRE(good.size() > 100);
  auto message = [&](const std::vector<char>& bytes) {
    write_all(path, bytes);
    return error_of([&] { (void)Checkpoint::load(path); });
  };

  auto flipped = good;
  flipped[good.size() - 10] ^= 0x40;
  CHECK(message(flipped).find("checksum mismatch") != std::string::npos);

  CHECK(message({good.begin(), good.end() - 7}).find("truncated") != std::string::npos);
  CHECK(message({good.begin(), good.begin() + 20}).find("truncated") != std::string::npos);
  CHECK(message({good.begin(), good.begin() + 4}).find("truncated") != std::string::npos);

  auto magic = good;
  magic[0] = 'X';
  CHECK(message(magic).find("bad magic") != std::string::npos);

  auto version = good;
  version[8] = 9;
  CHECK(message(version).find("unsupported version 9") != std::string::npos);

  auto longer = good;
  longer.push_back(0);
  CHECK(message(longer).find("trailing bytes") != std::string::npos);

  write_all(path, flipped);
  CHECK_THROWS_AS((void)Checkpoint::load(path), IoError);
  CHECK_THROWS_AS((void)Checkpoint::load(path.parent_path() / "absent.ckpt"), IoError);
  std::filesystem::remove_all(path.parent_path());
}

TEST_CASE("checkpoint saving is atomic: no temp file remains, the old file survives a failed save") {
  const auto path = temp_file("atomic.ckpt");
  Checkpoint ck;
  ck.put_scalar("x", 1.0);
  ck.save(path);
  CHECK(std::distance(std::filesystem::directory_iterator(path.parent_path()), {}) == 1);
  CHECK_THROWS_AS(ck.save(path.parent_path() / "no_such_dir" / "x.ckpt"), IoError);
  CHECK(Checkpoint::load(path).get_scalar<double>("x") == 1.0);
  std::filesystem::remove_all(path.parent_path());
}

}  // namespace nn_test_checkpoint
