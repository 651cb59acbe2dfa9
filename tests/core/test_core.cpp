#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"

TEST_CASE("Rng: same seed gives the same stream, different seeds differ") {
  otdf::Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next();
    CHECK(x == b.next());
    (void)c.next();
  }
  otdf::Rng d(42), e(43);
  CHECK(d.next() != e.next());
}

TEST_CASE("Rng: uniform and normal moments") {
  otdf::Rng rng(7);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    su += u;
    const double z = rng.normal();
    sn += z;
    sn2 += z * z;
  }
  CHECK(su / n == doctest::Approx(0.5).epsilon(0.01));
  CHECK(std::abs(sn / n) < 0.01);
  CHECK(sn2 / n == doctest::Approx(1.0).epsilon(0.02));
}

TEST_CASE("Rng: below(n) covers [0, n) uniformly") {
  otdf::Rng rng(1);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const auto k = rng.below(7);
    REQUIRE(k < 7);
    ++counts[k];
  }
  for (int c : counts) CHECK(std::abs(c - 10000) < 500);
}

TEST_CASE("Rng: fork gives distinct deterministic streams; state round-trips") {
  otdf::Rng base(5);
  auto f0 = base.fork(0), f1 = base.fork(1), f0b = base.fork(0);
  CHECK(f0.next() == f0b.next());
  CHECK(f0.next() != f1.next());
  otdf::Rng r(9);
  (void)r.normal();
  const auto st = r.state();
  const double x = r.normal(), y = r.normal();
  otdf::Rng s(0);
  s.set_state(st);
  CHECK(s.normal() == x);
  CHECK(s.normal() == y);
}

TEST_CASE("hashes: known values") {
  otdf::Fnv1a64 h;
  h.update("a", 1);
  CHECK(h.value() == 0xaf63dc4c8601ec8cULL);  // FNV-1a 64 of "a"
  const char* s = "123456789";
  CHECK(otdf::crc32(s, 9) == 0xCBF43926U);  // the CRC-32 check value
}

TEST_CASE("AtomicFile: nothing appears unless committed") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "otdf_test_atomic";
  fs::create_directories(dir);
  const fs::path out = dir / "out.txt";
  fs::remove(out);
  {
    otdf::AtomicFile f(out);
    std::ofstream(f.temp_path()) << "partial";
  }
  CHECK_FALSE(fs::exists(out));
  {
    otdf::AtomicFile f(out);
    std::ofstream(f.temp_path()) << "done";
    f.commit();
  }
  CHECK(fs::exists(out));
  CHECK_THROWS_AS(otdf::AtomicFile(dir / "missing-dir" / "x"), otdf::IoError);
  fs::remove_all(dir);
}

TEST_CASE("resolve_threads") {
  CHECK(otdf::resolve_threads(3) == 3);
  CHECK(otdf::resolve_threads(0) >= 1);
}
