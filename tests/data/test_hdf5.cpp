#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/random.hpp"
#include "otdf/data/dataset_file.hpp"
#include "otdf/data/hdf5.hpp"

namespace data_test_hdf5 {

namespace fs = std::filesystem;
using otdf::data::TransitionDataset;

namespace {

// Per process: files of an earlier run (or of an older writer) can never stand in for the
// ones a test writes.
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_hdf5_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

TransitionDataset random_dataset(std::size_t n, std::size_t od, std::size_t ad, std::uint64_t seed) {
  otdf::Rng rng(seed);
  TransitionDataset d;
  d.observations = xt::empty<float>({n, od});
  d.next_observations = xt::empty<float>({n, od});
  d.actions = xt::empty<float>({n, ad});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  d.timeouts = xt::xtensor<float, 1>(xt::zeros<float>({n}));
  for (auto& v : d.observations) v = static_cast<float>(rng.normal());
  for (auto& v : d.next_observations) v = static_cast<float>(rng.normal());
  for (auto& v : d.actions) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : d.rewards) v = static_cast<float>(rng.normal());
  for (std::size_t i = 0; i < n; i += 7) d.terminals(i) = 1.0f;
  for (std::size_t i = 5; i < n; i += 11) (*d.timeouts)(i) = 1.0f;
  return d;
}

// Writes a file with the given arrays, deliberately bypassing save_d4rl's checks. h5::File
// builds it in memory; the destructor publishes it at the path.
struct RawFile {
  otdf::h5::File f;
  explicit RawFile(const fs::path& p) : f(p, otdf::h5::File::Mode::create) {}
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;
  ~RawFile() {
    try {
      const std::vector<unsigned char> bytes = f.image();
      otdf::AtomicFile out(f.path());
      out.write_all(bytes.data(), bytes.size());
      out.commit();
    } catch (const std::exception& e) {
      FAIL_CHECK("cannot write test file " << f.path() << ": " << e.what());
    }
  }
  void matrix(const std::string& key, std::size_t n, std::size_t d, float fill = 0.5f) {
    std::vector<float> v(n * d, fill);
    f.write(key, v.data(), {n, d});
  }
  void column(const std::string& key, std::size_t n, float fill = 0.0f) {
    std::vector<float> v(n, fill);
    f.write(key, v.data(), {n, 1});
  }
  // A valid n-row file (obs dim 3, action dim 2) except for the keys in `skip`, which the
  // caller writes itself (or leaves out).
  void standard(std::size_t n, const std::set<std::string>& skip = {}) {
    if (!skip.count("observations")) matrix("observations", n, 3);
    if (!skip.count("actions")) matrix("actions", n, 2);
    if (!skip.count("next_observations")) matrix("next_observations", n, 3);
    if (!skip.count("rewards")) column("rewards", n);
    if (!skip.count("terminals")) column("terminals", n);
  }
};

void write_valid(const fs::path& p, std::size_t n, bool with_next = true) {
  RawFile r(p);
  r.standard(n, with_next ? std::set<std::string>{} : std::set<std::string>{"next_observations"});
}

std::string load_error(const fs::path& p) {
  try {
    (void)otdf::data::load_d4rl(p);
  } catch (const otdf::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("save_d4rl / load_d4rl round trip keeps arrays, flags, extras and attributes") {
  auto d = random_dataset(257, 5, 3, 1);
  otdf::data::ExtraArray qpos;
  qpos.kind = otdf::data::ExtraArray::Kind::float64;
  qpos.shape = {257, 2};
  for (std::size_t i = 0; i < 514; ++i) qpos.numbers.push_back(0.25 * static_cast<double>(i));
  d.extras["infos/qpos"] = qpos;
  otdf::data::ExtraArray alg;
  alg.kind = otdf::data::ExtraArray::Kind::string;
  alg.text = "SAC";
  d.extras["metadata/algorithm"] = alg;
  otdf::data::ExtraArray env;
  env.kind = otdf::data::ExtraArray::Kind::string;
  env.text = "halfcheetah";
  d.root_attributes["env"] = env;

  const auto path = scratch("roundtrip.hdf5");
  otdf::data::save_d4rl(d, path);
  const auto e = otdf::data::load_d4rl(path);
  REQUIRE(e.size() == 257);
  CHECK(e.observations == d.observations);
  CHECK(e.next_observations == d.next_observations);
  CHECK(e.actions == d.actions);
  CHECK(e.rewards == d.rewards);
  CHECK(e.terminals == d.terminals);
  REQUIRE(e.timeouts.has_value());
  CHECK(*e.timeouts == *d.timeouts);
  REQUIRE(e.extras.count("infos/qpos"));
  CHECK(e.extras.at("infos/qpos").numbers == qpos.numbers);
  CHECK(e.extras.at("infos/qpos").shape == qpos.shape);
  CHECK(e.extras.at("metadata/algorithm").text == "SAC");
  CHECK(e.root_attributes.at("env").text == "halfcheetah");
  // terminals are written as h5py's bool enum, the D4RL convention
  otdf::h5::File f(path, otdf::h5::File::Mode::read);
  CHECK(f.type_class("terminals") == H5T_ENUM);
}

TEST_CASE("integer extras: exact up to 2^53 in HDF5 and .npz, with their dtypes; larger ones are refused") {
  auto d = random_dataset(4, 3, 2, 9);
  otdf::data::ExtraArray ints;
  ints.kind = otdf::data::ExtraArray::Kind::int64;
  ints.shape = {3};
  ints.numbers = {9007199254740992.0, -9007199254740992.0, 7.0};  // +-2^53: exact in double
  d.extras["infos/step"] = ints;
  otdf::data::ExtraArray flags;
  flags.kind = otdf::data::ExtraArray::Kind::boolean;
  flags.shape = {4};
  flags.numbers = {1, 0, 0, 1};
  d.extras["infos/flag"] = flags;
  otdf::data::ExtraArray f32;
  f32.kind = otdf::data::ExtraArray::Kind::float32;
  f32.shape = {4};
  f32.numbers = {0.5, 0.25, -1, 2};
  d.extras["infos/logp"] = f32;
  for (const char* name : {"ints.hdf5", "ints.npz"}) {
    CAPTURE(name);
    const auto path = scratch(name);
    otdf::data::save_dataset(d, path);
    const auto e = otdf::data::load_dataset(path);
    for (const char* key : {"infos/step", "infos/flag", "infos/logp"}) {
      CAPTURE(key);
      CHECK(e.extras.at(key).numbers == d.extras.at(key).numbers);
      CHECK(e.extras.at(key).kind == d.extras.at(key).kind);  // .npz wrote every extra as float64 before
    }
  }
  // 2^53 + 1 would come back as 2^53 through double: refused, naming the file and the key
  const auto h5 = scratch("int_big.hdf5");
  {
    RawFile r(h5);
    r.standard(4);
    const std::vector<std::int64_t> big = {1, (std::int64_t(1) << 53) + 1};
    r.f.write("infos/step", big.data(), {2});
  }
  const std::string err = load_error(h5);
  CHECK(err.find("infos/step") != std::string::npos);
  CHECK(err.find("2^53") != std::string::npos);
  const auto npz = scratch("int_big.npz");
  {
    otdf::data::npy::Archive z;
    auto base = random_dataset(4, 3, 2, 9);
    base.timeouts.reset();
    otdf::data::save_dataset(base, npz);
    z = otdf::data::npy::load_npz(npz);
    const std::vector<std::uint64_t> big = {std::uint64_t(1) << 63};
    z["infos/step"] = otdf::data::npy::make_array(big.data(), {1});
    otdf::data::npy::save_npz(z, npz, false);
  }
  CHECK_THROWS_WITH_AS(otdf::data::load_dataset(npz), doctest::Contains("infos/step"), otdf::DataError);
}

TEST_CASE("written files hold no object times, so the same content gives the same bytes") {
  auto d = random_dataset(64, 3, 2, 4);
  otdf::data::ExtraArray qpos;
  qpos.kind = otdf::data::ExtraArray::Kind::float64;
  qpos.shape = {64, 2};
  qpos.numbers.assign(128, 1.5);
  d.extras["infos/qpos"] = qpos;  // a group below the root
  const auto a = scratch("times_a.hdf5"), b = scratch("times_b.hdf5");
  otdf::data::save_d4rl(d, a);
  otdf::data::save_d4rl(d, b);
  // HDF5 stores ctime/mtime/atime/btime in every object header unless told not to.
  const otdf::h5::Handle file(H5Fopen(a.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  REQUIRE(file.valid());
  for (const char* object : {"/", "observations", "terminals", "infos", "infos/qpos"}) {
    CAPTURE(object);
    H5O_info_t info{};
    REQUIRE(H5Oget_info_by_name2(file.get(), object, &info, H5O_INFO_TIME, H5P_DEFAULT) >= 0);
    CHECK(info.ctime == 0);
    CHECK(info.mtime == 0);
    CHECK(info.atime == 0);
    CHECK(info.btime == 0);
  }
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  CHECK(bytes(a) == bytes(b));
}

TEST_CASE("terminals stored as float64 (N,1), int and bool enum all load as 0/1") {
  const auto p1 = scratch("term_float.hdf5");
  {
    RawFile r(p1);
    r.standard(4, {"terminals"});
    std::vector<double> t = {0, 1, 0, 1};
    r.f.write("terminals", t.data(), {4, 1});
  }
  CHECK(otdf::data::load_d4rl(p1).terminals(1) == 1.0f);
  const auto p2 = scratch("term_int.hdf5");
  {
    RawFile r(p2);
    r.standard(4, {"terminals"});
    std::vector<std::int32_t> t = {0, 0, 1, 0};
    r.f.write("terminals", t.data(), {4});
  }
  CHECK(otdf::data::load_d4rl(p2).terminals(2) == 1.0f);
}

TEST_CASE("bad files are errors that name the file, the key and the row") {
  SUBCASE("missing key") {
    const auto p = scratch("missing.hdf5");
    {
      RawFile r(p);
      r.standard(4, {"actions", "next_observations"});
    }
    const auto msg = load_error(p);
    CHECK(msg.find("missing dataset 'actions'") != std::string::npos);
    CHECK(msg.find("missing.hdf5") != std::string::npos);
  }
  SUBCASE("shape mismatch") {
    const auto p = scratch("shape.hdf5");
    {
      RawFile r(p);
      r.standard(4, {"actions"});
      r.matrix("actions", 5, 2);
    }
    CHECK(load_error(p).find("'actions' has 5 rows") != std::string::npos);
  }
  SUBCASE("next_observations dims differ") {
    const auto p = scratch("next.hdf5");
    {
      RawFile r(p);
      r.standard(4, {"next_observations"});
      r.matrix("next_observations", 4, 2);
    }
    CHECK(load_error(p).find("next_observations") != std::string::npos);
  }
  SUBCASE("empty") {
    const auto p = scratch("empty.hdf5");
    write_valid(p, 0);
    CHECK(load_error(p).find("empty") != std::string::npos);
  }
  SUBCASE("NaN names key and first bad row") {
    const auto p = scratch("nan.hdf5");
    {
      RawFile r(p);
      std::vector<float> obs(6 * 3, 0.1f);
      obs[4 * 3 + 1] = std::numeric_limits<float>::quiet_NaN();
      obs[5 * 3 + 1] = std::numeric_limits<float>::infinity();
      r.f.write("observations", obs.data(), {6, 3});
      r.standard(6, {"observations"});
    }
    const auto msg = load_error(p);
    CHECK(msg.find("'observations'") != std::string::npos);
    CHECK(msg.find("row 4") != std::string::npos);
  }
  SUBCASE("Inf in rewards") {
    const auto p = scratch("inf.hdf5");
    {
      RawFile r(p);
      r.standard(3, {"rewards", "terminals"});
      std::vector<float> rew = {0, 0, std::numeric_limits<float>::infinity()};
      r.f.write("rewards", rew.data(), {3});
      r.column("terminals", 3);
    }
    const auto msg = load_error(p);
    CHECK(msg.find("'rewards'") != std::string::npos);
    CHECK(msg.find("row 2") != std::string::npos);
  }
  SUBCASE("terminals not 0/1") {
    const auto p = scratch("flags.hdf5");
    {
      RawFile r(p);
      r.standard(3, {"terminals"});
      r.column("terminals", 3, 0.5f);
    }
    CHECK(load_error(p).find("'terminals' must hold 0/1") != std::string::npos);
  }
  SUBCASE("3-D observations") {
    const auto p = scratch("rank.hdf5");
    {
      RawFile r(p);
      std::vector<float> v(8, 0.f);
      r.f.write("observations", v.data(), {2, 2, 2});
      r.standard(2, {"observations", "next_observations"});
    }
    CHECK(load_error(p).find("must be 2-D") != std::string::npos);
  }
  SUBCASE("not an HDF5 file / missing file") {
    const auto p = scratch("garbage.hdf5");
    { std::ofstream(p) << "not hdf5"; }
    CHECK(load_error(p).find("not an HDF5 file") != std::string::npos);
    CHECK(load_error(scratch("does-not-exist.hdf5")).find("no such file") != std::string::npos);
  }
}

TEST_CASE("raw file without next_observations converts like d4rl.qlearning_dataset") {
  // 2 episodes: steps 0..2 end by timeout at row 2, then 3 rows ending with a terminal at row 5.
  const auto p = scratch("raw.hdf5");
  {
    RawFile r(p);
    std::vector<float> obs(7 * 2);
    for (std::size_t i = 0; i < 7; ++i) obs[2 * i] = static_cast<float>(i), obs[2 * i + 1] = -static_cast<float>(i);
    r.f.write("observations", obs.data(), {7, 2});
    r.matrix("actions", 7, 1);
    std::vector<float> rew = {0, 1, 2, 3, 4, 5, 6};
    r.f.write("rewards", rew.data(), {7});
    std::vector<float> term = {0, 0, 0, 0, 0, 1, 0};
    r.f.write("terminals", term.data(), {7});
    std::vector<float> to = {0, 0, 1, 0, 0, 0, 0};
    r.f.write("timeouts", to.data(), {7});
  }
  const auto d = otdf::data::load_d4rl(p);
  // i = 0..5, timeout row 2 dropped, last row dropped: rows 0,1,3,4,5
  REQUIRE(d.size() == 5);
  const float expect_rows[] = {0, 1, 3, 4, 5};
  for (std::size_t k = 0; k < 5; ++k) {
    CHECK(d.observations(k, 0) == expect_rows[k]);
    CHECK(d.next_observations(k, 0) == expect_rows[k] + 1);
    CHECK(d.rewards(k) == expect_rows[k]);
  }
  CHECK(d.terminals(4) == 1.0f);  // terminal transitions are kept
}

TEST_CASE("without timeouts the qlearning conversion drops every max_episode_steps-th row") {
  const auto p = scratch("raw_noto.hdf5");
  write_valid(p, 10, /*with_next=*/false);
  otdf::data::LoadOptions opt;
  opt.max_episode_steps = 4;
  const auto d = otdf::data::load_d4rl(p, opt);
  // rows 0..8 considered; rows 3 and 7 are episode ends -> 7 transitions
  CHECK(d.size() == 7);
}

TEST_CASE("without timeouts, the step after a terminal counts as step 1 of the next episode (as d4rl)") {
  // d4rl.qlearning_dataset resets episode_step at a kept terminal and then adds 1, so with
  // max_episode_steps 3 and a terminal at row 0 the time-limit row is 2, not 3: rows 0, 1, 3.
  const auto p = scratch("raw_terminal_noto.hdf5");
  {
    RawFile r(p);
    std::vector<float> obs(6);
    for (std::size_t i = 0; i < 6; ++i) obs[i] = static_cast<float>(i);
    r.f.write("observations", obs.data(), {6, 1});
    r.matrix("actions", 6, 1);
    r.column("rewards", 6);
    std::vector<float> term = {1, 0, 0, 0, 0, 0};
    r.f.write("terminals", term.data(), {6});
  }
  otdf::data::LoadOptions opt;
  opt.max_episode_steps = 3;
  const auto d = otdf::data::load_d4rl(p, opt);
  // i = 0..4: step 0 (terminal: reset, kept) -> 1 (kept) -> 2 = limit - 1 (dropped) -> 0 (kept) -> 1 (kept)
  REQUIRE(d.size() == 4);
  const float expect_rows[] = {0, 1, 3, 4};
  for (std::size_t k = 0; k < 4; ++k) CHECK(d.observations(k, 0) == expect_rows[k]);
}

namespace {
// Three episodes of 4, 3 and 5 rows (time limit, terminal, time limit), rows in order:
// next_observations[i] = observations[i+1] inside each episode.
otdf::data::TransitionDataset ordered_episodes() {
  const std::size_t n = 12;
  auto d = random_dataset(n, 2, 1, 7);
  d.terminals.fill(0.0f);
  d.timeouts = xt::xtensor<float, 1>(xt::zeros<float>({n}));
  (*d.timeouts)(3) = 1.0f, d.terminals(6) = 1.0f, (*d.timeouts)(11) = 1.0f;
  for (std::size_t i = 0; i + 1 < n; ++i)
    if (i != 3 && i != 6)
      for (std::size_t c = 0; c < 2; ++c) d.next_observations(i, c) = d.observations(i + 1, c);
  return d;
}
std::string reading_error(const fs::path& p, otdf::data::DomainReading r) {
  try {
    (void)otdf::data::load_for_reading(p, r);
  } catch (const otdf::DataError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("s' = observations[i+1] readings refuse files whose rows are not in episode order") {
  using otdf::data::NextObs;
  const otdf::data::DomainReading stored{false, NextObs::stored}, shifted{false, NextObs::shifted},
      qlearning{true, NextObs::stored};
  auto d = ordered_episodes();
  SUBCASE("rows in episode order: every reading loads; episode ends (flagged) are not counted") {
    const auto r = otdf::data::episode_order(d, d.timeouts->data());
    CHECK(r.inside == 9);  // 11 rows before the last, minus the time-limit row 3 and the terminal row 6
    CHECK(r.mismatched == 0);
    const auto p = scratch("ordered.hdf5");
    otdf::data::save_d4rl(d, p);
    CHECK(reading_error(p, shifted).empty());
    CHECK(reading_error(p, qlearning).empty());
    CHECK(otdf::data::load_for_reading(p, qlearning).size() == 10);  // the time-limit row 3 and the last row dropped
  }
  SUBCASE("shuffled rows: refused by shifted and qlearning, naming the file, the count and the first row") {
    otdf::Rng rng(3);
    std::vector<std::size_t> order(d.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
    auto s = d;
    for (std::size_t r = 0; r < order.size(); ++r) {
      for (std::size_t c = 0; c < 2; ++c) {
        s.observations(r, c) = d.observations(order[r], c);
        s.next_observations(r, c) = d.next_observations(order[r], c);
      }
      s.terminals(r) = d.terminals(order[r]);
      (*s.timeouts)(r) = (*d.timeouts)(order[r]);
    }
    const auto r = otdf::data::episode_order(s, s.timeouts->data());
    CHECK(r.mismatched > r.inside / 2);
    CHECK_FALSE(r.in_order());
    const auto p = scratch("shuffled.hdf5");
    otdf::data::save_d4rl(s, p);
    const auto z = scratch("shuffled.npz");
    otdf::data::save_dataset(s, z);
    for (const auto& file : {p, z})
      for (const auto& reading : {shifted, qlearning}) {
        const std::string e = reading_error(file, reading);
        CHECK(e.find("'" + file.string() + "'") == 0);
        CHECK(e.find("rows inside episodes (first at row " + std::to_string(r.first) + ")") != std::string::npos);
        CHECK(e.find("use next_obs: stored") != std::string::npos);
        CHECK(reading_error(file, stored).empty());  // the stored next_observations are right as they are
        CHECK(otdf::data::load_for_reading(file, stored).size() == d.size());
      }
  }
  SUBCASE("a file without next_observations has nothing to check: converted, never refused") {
    // 20 episodes of 5 steps ended by time limits: the conversion drops the time-limit rows, after
    // which one converted row in 4 would look out of order, which is not the file's fault
    const auto p = scratch("no_next_short_episodes.hdf5");
    {
      RawFile f(p);
      std::vector<float> obs(100), timeouts(100, 0.0f);
      for (std::size_t i = 0; i < 100; ++i) obs[i] = static_cast<float>(i % 5), timeouts[i] = i % 5 == 4 ? 1.0f : 0.0f;
      f.f.write("observations", obs.data(), {100, 1});
      f.f.write("timeouts", timeouts.data(), {100});
      f.matrix("actions", 100, 1);
      f.column("rewards", 100);
      f.column("terminals", 100);
    }
    CHECK(otdf::data::load_for_reading(p, shifted).size() == 80);  // converted at load: time-limit rows dropped
    CHECK(reading_error(p, shifted).empty());
    CHECK(reading_error(p, qlearning).empty());
  }
  SUBCASE("up to 10 % of the rows inside episodes may differ (unflagged time limits)") {
    const std::size_t n = 201;  // 200 rows before the last, no flags
    auto big = random_dataset(n, 1, 1, 11);
    big.terminals.fill(0.0f);
    for (std::size_t i = 0; i + 1 < n; ++i) big.next_observations(i, 0) = big.observations(i + 1, 0);
    for (std::size_t i = 10; i <= 200; i += 10) big.next_observations(i - 1, 0) += 1.0f;  // rows 9, 19, ..., 199
    auto r = otdf::data::episode_order(big, nullptr);
    CHECK(r.inside == 200);
    CHECK(r.mismatched == 20);
    CHECK(r.first == 9);
    CHECK(r.in_order());
    big.next_observations(30, 0) += 1.0f;
    CHECK_FALSE(otdf::data::episode_order(big, nullptr).in_order());
    // a tiny float difference is the same state
    big.next_observations(30, 0) = big.observations(31, 0) * (1.0f + 1e-7f);
    CHECK(otdf::data::episode_order(big, nullptr).in_order());
  }
}

TEST_CASE("all 36 official OTDF target datasets load") {
  const fs::path dir = fs::path(OTDF_SHARED_DEFAULT) / "data" / "otdf-target";
  if (!fs::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".hdf5") continue;
    const auto d = otdf::data::load_d4rl(entry.path());
    const std::string name = entry.path().filename().string();
    const std::size_t od = name.rfind("halfcheetah", 0) == 0 || name.rfind("walker2d", 0) == 0 ? 17
                           : name.rfind("hopper", 0) == 0                                     ? 11
                                                                                                : 111;
    CHECK_MESSAGE(d.obs_dim() == od, name);
    CHECK_MESSAGE(d.size() >= 3000, name);
    CHECK_MESSAGE(d.size() <= 5000, name);
    CHECK_MESSAGE(d.extras.count("metadata/algorithm") == 1, name);
    // The official code's readings (target shifted, and qlearning for a file used as source)
    // accept them: their rows follow their episodes.
    const auto order = otdf::data::episode_order(d, d.timeouts ? d.timeouts->data() : nullptr);
    CHECK_MESSAGE(order.in_order(), name << ": " << order.mismatched << " of " << order.inside);
    const auto plan = otdf::data::TransitionsPlan::official;
    CHECK_MESSAGE(otdf::data::load_for_reading(entry.path(), otdf::data::target_reading(plan)).size() == d.size(), name);
    CHECK_MESSAGE(otdf::data::load_for_reading(entry.path(), otdf::data::source_reading(plan)).size() ==
                      otdf::data::load_d4rl(entry.path(), otdf::data::LoadOptions::with_qlearning(true)).size(),
                  name);
    ++files;
  }
  CHECK(files == 36);
}

}  // namespace data_test_hdf5
