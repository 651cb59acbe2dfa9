#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/random.hpp"

namespace core_test_core {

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

TEST_CASE("Fingerprint64: depends on the bytes in order, not on how they are split") {
  std::vector<unsigned char> bytes(1000);
  otdf::Rng rng(5);
  for (auto& b : bytes) b = static_cast<unsigned char>(rng.below(256));
  const auto of = [](const std::vector<unsigned char>& v, std::initializer_list<std::size_t> cuts) {
    otdf::Fingerprint64 f;
    std::size_t at = 0;
    for (std::size_t c : cuts) {
      f.update(v.data() + at, c - at);
      at = c;
    }
    f.update(v.data() + at, v.size() - at);
    return f.value();
  };
  const std::uint64_t whole = of(bytes, {});
  CHECK(of(bytes, {1, 2, 3, 35, 64, 65, 999}) == whole);  // partial blocks, block edges, a 1-byte tail
  CHECK(of(bytes, {31, 32, 33, 500, 531}) == whole);
  CHECK(of(bytes, {0, 0, 1000}) == whole);                 // empty updates
  for (std::size_t i : {0, 7, 31, 32, 500, 968, 999}) {  // every position counts: lanes and tail
    auto flipped = bytes;
    flipped[i] ^= 1;
    CHECK(of(flipped, {}) != whole);
  }
  auto swapped = bytes;  // two 8-byte words of one lane exchanged
  std::swap_ranges(swapped.begin(), swapped.begin() + 8, swapped.begin() + 32);
  CHECK(of(swapped, {}) != whole);
  auto longer = bytes;
  longer.push_back(0);  // a trailing zero byte is a different stream
  CHECK(of(longer, {}) != whole);
  auto shorter = bytes;
  shorter.resize(992);  // a whole block less
  CHECK(of(shorter, {}) != whole);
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

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
// The PID of a process that has exited (and been reaped), so it names no running process.
pid_t dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}
}  // namespace

TEST_CASE("AtomicFile: a symlink with the temp file's name is replaced, never written through") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_atomic_link_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path victim = dir / "victim.txt", out = dir / "out.txt";
  std::ofstream(victim) << "keep me";
  fs::create_symlink(victim, fs::path(out.string() + ".tmp." + std::to_string(::getpid())));
  {
    otdf::AtomicFile f(out);
    f.write_all(std::string_view("new content"));
    f.commit();
  }
  std::ifstream v(victim), o(out);
  const std::string victim_text((std::istreambuf_iterator<char>(v)), {}), out_text((std::istreambuf_iterator<char>(o)), {});
  CHECK(victim_text == "keep me");
  CHECK(out_text == "new content");
  CHECK(!fs::is_symlink(out));
  fs::remove_all(dir);
}

TEST_CASE("AtomicFile: write_all publishes exactly the bytes; failures keep the old file") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_atomic_write_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path out = dir / "out.bin";
  const std::string bytes("a\0b\nc", 5);
  otdf::write_file_atomically(out, bytes);
  CHECK(slurp(out) == bytes);
  {
    otdf::AtomicFile f(out);  // not committed: the old content stays
    f.write_all(std::string_view("new"));
  }
  CHECK(slurp(out) == bytes);
  // A target that is a directory is refused, naming it.
  fs::create_directories(dir / "sub");
  try {
    otdf::AtomicFile f(dir / "sub");
    FAIL("a directory target must be refused");
  } catch (const otdf::IoError& e) {
    CHECK(std::string(e.what()).find("sub") != std::string::npos);
    CHECK(std::string(e.what()).find("directory") != std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_CASE("AtomicFile: temp files of dead processes are removed, live ones and other files kept") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_atomic_stale_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path out = dir / "scores.hdf5";
  const fs::path stale = dir / ("scores.hdf5.tmp." + std::to_string(dead_pid()));
  const fs::path live = dir / ("scores.hdf5.tmp." + std::to_string(::getppid()));  // the parent runs
  const fs::path other = dir / ("other.hdf5.tmp." + std::to_string(dead_pid()));
  const fs::path user = dir / "scores.hdf5.tmp.notes";
  for (const auto& p : {stale, live, other, user}) std::ofstream(p) << "x";
  otdf::write_file_atomically(out, "content");
  CHECK_FALSE(fs::exists(stale));
  CHECK(fs::exists(live));
  CHECK(fs::exists(other));  // another destination's temp: not this write's business
  CHECK(fs::exists(user));   // not a PID suffix: a user's file
  CHECK(slurp(out) == "content");
  fs::remove_all(dir);
}

TEST_CASE("resolve_threads") {
  CHECK(otdf::resolve_threads(3) == 3);
  CHECK(otdf::resolve_threads(0) >= 1);
}

}  // namespace core_test_core
