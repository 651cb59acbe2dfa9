#pragma once
// Checkpoints: a container of named tensors (float/double/integer arrays with a shape) saved
// in one versioned binary file. An RL agent puts every network, every optimizer state, its
// RNG state and its counters into one Checkpoint, so a resumed run is bit-identical.
//
// File layout (little-endian):
//   "OTDFCKPT" | u32 version | u32 reserved(0) | u64 tensor count | u64 body bytes | u32 crc32(body)
//   body = per tensor, sorted by name:
//     u32 name length | name | u8 dtype | u8 rank | i64 dims[rank] | u64 data bytes | data
// Writes go through otdf::AtomicFile (temp file + rename), so a crash never leaves a partial file.
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "otdf/core/eigen.hpp"

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/core/random.hpp"

namespace otdf::nn {

static_assert(std::endian::native == std::endian::little, "checkpoint format assumes little-endian");

enum class DType : std::uint8_t { F32 = 1, F64 = 2, I64 = 3, U64 = 4 };

template <class T>
constexpr DType dtype_of() {
  if constexpr (std::is_same_v<T, float>) return DType::F32;
  else if constexpr (std::is_same_v<T, double>) return DType::F64;
  else if constexpr (std::is_same_v<T, std::int64_t>) return DType::I64;
  else if constexpr (std::is_same_v<T, std::uint64_t>) return DType::U64;
  else static_assert(sizeof(T) == 0, "unsupported checkpoint dtype");
}

inline const char* dtype_name(DType d) {
  switch (d) {
    case DType::F32: return "float32";
    case DType::F64: return "float64";
    case DType::I64: return "int64";
    case DType::U64: return "uint64";
  }
  return "unknown";
}

inline std::size_t dtype_size(DType d) { return d == DType::F32 ? 4 : 8; }

using Shape = std::vector<std::int64_t>;

inline std::string shape_string(const Shape& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

class Checkpoint {
 public:
  static constexpr char magic[8] = {'O', 'T', 'D', 'F', 'C', 'K', 'P', 'T'};
  static constexpr std::uint32_t version = 1;

  struct Tensor {
    DType dtype;
    Shape shape;
    std::vector<unsigned char> bytes;
  };

  // ---- writing ---------------------------------------------------------------------
  template <class T>
  void put(const std::string& name, const T* data, Shape shape) {
    std::size_t n = 1;
    for (auto d : shape) {
      detail::require(d >= 0, "checkpoint tensor '" + name + "': negative dimension");
      n *= static_cast<std::size_t>(d);
    }
    Tensor t{dtype_of<T>(), std::move(shape), std::vector<unsigned char>(n * sizeof(T))};
    if (n) std::memcpy(t.bytes.data(), data, n * sizeof(T));
    tensors_[name] = std::move(t);
  }
  // A dense Eigen object, stored as [rows, cols] in row-major element order.
  template <class Derived>
  void put(const std::string& name, const Eigen::DenseBase<Derived>& m) {
    using S = typename Derived::Scalar;
    Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = m;
    put(name, rm.data(), Shape{rm.rows(), rm.cols()});
  }
  template <class T>
  void put_scalar(const std::string& name, T value) { put(name, &value, Shape{}); }

  void put_rng(const std::string& name, const Rng& rng) {
    const auto st = rng.state();
    std::uint64_t w[6] = {st.s[0], st.s[1], st.s[2], st.s[3], std::bit_cast<std::uint64_t>(st.spare),
                          st.has_spare ? 1ULL : 0ULL};
    put(name, w, Shape{6});
  }

  // ---- reading ---------------------------------------------------------------------
  [[nodiscard]] bool contains(const std::string& name) const { return tensors_.count(name) != 0; }
  [[nodiscard]] std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [k, v] : tensors_) out.push_back(k);
    return out;
  }
  // "checkpoint 'FILE': ", the start of every error message about this checkpoint.
  [[nodiscard]] std::string where() const {
    return source_.empty() ? std::string("checkpoint: ") : "checkpoint '" + source_ + "': ";
  }
  [[nodiscard]] const Tensor& tensor(const std::string& name) const {
    auto it = tensors_.find(name);
    if (it == tensors_.end()) throw DataError(where() + "no tensor '" + name + "'");
    return it->second;
  }

