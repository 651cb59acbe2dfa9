#pragma once
// Structure-aware HDF5 inputs for the dataset and score-file harnesses: the fuzz input is a
// *recipe* (bytes read by ByteReader) from which a valid HDF5 file is written through the
// HDF5 C API. Byte mutations of the recipe become variations of what our loaders control:
// which keys exist, their rank, shape, dtype (float, int, bool enum, string, compound), row
// counts, storage layout (contiguous, chunked, gzip, declared-but-never-written), values
// (NaN, +-Inf, huge, denormal), extra datasets and root attributes of every kind.
// libhdf5 itself only ever sees well-formed files.
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "fuzz_util.hpp"

namespace otdf::fuzz::h5r {

enum class DT { f32, f64, i32, i64, u8, boolean, string, compound };
constexpr int n_dtypes = 8;

struct Writer {
  hid_t file = H5I_INVALID_HID;
  explicit Writer(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (file < 0) fail("h5 recipe", "cannot create '" + path + "'");
  }
  ~Writer() {
    if (file >= 0) H5Fclose(file);
  }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  static hid_t file_type(DT t) {
    switch (t) {
      case DT::f32: return H5Tcopy(H5T_IEEE_F32LE);
      case DT::f64: return H5Tcopy(H5T_IEEE_F64LE);
      case DT::i32: return H5Tcopy(H5T_STD_I32LE);
      case DT::i64: return H5Tcopy(H5T_STD_I64LE);
      case DT::u8: return H5Tcopy(H5T_STD_U8LE);
      case DT::boolean: {
        hid_t e = H5Tenum_create(H5T_NATIVE_INT8);
        std::int8_t f = 0, t1 = 1;
        H5Tenum_insert(e, "FALSE", &f);
        H5Tenum_insert(e, "TRUE", &t1);
        return e;
      }
      case DT::string: {
        hid_t s = H5Tcopy(H5T_C_S1);
        H5Tset_size(s, H5T_VARIABLE);
        return s;
      }
      case DT::compound: {
        hid_t c = H5Tcreate(H5T_COMPOUND, 16);
        H5Tinsert(c, "a", 0, H5T_NATIVE_DOUBLE);
        H5Tinsert(c, "b", 8, H5T_NATIVE_INT64);
        return c;
      }
    }
    return H5Tcopy(H5T_NATIVE_DOUBLE);
  }

  void ensure_groups(const std::string& name) {
    std::size_t pos = 0;
    while ((pos = name.find('/', pos + 1)) != std::string::npos) {
      const std::string g = name.substr(0, pos);
      if (H5Lexists(file, g.c_str(), H5P_DEFAULT) <= 0) {
        hid_t id = H5Gcreate2(file, g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (id >= 0) H5Gclose(id);
      }
    }
  }

  // layout: 0 contiguous, 1 chunked, 2 chunked + gzip, 3 chunked and never written (the
  // declared extent can then be far larger than the file).
  void dataset(const std::string& name, DT t, const std::vector<hsize_t>& dims, const std::vector<double>& values,
               int layout, bool scalar_space = false) {
    ensure_groups(name);
    if (H5Lexists(file, name.c_str(), H5P_DEFAULT) > 0) return;  // duplicate key in the recipe
    hid_t space = scalar_space ? H5Screate(H5S_SCALAR) : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    hsize_t total = 1;
    for (auto d : dims) total *= d;
    if (scalar_space) total = 1;
    if (layout >= 1 && !scalar_space && !dims.empty()) {
      std::vector<hsize_t> chunk(dims.size());
      for (std::size_t k = 0; k < dims.size(); ++k) chunk[k] = std::max<hsize_t>(1, std::min<hsize_t>(dims[k], 64));
      H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
      if (layout == 2) H5Pset_deflate(dcpl, 4);
    }
    hid_t ftype = file_type(t);
    hid_t ds = H5Dcreate2(file, name.c_str(), ftype, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (ds >= 0 && layout != 3 && total > 0 && total <= (1u << 20)) write_values(ds, t, ftype, total, values);
    if (ds >= 0) H5Dclose(ds);
    H5Tclose(ftype);
    H5Pclose(dcpl);
    H5Sclose(space);
  }

  void attribute(const std::string& key, DT t, hsize_t count, const std::vector<double>& values, bool scalar_space) {
    if (H5Aexists(file, key.c_str()) > 0) return;
    hid_t space = scalar_space ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &count, nullptr);
    hid_t ftype = file_type(t);
    hid_t a = H5Acreate2(file, key.c_str(), ftype, space, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t total = scalar_space ? 1 : count;
    if (a >= 0 && total > 0) write_values(a, t, ftype, total, values, true);
    if (a >= 0) H5Aclose(a);
    H5Tclose(ftype);
    H5Sclose(space);
  }

 private:
  static double value_at(const std::vector<double>& v, hsize_t i) { return v.empty() ? 0.0 : v[i % v.size()]; }

  static void write_values(hid_t obj, DT t, hid_t ftype, hsize_t total, const std::vector<double>& values,
                           bool attr = false) {
    auto put = [&](hid_t mtype, const void* buf) {
      if (attr) H5Awrite(obj, mtype, buf);
      else H5Dwrite(obj, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    };
    switch (t) {
      case DT::f32: case DT::f64: {
        std::vector<double> b(total);
        for (hsize_t i = 0; i < total; ++i) b[i] = value_at(values, i);
        // double -> float32 storage goes through HDF5's conversion (overflow becomes +-Inf).
        put(H5T_NATIVE_DOUBLE, b.data());
        break;
      }
      case DT::i32: case DT::i64: case DT::u8: {
        std::vector<std::int64_t> b(total);
        for (hsize_t i = 0; i < total; ++i) {
          const double v = value_at(values, i);
          b[i] = std::isfinite(v) && std::fabs(v) < 9e18 ? static_cast<std::int64_t>(v) : 7;
        }
        put(H5T_NATIVE_INT64, b.data());
        break;
      }
      case DT::boolean: {
        std::vector<std::int8_t> b(total);
        for (hsize_t i = 0; i < total; ++i) b[i] = static_cast<std::int8_t>(static_cast<std::int64_t>(std::fabs(value_at(values, i))) & 1);
        put(ftype, b.data());
        break;
      }
      case DT::string: {
        std::vector<std::string> text(total);
        std::vector<const char*> p(total);
        for (hsize_t i = 0; i < total; ++i) {
          text[i] = "s" + std::to_string(value_at(values, i));
          p[i] = text[i].c_str();
        }
        put(ftype, p.data());
        break;
      }
      case DT::compound: {
        std::vector<unsigned char> b(total * 16, 0);
        for (hsize_t i = 0; i < total; ++i) {
          const double v = value_at(values, i);
          std::memcpy(&b[i * 16], &v, 8);
        }
        put(ftype, b.data());
        break;
      }
    }
  }
};

// A value drawn from one recipe byte: mostly small finite numbers, sometimes a special one.
inline double special_value(std::uint8_t code, std::uint8_t mag) {
  switch (code % 12) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -std::numeric_limits<double>::infinity();
    case 3: return 1e7 * (1 + mag);             // finite, beyond the magnitude bound
    case 4: return -3.0e38;                     // near float's largest
    case 5: return 1e300;                       // beyond float: stored as float32 it is Inf
    case 6: return 1e-42;                       // float denormal
    case 7: return -0.0;
    case 8: return 2.0;                         // not a 0/1 flag
    case 9: return -1.0;
    case 10: return 0.5;
    default: return static_cast<double>(mag);
  }
}

}  // namespace otdf::fuzz::h5r
