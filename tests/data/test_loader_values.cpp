// What the D4RL loader and the score-file reader do with hostile values and layouts:
// NaN/Inf refused naming the file, key and first bad row; finite values beyond the
// magnitude bound warned about (file, key, row) but loaded; string arrays, datasets declared
// far larger than their storage and chunks/* arrays of different lengths refused.
#include <doctest/doctest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "otdf/data/hdf5.hpp"
#include "otdf/data/score_file.hpp"

namespace data_test_loader_values {

namespace fs = std::filesystem;
using otdf::data::TransitionDataset;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "otdf_test_loader_values";
  fs::create_directories(dir);
  return dir / name;
}

TransitionDataset small_dataset(std::size_t n = 6) {
  TransitionDataset d;
  d.observations = xt::empty<float>({n, std::size_t{3}});
  d.next_observations = xt::empty<float>({n, std::size_t{3}});
  d.actions = xt::empty<float>({n, std::size_t{2}});
  d.rewards = xt::empty<float>({n});
  d.terminals = xt::zeros<float>({n});
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t c = 0; c < 3; ++c) {
      d.observations(i, c) = 0.5f * static_cast<float>(i + c);
      d.next_observations(i, c) = d.observations(i, c) + 1.0f;
    }
    for (std::size_t c = 0; c < 2; ++c) d.actions(i, c) = 0.25f * static_cast<float>(c) - 0.1f * static_cast<float>(i);
    d.rewards(i) = static_cast<float>(i);
  }
  return d;
}

float& element(TransitionDataset& d, const std::string& key, std::size_t row) {
  if (key == "observations") return d.observations(row, 1);
  if (key == "actions") return d.actions(row, 1);
  if (key == "next_observations") return d.next_observations(row, 2);
  return d.rewards(row);
}