  // Tensor `name` with element type T and shape `expected`, else a DataError naming both.
  template <class T>
  const Tensor& require(const std::string& name, const Shape& expected) const {
    const Tensor& t = tensor(name);
    if (t.dtype != dtype_of<T>())
      throw DataError(where() + "tensor '" + name + "': expected dtype " + dtype_name(dtype_of<T>()) +
                      ", found " + dtype_name(t.dtype));
    if (t.shape != expected)
      throw DataError(where() + "tensor '" + name + "': expected shape " + shape_string(expected) +
                      ", found " + shape_string(t.shape));
    return t;
  }
  // Copies tensor `name` into `out`, which must hold exactly `expected` elements.
  template <class T>
  void get(const std::string& name, T* out, const Shape& expected) const {
    const Tensor& t = require<T>(name, expected);
    if (!t.bytes.empty()) std::memcpy(out, t.bytes.data(), t.bytes.size());
  }
  // Into a row-major Eigen object whose current shape is the expected one.
  template <class Derived>
  void get(const std::string& name, Eigen::PlainObjectBase<Derived>& m) const {
    using S = typename Derived::Scalar;
    Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm(m.rows(), m.cols());
    get(name, rm.data(), Shape{m.rows(), m.cols()});
    m = rm;
  }
  template <class T>
  [[nodiscard]] T get_scalar(const std::string& name) const {
    T v{};
    get(name, &v, Shape{});
    return v;
  }
  void get_rng(const std::string& name, Rng& rng) const {
    std::uint64_t w[6];
    get(name, w, Shape{6});
    Rng::State st{{w[0], w[1], w[2], w[3]}, std::bit_cast<double>(w[4]), w[5] != 0};
    rng.set_state(st);
  }

  // ---- files -----------------------------------------------------------------------
  void save(const std::filesystem::path& path) const {
    const std::vector<unsigned char> body = serialize_body();
    std::vector<unsigned char> file;
    file.reserve(header_bytes + body.size());
    file.insert(file.end(), magic, magic + 8);
    append(file, version);
    append(file, std::uint32_t{0});
    append(file, static_cast<std::uint64_t>(tensors_.size()));
    append(file, static_cast<std::uint64_t>(body.size()));
    append(file, crc32(body.data(), body.size()));
    file.insert(file.end(), body.begin(), body.end());

    AtomicFile out(path);
    out.write_all(file.data(), file.size());
    out.commit();
  }

