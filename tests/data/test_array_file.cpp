// .npy / .npz files (data/array_file.hpp, data/dataset_file.hpp) cross-checked with numpy:
// numpy reads what otdf writes and otdf reads what numpy writes (savez, savez_compressed,
// Fortran order, every numeric dtype); corrupt and foreign files are refused with errors that
// name the file and the key. Needs /usr/bin/python3 with numpy for the cross-checks.
#include <doctest/doctest.h>

#include "../error_of.hpp"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "otdf/core/random.hpp"
#include "otdf/data/array_file.hpp"
#include "otdf/data/dataset_file.hpp"

namespace data_test_array_file {

namespace fs = std::filesystem;
namespace npy = otdf::data::npy;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_array_file_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

bool have_numpy() {
  static const bool ok = std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") == 0;
  return ok;
}

// Runs a python script (numpy imported as np) with the scratch directory as argv[1].
bool python(const std::string& code) {
  const fs::path script = scratch("check.py");
  std::ofstream(script) << "import sys, numpy as np\nd = sys.argv[1]\n" << code << "\n";
  const std::string cmd = "/usr/bin/python3 " + script.string() + " " + scratch("").string();
  return std::system(cmd.c_str()) == 0;
}

using otdf::test::error_of;

}  // namespace

TEST_CASE("numpy reads the .npy and .npz files otdf writes") {
  if (!have_numpy()) {
    MESSAGE("SKIP: /usr/bin/python3 has no numpy");
    return;
  }
  std::vector<double> f8(12);
  std::vector<float> f4(6);
  std::vector<std::int64_t> i8 = {-3, 0, 7, 1LL << 40};
  for (std::size_t i = 0; i < f8.size(); ++i) f8[i] = 0.5 * static_cast<double>(i) - 1.0 / 3.0;
  for (std::size_t i = 0; i < f4.size(); ++i) f4[i] = static_cast<float>(i) * 0.25f;
  npy::save_npy(npy::make_array(f8.data(), {3, 4}), scratch("a.npy"));
  npy::save_npy(npy::make_array(f4.data(), {6}), scratch("b.npy"));
  npy::Archive z;
  z["matrix"] = npy::make_array(f8.data(), {4, 3});
  z["ints"] = npy::make_array(i8.data(), {4});
  z["hash"] = npy::make_text("0123abcd");
  for (bool compress : {false, true}) {
    npy::save_npz(z, scratch(compress ? "c.npz" : "s.npz"), compress);
  }
  CHECK(python(R"(
a = np.load(d + '/a.npy'); assert a.dtype == np.float64 and a.shape == (3, 4)
assert np.array_equal(a.ravel(), 0.5 * np.arange(12) - 1.0 / 3.0)
b = np.load(d + '/b.npy'); assert b.dtype == np.float32 and np.array_equal(b, np.arange(6, dtype=np.float32) * 0.25)
for name in ['s.npz', 'c.npz']:
    z = np.load(d + '/' + name)
    assert sorted(z.files) == ['hash', 'ints', 'matrix'], z.files
    assert np.array_equal(z['matrix'].ravel(), 0.5 * np.arange(12) - 1.0 / 3.0) and z['matrix'].shape == (4, 3)
    assert z['ints'].tolist() == [-3, 0, 7, 1 << 40] and z['ints'].dtype == np.int64
    assert str(z['hash']) == '0123abcd'
)"));
}

TEST_CASE("otdf reads what numpy writes: dtypes, Fortran order, savez and savez_compressed") {
  if (!have_numpy()) {
    MESSAGE("SKIP: /usr/bin/python3 has no numpy");
    return;
  }
  REQUIRE(python(R"(
m = (np.arange(12).reshape(3, 4) * 0.75 - 2).astype(np.float64)
np.save(d + '/f8.npy', m)
np.save(d + '/f4.npy', m.astype(np.float32))
np.save(d + '/fortran.npy', np.asfortranarray(m))
np.save(d + '/i4.npy', np.array([-5, 3, 2**30], dtype=np.int32))
np.save(d + '/u2.npy', np.array([1, 65535], dtype=np.uint16))
np.save(d + '/bool.npy', np.array([True, False, True]))
np.save(d + '/big.npy', m.astype('>f8'))
np.savez(d + '/plain.npz', cost=np.linspace(-1, 0, 5), m=m)
np.savez_compressed(d + '/zipped.npz', cost=np.linspace(-1, 0, 5), m=m)
)"));
  std::vector<double> m(12);
  for (std::size_t i = 0; i < 12; ++i) m[i] = static_cast<double>(i) * 0.75 - 2;
  for (const char* name : {"f8.npy", "f4.npy", "fortran.npy"}) {
    const auto a = npy::load_npy(scratch(name));
    CHECK(a.shape == std::vector<std::size_t>{3, 4});
    CHECK(a.values<double>(name) == m);
  }
  CHECK(npy::load_npy(scratch("i4.npy")).values<long long>("i4") == std::vector<long long>{-5, 3, 1 << 30});
  CHECK(npy::load_npy(scratch("u2.npy")).values<int>("u2") == std::vector<int>{1, 65535});
  CHECK(npy::load_npy(scratch("bool.npy")).values<int>("bool") == std::vector<int>{1, 0, 1});
  const std::string big = error_of([] { (void)npy::load_npy(scratch("big.npy")); });
  CHECK(big.find("big.npy") != std::string::npos);
  CHECK(big.find("'>f8'") != std::string::npos);
  for (const char* name : {"plain.npz", "zipped.npz"}) {
    const auto z = npy::load_npz(scratch(name));
    CHECK(z.size() == 2);
    CHECK(npy::member(z, "m", scratch(name)).values<double>("m") == m);
    CHECK(npy::member(z, "cost", scratch(name)).values<double>("cost") == std::vector<double>{-1, -0.75, -0.5, -0.25, 0});
    const std::string missing = error_of([&] { (void)npy::member(z, "scores", scratch(name)); });
    CHECK(missing.find(name) != std::string::npos);
    CHECK(missing.find("no array 'scores' (the archive has: cost, m)") != std::string::npos);
  }
}

// A file's bytes, and bytes written to a file (to corrupt archives on purpose).
std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void write_bytes(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

// An archive of one float64 array 'cost' of n values, as bytes.
std::string cost_archive(std::size_t n, bool compress, const std::string& name) {
  std::vector<double> v(n, 1.5);
  npy::Archive z;
  z["cost"] = npy::make_array(v.data(), {n});
  npy::save_npz(z, scratch(name), compress);
  return read_bytes(scratch(name));
}

TEST_CASE("corrupt array files are refused naming the file and the key") {
  std::vector<double> v(100, 1.5);
  const std::string bytes = cost_archive(100, true, "good.npz");
  const auto write = write_bytes;
  std::string flipped = bytes;
  flipped[40] = static_cast<char>(flipped[40] ^ 0x5a);  // inside the deflated member
  write(scratch("flipped.npz"), flipped);
  const std::string e1 = error_of([] { (void)npy::load_npz(scratch("flipped.npz")); });
  CHECK(e1.find("flipped.npz': array 'cost'") != std::string::npos);
  write(scratch("short.npz"), bytes.substr(0, bytes.size() / 2));
  CHECK(error_of([] { (void)npy::load_npz(scratch("short.npz")); }).find("short.npz") != std::string::npos);
  const std::string npy_bytes = npy::serialize(npy::make_array(v.data(), {100}));
  write(scratch("cut.npy"), npy_bytes.substr(0, npy_bytes.size() - 8));
  CHECK(error_of([] { (void)npy::load_npy(scratch("cut.npy")); }).find("truncated .npy data") != std::string::npos);
  write(scratch("text.npy"), "hello, not an array");
  CHECK(error_of([] { (void)npy::load_npy(scratch("text.npy")); }).find("no \\x93NUMPY magic") != std::string::npos);
}

// Little-endian field writes into a byte string (zip headers).
void put_le(std::string& b, std::size_t at, std::uint64_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) b[at + static_cast<std::size_t>(k)] = static_cast<char>((v >> (8 * k)) & 0xff);
}

TEST_CASE("zip offsets near 2^64 are corrupt archives, not reads out of bounds") {
  const std::string good = cost_archive(10, false, "plain.npz");
  const std::size_t eocd = good.size() - 22, cd = good.find("PK\x01\x02");
  REQUIRE(cd != std::string::npos);
  const std::size_t name_len = static_cast<unsigned char>(good[cd + 28]);
  auto load_error = [&](const std::string& bytes) {
    write_bytes(scratch("patched.npz"), bytes);
    return error_of([&] { (void)npy::load_npz(scratch("patched.npz")); });
  };
  // A zip64 extra field (id 1) after the member name, giving the local header offset.
  auto with_extra = [&](std::uint16_t declared_len, std::uint64_t offset) {
    std::string extra(12, '\0');
    put_le(extra, 0, 1, 2);
    put_le(extra, 2, declared_len, 2);
    put_le(extra, 4, offset, 8);
    std::string b = good.substr(0, cd + 46 + name_len) + extra + good.substr(cd + 46 + name_len);
    put_le(b, cd + 30, 12, 2);           // extra field length
    put_le(b, cd + 42, 0xffffffffu, 4);  // the offset is in the extra field
    const std::size_t e = b.size() - 22;
    put_le(b, e + 12, static_cast<std::uint32_t>(e - cd), 4);  // central directory size
    return b;
  };
  CHECK(load_error(with_extra(8, 0)) == "(no error)");  // the patch itself is sound: offset 0 is the real one
  CHECK(load_error(with_extra(8, 0xfffffffffffffff8ULL)).find("corrupt zip local header") != std::string::npos);
  CHECK(load_error(with_extra(8, 0xffffffffffffffe2ULL)).find("corrupt zip local header") != std::string::npos);
  CHECK(load_error(with_extra(200, 0)).find("corrupt zip extra field") != std::string::npos);
  // A zip64 end-of-directory locator pointing near 2^64.
  std::string b = good;
  put_le(b, eocd + 10, 0xffff, 2);  // entries: see the zip64 record
  put_le(b, eocd - 20, 0x07064b50, 4);
  put_le(b, eocd - 20 + 8, 0xfffffffffffffff8ULL, 8);
  CHECK(load_error(b).find("corrupt zip64 end-of-directory record") != std::string::npos);
}

TEST_CASE("integer reads of float members hold integers in range") {
  const std::vector<double> ok = {3, -2, 9007199254740992.0};
  CHECK(npy::make_array(ok.data(), {3}).values<std::int64_t>("x") == std::vector<std::int64_t>{3, -2, 9007199254740992LL});
  for (const double bad : {std::nan(""), 2.5, 1e19, -1e19, static_cast<double>(INFINITY)}) {
    const std::vector<double> v = {1, bad};
    CHECK_MESSAGE(error_of([&] { (void)npy::make_array(v.data(), {2}).values<std::int64_t>("array 'rows'"); })
                      .find("array 'rows' element 1 is not an integer") != std::string::npos, bad);
  }
  const std::vector<double> neg = {-1};
  CHECK(error_of([&] { (void)npy::make_array(neg.data(), {1}).values<std::uint32_t>("u"); }).find("not an integer") !=
        std::string::npos);
}

TEST_CASE(".npy shapes must be tuples, as numpy writes them") {
  const std::string ok = npy::serialize(npy::make_array(std::vector<double>(12, 1.0).data(), {12}));
  const auto write = write_bytes;
  const std::size_t at = ok.find("(12,)");
  REQUIRE(at != std::string::npos);
  for (const std::string& bad : {std::string("12,  "), std::string("[12] ")}) {
    std::string b = ok;
    b.replace(at, 5, bad);
    write(scratch("shape.npy"), b);
    CHECK_MESSAGE(error_of([] { (void)npy::load_npy(scratch("shape.npy")); }).find("malformed .npy shape") != std::string::npos, bad);
  }
  write(scratch("shape.npy"), ok);
  CHECK(npy::load_npy(scratch("shape.npy")).shape == std::vector<std::size_t>{12});
}

TEST_CASE("D4RL datasets as .npz: round trip, the same load as HDF5, keys named in errors") {
  otdf::Rng rng(5);
  otdf::data::TransitionDataset d;
  const std::size_t n = 50;
  d.observations = xt::empty<float>({n, std::size_t{3}});
  d.next_observations = xt::empty<float>({n, std::size_t{3}});
  d.actions = xt::empty<float>({n, std::size_t{2}});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  for (auto& x : d.observations) x = static_cast<float>(rng.normal());
  for (auto& x : d.next_observations) x = static_cast<float>(rng.normal());
  for (auto& x : d.actions) x = static_cast<float>(rng.uniform(-1, 1));
  for (auto& x : d.rewards) x = static_cast<float>(rng.normal());
  d.terminals(7) = 1.0f;
  otdf::data::save_dataset(d, scratch("d.npz"));
  otdf::data::save_dataset(d, scratch("d.hdf5"));
  const auto a = otdf::data::load_dataset(scratch("d.npz")), b = otdf::data::load_dataset(scratch("d.hdf5"));
  CHECK(a.observations == d.observations);
  CHECK(a.next_observations == b.next_observations);
  CHECK(a.actions == b.actions);
  CHECK(a.rewards == b.rewards);
  CHECK(a.terminals == b.terminals);

  if (!have_numpy()) {
    MESSAGE("SKIP: numpy cross-check (no numpy)");
    return;
  }
  // A raw D4RL dict (no next_observations, timeouts every 10 rows) saved by numpy and by
  // h5py: both loads apply the same qlearning conversion.
  REQUIRE(python(R"(
import h5py
r = np.random.default_rng(1)
raw = dict(observations=r.normal(size=(40, 3)).astype(np.float32), actions=r.uniform(-1, 1, (40, 2)).astype(np.float32),
           rewards=r.normal(size=40).astype(np.float32), terminals=np.zeros(40, bool), timeouts=(np.arange(40) % 10 == 9))
np.savez(d + '/raw.npz', **raw)
with h5py.File(d + '/raw.hdf5', 'w') as f:
    for k, v in raw.items(): f[k] = v
np.savez(d + '/nokey.npz', observations=raw['observations'], rewards=raw['rewards'], terminals=raw['terminals'])
np.savez(d + '/badshape.npz', **dict(raw, actions=raw['actions'].ravel()))
)"));
  const auto r1 = otdf::data::load_dataset(scratch("raw.npz")), r2 = otdf::data::load_dataset(scratch("raw.hdf5"));
  CHECK(r1.size() == 36);  // 40 rows - 4 time-limit rows
  CHECK(r1.observations == r2.observations);
  CHECK(r1.next_observations == r2.next_observations);
  CHECK(r1.actions == r2.actions);
  const std::string nokey = error_of([] { (void)otdf::data::load_dataset(scratch("nokey.npz")); });
  CHECK(nokey.find("nokey.npz': no array 'actions'") != std::string::npos);
  const std::string shape = error_of([] { (void)otdf::data::load_dataset(scratch("badshape.npz")); });
  CHECK(shape.find("array 'actions' must be 2-D") != std::string::npos);
}

}  // namespace data_test_array_file