std::string error_of(const fs::path& p, const otdf::data::LoadOptions& opt = {}) {
  try {
    (void)otdf::data::load_d4rl(p, opt);
  } catch (const otdf::DataError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("NaN and Inf in any transition array are refused, naming the file, the key and the first bad row") {
  const float bad_values[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity()};
  for (const std::string key : {"observations", "actions", "rewards", "next_observations"})
    for (const float bad : bad_values) {
      auto d = small_dataset();
      element(d, key, 4) = bad;
      element(d, key, 5) = bad;  // only the first bad row is named
      const fs::path p = scratch("nonfinite_" + key + ".hdf5");
      otdf::data::save_d4rl(d, p);
      const std::string e = error_of(p);
      CAPTURE(key);
      CAPTURE(e);
      CHECK(e.find(p.string()) != std::string::npos);
      CHECK(e.find("'" + key + "'") != std::string::npos);
      CHECK(e.find("row 4") != std::string::npos);
      // With the check off, the same file loads.
      otdf::data::LoadOptions off;
      off.require_finite = false;
      off.warn = [](const std::string&) {};
      CHECK(otdf::data::load_d4rl(p, off).size() == 6);
    }
}

TEST_CASE("finite values beyond the magnitude bound load with a warning naming the file, key and row") {
  for (const std::string key : {"observations", "actions", "rewards", "next_observations"}) {
    auto d = small_dataset();
    element(d, key, 3) = -2.5e6f;
    element(d, key, 5) = 7e7f;
    const fs::path p = scratch("huge_" + key + ".hdf5");
    otdf::data::save_d4rl(d, p);
    std::vector<std::string> warnings;
    otdf::data::LoadOptions opt;
    opt.warn = [&](const std::string& m) { warnings.push_back(m); };
    const auto loaded = otdf::data::load_d4rl(p, opt);
    CHECK(loaded.size() == 6);
    REQUIRE(warnings.size() == 1);
    CAPTURE(warnings[0]);
    CHECK(warnings[0].find(p.string()) != std::string::npos);
    CHECK(warnings[0].find("'" + key + "'") != std::string::npos);
    CHECK(warnings[0].find("row 3") != std::string::npos);
    CHECK(warnings[0].find("2 value(s)") != std::string::npos);
    // Below the bound, or with the bound off: no warning.
    warnings.clear();
    opt.warn_magnitude = 1e8;
    (void)otdf::data::load_d4rl(p, opt);
    opt.warn_magnitude = 0;
    (void)otdf::data::load_d4rl(p, opt);
    CHECK(warnings.empty());
  }
}

TEST_CASE("the 36 official target datasets are finite and raise no magnitude warning") {
  const fs::path dir = fs::path(OTDF_SHARED_DEFAULT) / "data" / "otdf-target";
  if (!fs::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  int files = 0;
  std::vector<std::string> warnings;
  otdf::data::LoadOptions opt;  // require_finite and the default bound
  opt.warn = [&](const std::string& m) { warnings.push_back(m); };
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".hdf5") continue;
    CHECK_NOTHROW((void)otdf::data::load_d4rl(entry.path(), opt));
    ++files;
  }
  CHECK(files == 36);
  CHECK_MESSAGE(warnings.empty(), (warnings.empty() ? "" : warnings[0]));
}

namespace {

// Adds a dataset through the HDF5 C API (what h5py or another tool could have written).
void add_string_array(const fs::path& p, const std::string& name, hsize_t count) {
  hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  hid_t s = H5Screate_simple(1, &count, nullptr);
  hid_t ds = H5Dcreate2(f, name.c_str(), t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<const char*> text(count, "some text");
  H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data());
  hid_t a = H5Acreate2(f, "names", t, s, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, t, text.data());
  H5Aclose(a);
  H5Dclose(ds);
  H5Sclose(s);
  H5Tclose(t);
  H5Fclose(f);
}

void replace_with_unwritten(const fs::path& p, const std::string& name, std::vector<hsize_t> dims) {
  hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  H5Ldelete(f, name.c_str(), H5P_DEFAULT);
  hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  std::vector<hsize_t> chunk = dims;
  chunk[0] = 16;  // a chunk may not exceed a fixed dimension
  H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
  hid_t ds = H5Dcreate2(f, name.c_str(), H5T_IEEE_F32LE, s, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  H5Dclose(ds);
  H5Pclose(dcpl);
  H5Sclose(s);
  H5Fclose(f);
}

}  // namespace

TEST_CASE("an array of strings as an extra dataset or root attribute is refused, not read into one string") {
  const fs::path p = scratch("string_array.hdf5");
  otdf::data::save_d4rl(small_dataset(), p);
  add_string_array(p, "names", 40);  // a root-level dataset and a root attribute
  const std::string e = error_of(p);
  CHECK(e.find(p.string()) != std::string::npos);
  CHECK(e.find("40 strings") != std::string::npos);
}

TEST_CASE("a dataset declared far larger than the file stores is refused before allocating") {
  const fs::path p = scratch("declared_huge.hdf5");
  otdf::data::save_d4rl(small_dataset(), p);
  replace_with_unwritten(p, "observations", {hsize_t{1} << 34, 3});
  const std::string e = error_of(p);
  CAPTURE(e);
  CHECK(e.find("'observations'") != std::string::npos);
  CHECK(e.find("declares") != std::string::npos);
}

TEST_CASE("score files whose chunks/* arrays differ in length are refused, naming the array") {
  otdf::data::ScoreFile s;
  s.cost = Eigen::VectorXd::LinSpaced(8, -1.0, 0.0);
  s.source_rows = 8;
  s.source_hash = "h";
  s.chunks = {{0, 4, 10, 1e-3, true, 0.1}, {4, 4, 12, 2e-3, true, 0.1}};
  const fs::path p = scratch("chunks.hdf5");
  otdf::data::write_score_file(s, p);
  CHECK(otdf::data::read_score_file(p).chunks.size() == 2);
  hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  REQUIRE(f >= 0);
  H5Ldelete(f, "chunks/error", H5P_DEFAULT);
  hsize_t one = 1;
  hid_t sp = H5Screate_simple(1, &one, nullptr);
  hid_t ds = H5Dcreate2(f, "chunks/error", H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const double v = 0.5;
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v);
  H5Dclose(ds);
  H5Sclose(sp);
  H5Fclose(f);
  try {
    (void)otdf::data::read_score_file(p);
    FAIL("a short chunks/error was read");
  } catch (const otdf::DataError& e) {
    const std::string m = e.what();
    CHECK(m.find(p.string()) != std::string::npos);
    CHECK(m.find("'chunks/error' has 1 entries") != std::string::npos);
  }
}

}  // namespace data_test_loader_values
