#pragma once
// Thin RAII layer over the HDF5 C API: open/create files, read and write numeric datasets
// (with type conversion, gzip on write), string scalars, attributes, and list a file's
// datasets. Every error names the file and the object path. Component: otdf::hdf5.
#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"
#include "otdf/data/dataset.hpp"

namespace otdf::h5 {

// Owns one HDF5 identifier and closes it with the matching H5*close.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      closer_ = o.closer_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Handle() { reset(); }
  [[nodiscard]] hid_t get() const { return id_; }
  [[nodiscard]] bool valid() const { return id_ >= 0; }
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

namespace detail {
// HDF5 prints its own error stack by default; we report through exceptions instead.
// H5Eset_auto is per-library state that HDF5 itself owns; muting it changes no result.
inline void silence_hdf5_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

template <class T>
hid_t native_type() {
  if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  else if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  else if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
  else static_assert(sizeof(T) == 0, "unsupported HDF5 element type");
}
}  // namespace detail

class File {
 public:
  // read: an existing file. create: a new file built in memory (HDF5's core driver, no
  // disk I/O), published with write_file() below: HDF5 never writes the disk itself, so a
  // full or read-only disk is one checked write that fails cleanly, never a half-closed file.
  enum class Mode { read, create };

  File(const std::filesystem::path& path, Mode mode) : path_(path.string()) {
    detail::silence_hdf5_errors();
    if (mode == Mode::read) {
      if (std::filesystem::is_directory(path)) throw IoError("cannot open '" + path_ + "': it is a directory");
      if (!std::filesystem::exists(path)) throw IoError("cannot open '" + path_ + "': no such file");
      if (H5Fis_hdf5(path_.c_str()) <= 0) throw IoError("cannot open '" + path_ + "': not an HDF5 file");
      file_ = Handle(H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
      if (!file_.valid()) throw IoError("cannot open '" + path_ + "' as HDF5");
    } else {
      Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
      if (!fapl.valid() || H5Pset_fapl_core(fapl.get(), std::size_t{1} << 20, /*backing_store=*/0) < 0)
        throw IoError("'" + path_ + "': cannot set up an in-memory HDF5 file");
      const std::string name = path_ + ".in-memory";
      const Handle fcpl = untimed_plist(H5P_FILE_CREATE);  // the root group's times
      file_ = Handle(H5Fcreate(name.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
      if (!file_.valid()) throw IoError("'" + path_ + "': cannot create an in-memory HDF5 file");
    }
  }

  // The complete file as bytes (create mode).
  [[nodiscard]] std::vector<unsigned char> image() const {
    if (H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) < 0) throw IoError("'" + path_ + "': cannot flush the HDF5 file");
    const ssize_t size = H5Fget_file_image(file_.get(), nullptr, 0);
    if (size < 0) throw IoError("'" + path_ + "': cannot get the HDF5 file image");
    std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
    if (H5Fget_file_image(file_.get(), bytes.data(), bytes.size()) != size)
      throw IoError("'" + path_ + "': cannot get the HDF5 file image");
    return bytes;
  }

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] hid_t id() const { return file_.get(); }

  [[nodiscard]] bool has(const std::string& object) const {
    // Check each prefix so that "a/b" does not error when "a" is missing.
    std::size_t pos = 0;
    while (true) {
      pos = object.find('/', pos + 1);
      const std::string prefix = object.substr(0, pos);
      if (H5Lexists(file_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
      if (pos == std::string::npos) return true;
    }
  }

  // Dimensions of a dataset (empty for a scalar).
  [[nodiscard]] std::vector<std::size_t> shape(const std::string& name) const {
    Handle ds = open_dataset(name);
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    return {dims.begin(), dims.end()};
  }

  [[nodiscard]] std::size_t element_size(const std::string& name) const {
    Handle ds = open_dataset(name);
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    return H5Tget_size(type.get());
  }

  [[nodiscard]] H5T_class_t type_class(const std::string& name) const {
    Handle ds = open_dataset(name);
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    return H5Tget_class(type.get());
  }

  // Reads a numeric dataset into T (HDF5 converts integer/float types). Enum datasets
  // (h5py's bool) are read through their integer values.
  template <class T>
  std::vector<T> read(const std::string& name) const {
    Handle ds = open_dataset(name);
    Handle ftype(H5Dget_type(ds.get()), H5Tclose);
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    const auto count = checked_count(ds.get(), ftype.get(), space.get(), name);
    std::vector<T> out(count);
    const H5T_class_t cls = H5Tget_class(ftype.get());
    if (cls == H5T_ENUM) {
      Handle mtype(H5Tget_native_type(ftype.get(), H5T_DIR_ASCEND), H5Tclose);
      const std::size_t width = H5Tget_size(mtype.get());
      Handle super(H5Tget_super(mtype.get()), H5Tclose);
      const bool is_signed = H5Tget_sign(super.get()) == H5T_SGN_2;
      std::vector<unsigned char> raw(count * width);
      check(H5Dread(ds.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()), "read", name);
      for (std::size_t i = 0; i < count; ++i) out[i] = static_cast<T>(decode_int(&raw[i * width], width, is_signed));
      return out;
    }
    if (cls != H5T_INTEGER && cls != H5T_FLOAT)
      throw DataError("'" + path_ + "': dataset '" + name + "' is not numeric");
    if (count > 0)
      check(H5Dread(ds.get(), detail::native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "read", name);
    return out;
  }

  // Reads a scalar (or 1-element) string dataset, fixed or variable length.
  [[nodiscard]] std::string read_string(const std::string& name) const {
    Handle ds = open_dataset(name);
    Handle ftype(H5Dget_type(ds.get()), H5Tclose);
    return read_string_object(ds.get(), ftype.get(), false, name);
  }

  // Writes a numeric dataset of the given shape; gzip level 4 with chunking for large ones.
  template <class T>
  void write(const std::string& name, const T* data, const std::vector<std::size_t>& shape, int gzip = 4,
             hid_t file_type = -1) {
    ensure_parent_groups(name);
    std::vector<hsize_t> dims(shape.begin(), shape.end());
    Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                              : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                 H5Sclose);
    Handle plist = untimed_plist(H5P_DATASET_CREATE);
    hsize_t total = 1;
    for (auto d : dims) total *= d;
    if (gzip > 0 && !dims.empty() && total > 0) {
      std::vector<hsize_t> chunk = dims;
      // Chunks of about 64k elements along the first axis.
      hsize_t row = 1;
      for (std::size_t k = 1; k < dims.size(); ++k) row *= dims[k];
      chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 65536 / std::max<hsize_t>(row, 1)));
      H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
      H5Pset_deflate(plist.get(), static_cast<unsigned>(gzip));
    }
    const hid_t ftype = file_type >= 0 ? file_type : detail::native_type<T>();
    Handle ds(H5Dcreate2(file_.get(), name.c_str(), ftype, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT),
              H5Dclose);
    if (!ds.valid()) throw IoError("'" + path_ + "': cannot create dataset '" + name + "'");
    if (total > 0) check(H5Dwrite(ds.get(), detail::native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write", name);
  }

  // Writes 0/1 flags as h5py's bool enum (what D4RL files use).
  void write_bool(const std::string& name, const std::vector<std::uint8_t>& flags, int gzip = 4) {
    Handle type(bool_enum_type(), H5Tclose);
    ensure_parent_groups(name);
    std::vector<std::int8_t> v(flags.begin(), flags.end());
    hsize_t dims[1] = {v.size()};
    Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
    Handle plist = untimed_plist(H5P_DATASET_CREATE);
    if (gzip > 0 && !v.empty()) {
      hsize_t chunk[1] = {std::min<hsize_t>(v.size(), 65536)};
      H5Pset_chunk(plist.get(), 1, chunk);
      H5Pset_deflate(plist.get(), static_cast<unsigned>(gzip));
    }
    Handle ds(H5Dcreate2(file_.get(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT),
              H5Dclose);
    if (!ds.valid()) throw IoError("'" + path_ + "': cannot create dataset '" + name + "'");
    if (!v.empty()) check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "write", name);
  }

  void write_string(const std::string& name, const std::string& value) {
    ensure_parent_groups(name);
    Handle type(string_type(), H5Tclose);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    const Handle plist = untimed_plist(H5P_DATASET_CREATE);
    Handle ds(H5Dcreate2(file_.get(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT),
              H5Dclose);
    if (!ds.valid()) throw IoError("'" + path_ + "': cannot create dataset '" + name + "'");
    const char* p = value.c_str();
    check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "write", name);
  }

  // ---- attributes (on "/" or on any dataset/group path) ---------------------------------
  void set_attribute(const std::string& object, const std::string& key, const std::string& value) {
    Handle type(string_type(), H5Tclose);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr = create_attribute(object, key, type.get(), space.get());
    const char* p = value.c_str();
    check(H5Awrite(attr.get(), type.get(), &p), "write attribute", object + "@" + key);
  }
  template <class T>
    requires std::is_arithmetic_v<T>
  void set_attribute(const std::string& object, const std::string& key, T value) {
    using Stored = std::conditional_t<std::is_floating_point_v<T>, double, std::int64_t>;
    const Stored v = static_cast<Stored>(value);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr = create_attribute(object, key, detail::native_type<Stored>(), space.get());
    check(H5Awrite(attr.get(), detail::native_type<Stored>(), &v), "write attribute", object + "@" + key);
  }
  template <class T>
  void set_attribute_array(const std::string& object, const std::string& key, const std::vector<T>& values) {
    hsize_t dims[1] = {values.size()};
    Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
    Handle attr = create_attribute(object, key, detail::native_type<T>(), space.get());
    if (!values.empty()) check(H5Awrite(attr.get(), detail::native_type<T>(), values.data()), "write attribute", object + "@" + key);
  }

  [[nodiscard]] bool has_attribute(const std::string& object, const std::string& key) const {
    return H5Aexists_by_name(file_.get(), object.c_str(), key.c_str(), H5P_DEFAULT) > 0;
  }
  [[nodiscard]] bool attribute_is_integer(const std::string& object, const std::string& key) const {
    Handle attr = open_attribute(object, key);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    return H5Tget_class(type.get()) == H5T_INTEGER;
  }
  [[nodiscard]] std::string attribute_string(const std::string& object, const std::string& key) const {
    Handle attr = open_attribute(object, key);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING)
      throw DataError("'" + path_ + "': attribute '" + key + "' of '" + object + "' is not a string");
    return read_string_object(attr.get(), type.get(), true, object + "@" + key);
  }
  template <class T>
  std::vector<T> attribute_numbers(const std::string& object, const std::string& key) const {
    Handle attr = open_attribute(object, key);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_INTEGER && cls != H5T_FLOAT)
      throw DataError("'" + path_ + "': attribute '" + key + "' of '" + object + "' is not numeric");
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    std::vector<T> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())));
    if (!out.empty()) check(H5Aread(attr.get(), detail::native_type<T>(), out.data()), "read attribute", object + "@" + key);
    return out;
  }
  template <class T>
  T attribute_number(const std::string& object, const std::string& key) const {
    auto v = attribute_numbers<T>(object, key);
    if (v.size() != 1) throw DataError("'" + path_ + "': attribute '" + key + "' of '" + object + "' is not a scalar");
    return v[0];
  }

  // Attribute names of an object.
  [[nodiscard]] std::vector<std::string> attribute_names(const std::string& object) const {
    std::vector<std::string> names;
    H5O_info_t info;
    if (H5Oget_info_by_name2(file_.get(), object.c_str(), &info, H5O_INFO_NUM_ATTRS, H5P_DEFAULT) < 0) return names;
    for (hsize_t k = 0; k < info.num_attrs; ++k) {
      char buf[512];
      const ssize_t len = H5Aget_name_by_idx(file_.get(), object.c_str(), H5_INDEX_NAME, H5_ITER_INC, k, buf,
                                             sizeof buf, H5P_DEFAULT);
      if (len > 0) names.emplace_back(buf, static_cast<std::size_t>(std::min<ssize_t>(len, sizeof buf - 1)));
    }
    return names;
  }

  // Every dataset in the file, as slash-separated paths without the leading '/'.
  [[nodiscard]] std::vector<std::string> dataset_paths() const {
    std::vector<std::string> out;
    auto cb = [](hid_t, const char* name, const H5O_info_t* info, void* op) -> herr_t {
      if (info->type == H5O_TYPE_DATASET) static_cast<std::vector<std::string>*>(op)->emplace_back(name);
      return 0;
    };
    H5Ovisit2(file_.get(), H5_INDEX_NAME, H5_ITER_INC, cb, &out, H5O_INFO_BASIC);
    return out;
  }

 private:
  static std::int64_t decode_int(const unsigned char* p, std::size_t width, bool is_signed) {
    switch (width) {
      case 1: return is_signed ? *reinterpret_cast<const std::int8_t*>(p) : *p;
      case 2: return is_signed ? *reinterpret_cast<const std::int16_t*>(p) : *reinterpret_cast<const std::uint16_t*>(p);
      case 4: return is_signed ? *reinterpret_cast<const std::int32_t*>(p) : *reinterpret_cast<const std::uint32_t*>(p);
      default: return *reinterpret_cast<const std::int64_t*>(p);
    }
  }

  static hid_t string_type() {
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    return t;
  }

  static hid_t bool_enum_type() {
    hid_t t = H5Tenum_create(H5T_NATIVE_INT8);
    std::int8_t f = 0, tr = 1;
    H5Tenum_insert(t, "FALSE", &f);
    H5Tenum_insert(t, "TRUE", &tr);
    return t;
  }

  // The number of elements of a dataset, refused when its declared size is far beyond what
  // the file stores (a dataset declared with 2^40 rows but never written takes a few bytes
  // of file; reading it would allocate the declared size). Deflate expands at most ~1032x,
  // so real data never exceeds 1100 x its stored bytes; up to 1 MiB of fill value is fine.
  [[nodiscard]] std::size_t checked_count(hid_t ds, hid_t ftype, hid_t space, const std::string& name) const {
    const hssize_t points = H5Sget_simple_extent_npoints(space);
    if (points < 0) throw DataError("'" + path_ + "': cannot read the extent of dataset '" + name + "'");
    const auto count = static_cast<std::size_t>(points);
    const std::size_t width = std::max<std::size_t>(H5Tget_size(ftype), 1);
    const double declared = static_cast<double>(count) * static_cast<double>(width);
    const double stored = static_cast<double>(H5Dget_storage_size(ds));
    if (declared > 1100.0 * stored + double(1 << 20))
      throw DataError("'" + path_ + "': dataset '" + name + "' declares " + std::to_string(count) + " elements (" +
                      std::to_string(static_cast<long long>(declared)) + " bytes) but the file stores only " +
                      std::to_string(static_cast<long long>(stored)) + " bytes of it");
    return count;
  }

  std::string read_string_object(hid_t obj, hid_t ftype, bool is_attr, const std::string& name) const {
    if (H5Tget_class(ftype) != H5T_STRING) throw DataError("'" + path_ + "': '" + name + "' is not a string");
    // One string only: HDF5 writes every element into the buffer, which holds one.
    {
      Handle space(is_attr ? H5Aget_space(obj) : H5Dget_space(obj), H5Sclose);
      const hssize_t points = H5Sget_simple_extent_npoints(space.get());
      if (points != 1)
        throw DataError("'" + path_ + "': '" + name + "' holds " + std::to_string(points) +
                        " strings; only a single string is supported");
    }
    // The memory type takes the file's character set: HDF5 does not convert ASCII <-> UTF-8,
    // so a fixed cset failed to read every string of the other one ("cannot read").
    const H5T_cset_t cset = H5Tget_cset(ftype);
    if (H5Tis_variable_str(ftype) > 0) {
      Handle mtype(string_type(), H5Tclose);
      if (cset >= 0) H5Tset_cset(mtype.get(), cset);
      char* p = nullptr;
      const herr_t rc = is_attr ? H5Aread(obj, mtype.get(), &p) : H5Dread(obj, mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
      check(rc, "read", name);
      std::string s = p ? p : "";
      if (p) H5free_memory(p);
      return s;
    }
    const std::size_t size = H5Tget_size(ftype);
    std::string s(size, '\0');
    Handle mtype(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mtype.get(), size);
    if (cset >= 0) H5Tset_cset(mtype.get(), cset);
    const herr_t rc = is_attr ? H5Aread(obj, mtype.get(), s.data())
                              : H5Dread(obj, mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data());
    check(rc, "read", name);
    s.resize(std::strlen(s.c_str()));
    return s;
  }

  Handle open_dataset(const std::string& name) const {
    if (!has(name)) throw DataError("'" + path_ + "': missing dataset '" + name + "'");
    Handle ds(H5Dopen2(file_.get(), name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) throw DataError("'" + path_ + "': '" + name + "' is not a dataset");
    return ds;
  }

  Handle open_attribute(const std::string& object, const std::string& key) const {
    if (!has_attribute(object, key))
      throw DataError("'" + path_ + "': missing attribute '" + key + "' on '" + object + "'");
    return Handle(H5Aopen_by_name(file_.get(), object.c_str(), key.c_str(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  }

  Handle create_attribute(const std::string& object, const std::string& key, hid_t type, hid_t space) {
    if (has_attribute(object, key)) H5Adelete_by_name(file_.get(), object.c_str(), key.c_str(), H5P_DEFAULT);
    Handle attr(H5Acreate_by_name(file_.get(), object.c_str(), key.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT,
                                  H5P_DEFAULT),
                H5Aclose);
    if (!attr.valid()) throw IoError("'" + path_ + "': cannot create attribute '" + key + "' on '" + object + "'");
    return attr;
  }

  // An object creation property list without access/modification times: HDF5 stores them in
  // every object header by default, so two writes of the same content differed in bytes.
  [[nodiscard]] Handle untimed_plist(hid_t cls) const {
    Handle p(H5Pcreate(cls), H5Pclose);
    if (!p.valid() || H5Pset_obj_track_times(p.get(), false) < 0)
      throw IoError("'" + path_ + "': cannot set up an HDF5 property list");
    return p;
  }

  void ensure_parent_groups(const std::string& name) {
    std::size_t pos = 0;
    while ((pos = name.find('/', pos + 1)) != std::string::npos) {
      const std::string group = name.substr(0, pos);
      if (H5Lexists(file_.get(), group.c_str(), H5P_DEFAULT) <= 0) {
        const Handle gcpl = untimed_plist(H5P_GROUP_CREATE);
        Handle g(H5Gcreate2(file_.get(), group.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
        if (!g.valid()) throw IoError("'" + path_ + "': cannot create group '" + group + "'");
      }
    }
  }

  void check(herr_t rc, const char* what, const std::string& name) const {
    if (rc < 0) throw IoError("'" + path_ + "': cannot " + std::string(what) + " '" + name + "'");
  }

  std::string path_;
  Handle file_;
};

// Writes an HDF5 file atomically: fill(File&) builds it in memory, then the bytes go to a
// temp file (checked write + fsync) that is renamed over `path`. Any failure leaves `path` as
// it was and names the cause ("No space left on device", "Read-only file system", ...).
template <class Fill>
void write_file(const std::filesystem::path& path, Fill&& fill) {
  AtomicFile out(path);  // checks the directory before the content is built
  std::vector<unsigned char> bytes;
  {
    File f(path, File::Mode::create);
    fill(f);
    bytes = f.image();
  }
  out.write_all(bytes.data(), bytes.size());
  out.commit();
}

}  // namespace otdf::h5