  static Checkpoint load(const std::filesystem::path& path) {
    if (std::filesystem::is_directory(path)) throw IoError("cannot open checkpoint '" + path.string() + "': it is a directory");
    std::ifstream f(path, std::ios::binary);
    if (!f) throw IoError("cannot open checkpoint '" + path.string() + "'");
    std::vector<unsigned char> file((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const std::string at = "checkpoint '" + path.string() + "': ";
    if (file.size() < 8 || std::memcmp(file.data(), magic, 8) != 0) {
      // (an empty file has no data pointer to compare: memcmp on null is undefined)
      if (file.size() < 8 && (file.empty() || std::memcmp(file.data(), magic, file.size()) == 0))
        throw IoError(at + "truncated header (" + std::to_string(file.size()) + " bytes)");
      throw IoError(at + "bad magic (not an otdf checkpoint)");
    }
    if (file.size() < header_bytes)
      throw IoError(at + "truncated header (" + std::to_string(file.size()) + " bytes)");
    std::size_t pos = 8;
    const auto ver = read<std::uint32_t>(file, pos);
    if (ver != version)
      throw IoError(at + "unsupported version " + std::to_string(ver) + " (expected " +
                    std::to_string(version) + ")");
    (void)read<std::uint32_t>(file, pos);
    const auto count = read<std::uint64_t>(file, pos);
    const auto body_bytes = read<std::uint64_t>(file, pos);
    const auto crc = read<std::uint32_t>(file, pos);
    if (file.size() - header_bytes < body_bytes)
      throw IoError(at + "truncated body: expected " + std::to_string(body_bytes) + " bytes, found " +
                    std::to_string(file.size() - header_bytes));
    if (file.size() - header_bytes > body_bytes)
      throw IoError(at + "trailing bytes after the body");
    if (crc32(file.data() + header_bytes, body_bytes) != crc) throw IoError(at + "checksum mismatch");
    Checkpoint c;
    c.source_ = path.string();
    c.parse_body(file, header_bytes, count, at);
    return c;
  }

 private:
  static constexpr std::size_t header_bytes = 8 + 4 + 4 + 8 + 8 + 4;

  template <class V>
  static void append(std::vector<unsigned char>& out, V v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    out.insert(out.end(), p, p + sizeof(V));
  }
  template <class V>
  static V read(const std::vector<unsigned char>& in, std::size_t& pos) {
    V v;
    std::memcpy(&v, in.data() + pos, sizeof(V));
    pos += sizeof(V);
    return v;
  }

  [[nodiscard]] std::vector<unsigned char> serialize_body() const {
    std::vector<unsigned char> body;
    for (const auto& [name, t] : tensors_) {
      append(body, static_cast<std::uint32_t>(name.size()));
      body.insert(body.end(), name.begin(), name.end());
      append(body, static_cast<std::uint8_t>(t.dtype));
      append(body, static_cast<std::uint8_t>(t.shape.size()));
      for (auto d : t.shape) append(body, d);
      append(body, static_cast<std::uint64_t>(t.bytes.size()));
      body.insert(body.end(), t.bytes.begin(), t.bytes.end());
    }
    return body;
  }

  // The checksum already matched, so a failure here means a writer bug or a forged file;
  // every read is still bounds-checked.
  void parse_body(const std::vector<unsigned char>& file, std::size_t pos, std::uint64_t count,
                  const std::string& at) {
    const std::size_t end = file.size();
    auto need = [&](std::size_t n) {
      if (end - pos < n) throw IoError(at + "truncated tensor record");
    };
    for (std::uint64_t i = 0; i < count; ++i) {
      need(4);
      const auto len = read<std::uint32_t>(file, pos);
      need(std::size_t{len} + 2);  // in size_t: len + 2 in 32 bits wraps for len near 2^32
      std::string name(reinterpret_cast<const char*>(file.data() + pos), len);
      pos += len;
      Tensor t;
      const auto code = read<std::uint8_t>(file, pos);
      if (code < 1 || code > 4) throw IoError(at + "tensor '" + name + "': unknown dtype " + std::to_string(code));
      t.dtype = static_cast<DType>(code);
      const auto rank = read<std::uint8_t>(file, pos);
      need(8u * rank + 8);
      std::size_t n = 1;
      bool zero = false, wraps = false;
      for (unsigned r = 0; r < rank; ++r) {
        t.shape.push_back(read<std::int64_t>(file, pos));
        if (t.shape.back() < 0) throw IoError(at + "tensor '" + name + "': negative dimension");
        zero |= t.shape.back() == 0;
        wraps |= __builtin_mul_overflow(n, static_cast<std::size_t>(t.shape.back()), &n);
      }
      wraps |= __builtin_mul_overflow(n, dtype_size(t.dtype), &n);
      if (zero) n = 0;
      // A shape whose byte count wraps (or exceeds the file) would otherwise "match" a
      // smaller data size.
      if (!zero && (wraps || n > end))
        throw IoError(at + "tensor '" + name + "': shape " + shape_string(t.shape) + " needs more bytes than the file holds");
      const auto nbytes = read<std::uint64_t>(file, pos);
      if (nbytes != n)
        throw IoError(at + "tensor '" + name + "': data size does not match shape " + shape_string(t.shape));
      need(nbytes);
      t.bytes.assign(file.begin() + static_cast<std::ptrdiff_t>(pos),
                     file.begin() + static_cast<std::ptrdiff_t>(pos + nbytes));
      pos += nbytes;
      tensors_[name] = std::move(t);
    }
    if (pos != end) throw IoError(at + "body longer than its " + std::to_string(count) + " tensors");
  }

  std::map<std::string, Tensor> tensors_;
  std::string source_;
};

// Objects that list their checkpointed state once: obj.visit_state(f) calls f(".suffix",
// part) for every part, where a part has save(ck, key) / load(ck, key) or is an arithmetic
// scalar (integers are stored as int64). One list serves saving and loading, so the two
// cannot drift apart.
template <class Obj>
void save_state(Obj& obj, Checkpoint& ck, const std::string& prefix) {
  obj.visit_state([&](const char* suffix, auto& part) {
    using P = std::remove_cvref_t<decltype(part)>;
    if constexpr (std::is_integral_v<P>)
      ck.put_scalar(prefix + suffix, static_cast<std::int64_t>(part));
    else if constexpr (std::is_floating_point_v<P>)
      ck.put_scalar(prefix + suffix, part);
    else
      part.save(ck, prefix + suffix);
  });
}
template <class Obj>
void load_state(Obj& obj, const Checkpoint& ck, const std::string& prefix) {
  obj.visit_state([&](const char* suffix, auto& part) {
    using P = std::remove_cvref_t<decltype(part)>;
    if constexpr (std::is_integral_v<P>)
      part = static_cast<P>(ck.get_scalar<std::int64_t>(prefix + suffix));
    else if constexpr (std::is_floating_point_v<P>)
      part = ck.get_scalar<P>(prefix + suffix);
    else
      part.load(ck, prefix + suffix);
  });
}

// Base for classes whose state is listed in visit_state(f): provides save/load (CRTP).
template <class Derived>
struct StateCheckpoint {
  void save(Checkpoint& ck, const std::string& prefix) { save_state(static_cast<Derived&>(*this), ck, prefix); }
  void load(const Checkpoint& ck, const std::string& prefix) { load_state(static_cast<Derived&>(*this), ck, prefix); }
};

}  // namespace otdf::nn
