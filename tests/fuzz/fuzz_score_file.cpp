// Fuzz harness: the score-file loader (data::read_score_file, algo::load_checked_scores) on
// structure-aware inputs: the input is a recipe (h5_recipe.hpp) for a valid HDF5 score file
// whose 'cost' array, chunks/* arrays (each of its own length and dtype) and root attributes
// (source_rows, source_hash, target_*, otdf_version, settings) vary, with NaN/Inf and huge
// values, wrong ranks, missing keys and wrong types. The checked load runs against a source
// dataset of as many rows as the recipe says, with the right or a wrong content hash.
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "h5_recipe.hpp"
#include "otdf/algo/checked_scores.hpp"
#include "otdf/data/features.hpp"
#include "otdf/data/score_file.hpp"

namespace {

using otdf::fuzz::h5r::DT;

// A small deterministic source dataset of `rows` transitions.
otdf::data::TransitionDataset make_source(std::size_t rows) {
  otdf::data::TransitionDataset d;
  d.observations = xt::empty<float>({rows, std::size_t{3}});
  d.actions = xt::empty<float>({rows, std::size_t{2}});
  d.next_observations = xt::empty<float>({rows, std::size_t{3}});
  d.rewards = xt::zeros<float>({rows});
  d.terminals = xt::zeros<float>({rows});
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t c = 0; c < 3; ++c) {
      d.observations(i, c) = static_cast<float>(i) * 0.5f + static_cast<float>(c);
      d.next_observations(i, c) = d.observations(i, c) + 0.25f;
    }
    for (std::size_t c = 0; c < 2; ++c) d.actions(i, c) = static_cast<float>(c) - static_cast<float>(i % 3);
  }
  return d;
}

void check_loaded(const otdf::data::ScoreFile& s) {
  // (Finite scores are load_checked_scores' promise, not the raw reader's.)
  if (s.cost.size() != s.source_rows) otdf::fuzz::fail("read_score_file", "cost rows differ from source_rows");
}

}  // namespace

OTDF_FUZZ_HARNESS(score_file) {
  using namespace otdf::fuzz::h5r;
  otdf::fuzz::ByteReader r(data, size);
  const std::uint8_t head = r.u8();
  const std::size_t rows = r.u8() % 40;
  const std::string path = otdf::fuzz::scratch().file("scores.hdf5").string();
  const auto source = make_source(std::max<std::size_t>(rows, 1));
  const std::string good_hash = otdf::data::feature_hash(otdf::data::transition_features(source));
  {
    Writer w(path);
    // /cost
    if (!(head & 1)) {
      const std::uint8_t spec = r.u8();
      static constexpr DT dt_table[8] = {DT::f64, DT::f64, DT::f64, DT::f32, DT::i64, DT::string, DT::compound, DT::f64};
      std::vector<hsize_t> dims{static_cast<hsize_t>(rows)};
      bool scalar = false;
      int layout = (spec >> 6) % 3;
      switch ((spec >> 3) & 7) {
        case 5: dims = {rows, 2}; break;
        case 6: scalar = true; break;
        case 7: dims = {(hsize_t{1} << 33) + rows}; layout = 3; break;  // declared huge, never written
        case 4: dims = {static_cast<hsize_t>(rows + static_cast<std::int8_t>(r.u8())) % 512}; break;
        default: break;
      }
      std::vector<double> values(512);
      const std::uint8_t s = r.u8();
      for (std::size_t i = 0; i < values.size(); ++i) values[i] = -static_cast<double>((i * 13 + s) % 29) * 0.125;
      const int inject = r.u8() % 3;
      for (int j = 0; j < inject; ++j) {
        const std::size_t pos = r.u8() % std::max<std::size_t>(rows, 1);
        const std::uint8_t code = r.u8();
        values[pos] = special_value(code, r.u8());
      }
      w.dataset("cost", dt_table[spec & 7], dims, values, layout, scalar);
    }
    // /chunks/*: each array present or not, with its own length and dtype.
    if (head & 2) {
      const std::size_t k = r.u8() % 5;
      static const char* const names[6] = {"chunks/begin", "chunks/rows", "chunks/iterations", "chunks/error",
                                           "chunks/converged", "chunks/epsilon"};
      const std::uint8_t missing = r.u8();
      for (int j = 0; j < 6; ++j) {
        if (missing & (1u << j) & 0x0f & r.u8()) continue;
        const std::uint8_t spec = r.u8();
        std::size_t len = k;
        if ((spec & 7) == 1) len = r.u8() % 8;  // arrays of different lengths
        const DT dt = (spec >> 3) % 6 == 0 ? DT::string : (j == 3 || j == 5 ? DT::f64 : DT::i64);
        std::vector<double> values{0, static_cast<double>(rows), 10, 1e-3, 1, 0.05};
        if ((spec >> 6) == 3) values = {-1.0, 1e300, std::nan("")};
        w.dataset(names[j], dt, {static_cast<hsize_t>(len)}, values, 0, (spec & 7) == 2);
      }
    }
    // Root attributes.
    struct Attr {
      const char* name;
      DT good;
    };
    static constexpr Attr attrs[6] = {{"source_rows", DT::i64}, {"source_hash", DT::string}, {"target_rows", DT::i64},
                                      {"target_hash", DT::string}, {"otdf_version", DT::string}, {"cost_scale", DT::f64}};
    for (const auto& a : attrs) {
      const std::uint8_t spec = r.u8();
      if ((spec & 7) == 7) continue;  // missing
      DT dt = a.good;
      if ((spec & 7) == 6) dt = static_cast<DT>(r.u8() % n_dtypes);  // wrong type
      const bool scalar = ((spec >> 3) & 3) != 3;
      const hsize_t count = scalar ? 1 : r.u8() % 4;
      double v = static_cast<double>(rows);
      switch (spec >> 5) {
        case 1: v = static_cast<double>(rows) + static_cast<std::int8_t>(r.u8()); break;
        case 2: v = -1; break;
        case 3: v = 9.3e18; break;
        default: break;
      }
      w.attribute(a.name, dt, count, {v}, scalar);
    }
  }
  // The Writer stores strings as "s<number>"; put the right source hash on when asked.
  if (head & 4) {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (f >= 0) {
      if (H5Aexists(f, "source_hash") > 0) H5Adelete(f, "source_hash");
      hid_t t = H5Tcopy(H5T_C_S1);
      H5Tset_size(t, H5T_VARIABLE);
      hid_t sp = H5Screate(H5S_SCALAR);
      hid_t a = H5Acreate2(f, "source_hash", t, sp, H5P_DEFAULT, H5P_DEFAULT);
      const char* p = good_hash.c_str();
      if (a >= 0) {
        H5Awrite(a, t, &p);
        H5Aclose(a);
      }
      H5Sclose(sp);
      H5Tclose(t);
      H5Fclose(f);
    }
  }
  bool loaded = otdf::fuzz::loads_or_refuses("read_score_file", [&] { check_loaded(otdf::data::read_score_file(path)); });
  if (rows > 0)
    loaded |= otdf::fuzz::loads_or_refuses("load_checked_scores", [&] {
      const auto scores = otdf::algo::load_checked_scores(path, source);
      if (scores.size() != rows) otdf::fuzz::fail("load_checked_scores", "score count differs from the source rows");
    });
  return loaded;
}
