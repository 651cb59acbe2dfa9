// Cross-check against POT (python3-pot, installed in CI): ot.sinkhorn(a, b, M, reg,
// method=..., numItermax=100, stopThr=0) with M = C̃ (our scaled cost) and reg = ε, since POT
// takes an absolute regularisation and does no cost scaling. POT also updates v (columns)
// first, so after 100 iterations its plan must equal ours up to round-off.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "sinkhorn_test_util.hpp"

namespace ot_test_sinkhorn_pot {

using namespace sinkhorn_test;
namespace fs = std::filesystem;

namespace {

const char* kPython = "/usr/bin/python3";

// Runs the helper script; FAILs (never skips) when python3 or POT is missing.
Mat pot_plan(const Mat& m, const Vec& a, const Vec& b, double reg, int iterations, const std::string& method) {
  REQUIRE_MESSAGE(fs::exists(kPython), "/usr/bin/python3 is missing: install python3 and python3-pot "
                                       "(scripts/install-deps.sh); this cross-check must not be skipped");
  const fs::path dir = fs::temp_directory_path() / ("otdf_pot_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path in = dir / "in.txt", out = dir / "out.txt";
  {
    std::ofstream f(in);
    f.precision(17);
    f << m.rows() << ' ' << m.cols() << ' ' << reg << ' ' << iterations << '\n';
    for (Index i = 0; i < a.size(); ++i) f << a[i] << '\n';
    for (Index j = 0; j < b.size(); ++j) f << b[j] << '\n';
    for (Index k = 0; k < m.size(); ++k) f << m.data()[k] << '\n';
  }
  const std::string script = std::string(OTDF_SOURCE_DIR) + "/tests/ot/pot_sinkhorn_reference.py";
  const std::string cmd = std::string(kPython) + " '" + script + "' '" + in.string() + "' '" + out.string() +
                          "' " + method;
  const int rc = std::system(cmd.c_str());
  REQUIRE_MESSAGE(rc == 0, "'" << cmd << "' failed (status " << rc
                               << "); is python3-pot installed for /usr/bin/python3? (`import ot` must work)");
  Mat p(m.rows(), m.cols());
  std::ifstream f(out);
  Index read = 0;
  while (read < p.size() && (f >> p.data()[read])) ++read;
  REQUIRE_MESSAGE(read == p.size(), "POT output " << out.string() << " is truncated");
  fs::remove_all(dir);
  return p;
}

}  // namespace

TEST_CASE("sinkhorn vs POT: OTDF defaults (cosine, max_cost, ε = 0.05·mean C̃), 100 iterations") {
  otdf::Rng rng(101);
  const Mat x = gaussian(120, 8, rng), y = gaussian(80, 8, rng);
  const PointCloud<> geom(x, y);
  const LinearProblem prob(geom);
  const Mat c = cost_matrix(geom);
  for (const std::string method : {"sinkhorn_log", "sinkhorn"}) {
    CAPTURE(method);
    const Mat ref = pot_plan(c, prob.a(), prob.b(), geom.epsilon(), 100, method);
    for (auto path : {SinkhornPath::kernel, SinkhornPath::log}) {
      CAPTURE(to_string(path));
      const auto out = sinkhorn(prob, {.threshold = 0.0, .path = path});
      CHECK(rel_diff(out.plan(), ref) < 1e-10);
    }
    // K stored in float: the plan carries float rounding of the kernel only.
    const auto single = sinkhorn(prob, {.threshold = 0.0, .path = SinkhornPath::kernel,
                                        .kernel_precision = KernelPrecision::single});
    CHECK(rel_diff(single.plan(), ref) < 2e-7);
  }
}

TEST_CASE("sinkhorn vs POT: non-uniform weights and a small epsilon (log path)") {
  otdf::Rng rng(103);
  const Mat x = gaussian(60, 4, rng), y = gaussian(45, 4, rng);
  const Vec a = random_weights(60, rng), b = random_weights(45, rng);
  const PointCloud<SqEuclidean> geom(x, y, {.epsilon = Epsilon::relative(0.005)});
  const LinearProblem prob(geom, a, b);
  const auto out = sinkhorn(prob, {.threshold = 0.0});
  const Mat ref = pot_plan(cost_matrix(geom), a, b, geom.epsilon(), 100, "sinkhorn_log");
  CHECK(rel_diff(out.plan(), ref) < 1e-9);
}

}  // namespace ot_test_sinkhorn_pot
