#pragma once
// NumPy array files: .npy (one array) and .npz (a zip archive of .npy members, as written by
// numpy.save / numpy.savez (stored) / numpy.savez_compressed (deflate)). Read: little-endian
// or single-byte float, signed/unsigned integer and bool arrays in C or Fortran order (2-D at
// most for Fortran), and 'U' strings (text attributes); members stored or deflated, CRC-checked.
// Written: C-order float64 / float32 / int64 / 'U' arrays, members stored or deflated (zlib),
// through AtomicFile. Every error names the file and the array key.
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"

namespace otdf::data::npy {

// One array: raw little-endian element bytes in C order.
struct Array {
  char kind = 'f';             // 'f' float, 'i' signed, 'u' unsigned, 'b' bool, 'U' UCS-4 text
  std::size_t item_size = 8;   // bytes per element
  std::vector<std::size_t> shape;
  std::string bytes;

  [[nodiscard]] std::size_t size() const {
    std::size_t n = 1;
    for (auto d : shape) n *= d;
    return n;
  }
  [[nodiscard]] std::string dtype() const { return std::string(1, kind) + std::to_string(item_size); }

  // The values converted to T (floats, integers and bools convert; text does not).
  template <class T>
  [[nodiscard]] std::vector<T> values(const std::string& where) const {
    if (kind == 'U') throw DataError(where + " holds text (dtype " + dtype() + "), not numbers");
    std::vector<T> out(size());
    const char* p = bytes.data();
    for (std::size_t i = 0; i < out.size(); ++i, p += item_size) {
      const double x = element(p);
      if constexpr (std::is_integral_v<T>) {  // NaN or out of range would be undefined as T
        using L = std::numeric_limits<T>;  // [lowest, 2^digits): exactly T's range in double
        if (!(x == std::floor(x) && x >= static_cast<double>(L::lowest()) && x < std::ldexp(1.0, L::digits)))
          throw DataError(where + " element " + std::to_string(i) + " is not an integer of the expected range");
      }
      out[i] = static_cast<T>(x);
    }
    return out;
  }

  // Elements of an integer array ('i' or 'u') exactly, without passing through double; a 'u'
  // element above INT64_MAX is an error naming `where`.
  [[nodiscard]] std::vector<std::int64_t> integers(const std::string& where) const {
    if (kind != 'i' && kind != 'u') throw DataError(where + " is not an integer array (dtype " + dtype() + ")");
    std::vector<std::int64_t> out(size());
    const char* p = bytes.data();
    for (std::size_t i = 0; i < out.size(); ++i, p += item_size) {
      if (kind == 'u' && item_size == 8) {
        std::uint64_t u;
        std::memcpy(&u, p, sizeof u);
        if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
          throw DataError(where + " element " + std::to_string(i) + " (" + std::to_string(u) + ") exceeds int64");
        out[i] = static_cast<std::int64_t>(u);
      } else if (item_size == 8) {
        std::memcpy(&out[i], p, sizeof out[i]);
      } else {
        out[i] = static_cast<std::int64_t>(element(p));  // narrower integers are exact in double
      }
    }
    return out;
  }

  // A 'U' array of one element as ASCII text (hashes, names).
  [[nodiscard]] std::string text(const std::string& where) const {
    if (kind != 'U' || size() != 1) throw DataError(where + " must be one text value, found dtype " + dtype());
    std::string s;
    for (std::size_t i = 0; i + 4 <= bytes.size(); i += 4) {
      std::uint32_t c;
      std::memcpy(&c, bytes.data() + i, 4);
      if (c == 0) break;
      if (c > 127) throw DataError(where + " holds non-ASCII text");
      s.push_back(static_cast<char>(c));
    }
    return s;
  }

 private:
  [[nodiscard]] double element(const char* p) const {
    auto get = [p](auto zero) {
      decltype(zero) v;
      std::memcpy(&v, p, sizeof v);
      return static_cast<double>(v);
    };
    switch (kind) {
      case 'f': return item_size == 4 ? get(float{}) : get(double{});
      case 'b': return *p != 0 ? 1.0 : 0.0;
      case 'i':
        switch (item_size) {
          case 1: return get(std::int8_t{});
          case 2: return get(std::int16_t{});
          case 4: return get(std::int32_t{});
          default: return get(std::int64_t{});
        }
      default:
        switch (item_size) {
          case 1: return get(std::uint8_t{});
          case 2: return get(std::uint16_t{});
          case 4: return get(std::uint32_t{});
          default: return get(std::uint64_t{});
        }
    }
  }
};

// Arrays built from values (what the writers take).
template <class T>
Array make_array(const T* values, std::vector<std::size_t> shape) {
  static_assert(std::is_arithmetic_v<T>);
  Array a;
  a.kind = std::is_floating_point_v<T> ? 'f' : (std::is_signed_v<T> ? 'i' : 'u');
  a.item_size = sizeof(T);
  a.shape = std::move(shape);
  a.bytes.assign(reinterpret_cast<const char*>(values), a.size() * sizeof(T));
  return a;
}
inline Array make_text(const std::string& s) {
  Array a;
  a.kind = 'U';
  a.item_size = 4 * std::max<std::size_t>(s.size(), 1);
  a.bytes.assign(a.item_size, '\0');
  for (std::size_t i = 0; i < s.size(); ++i) a.bytes[4 * i] = s[i];
  return a;  // shape {} = a 0-d array, as numpy.array("text")
}

namespace detail {

inline std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The value text of 'key' in the header dict ("{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }").
inline std::string header_value(const std::string& h, const std::string& key, const std::string& where) {
  const auto k = h.find("'" + key + "'");
  if (k == std::string::npos) throw DataError(where + ": .npy header has no '" + key + "'");
  auto p = h.find(':', k);
  if (p == std::string::npos) throw DataError(where + ": malformed .npy header");
  ++p;
  while (p < h.size() && h[p] == ' ') ++p;
  if (p < h.size() && h[p] == '(') {
    const auto e = h.find(')', p);
    if (e == std::string::npos) throw DataError(where + ": malformed .npy shape");
    return h.substr(p, e - p + 1);
  }
  if (p < h.size() && (h[p] == '\'' || h[p] == '"')) {
    const auto e = h.find(h[p], p + 1);
    if (e == std::string::npos) throw DataError(where + ": malformed .npy header");
    return h.substr(p + 1, e - p - 1);
  }
  auto e = p;
  while (e < h.size() && h[e] != ',' && h[e] != '}') ++e;
  return h.substr(p, e - p);
}

inline std::vector<std::size_t> parse_shape(const std::string& s, const std::string& where) {
  if (s.size() < 2 || s.front() != '(' || s.back() != ')')
    throw DataError(where + ": malformed .npy shape '" + s + "' (numpy writes a tuple, e.g. (3, 4))");
  std::vector<std::size_t> shape;
  std::size_t i = 1;  // after '('
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == ',')) ++i;
    if (i >= s.size() || s[i] == ')') break;
    std::size_t v = 0, digits = 0;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') {
      if (v > (SIZE_MAX - 9) / 10) throw DataError(where + ": .npy shape " + s + " is too large");
      v = v * 10 + static_cast<std::size_t>(s[i++] - '0');
      ++digits;
    }
    if (digits == 0) throw DataError(where + ": malformed .npy shape " + s);
    shape.push_back(v);
  }
  return shape;
}

// Reverses the axes of a Fortran-order array of at most two dimensions into C order.
inline void fortran_to_c(Array& a, const std::string& where) {
  if (a.shape.size() <= 1) return;
  if (a.shape.size() > 2) throw DataError(where + ": Fortran-order arrays of more than 2 dimensions are not supported");
  const std::size_t r = a.shape[0], c = a.shape[1], w = a.item_size;
  std::string out(a.bytes.size(), '\0');
  for (std::size_t i = 0; i < r; ++i)
    for (std::size_t j = 0; j < c; ++j) std::memcpy(&out[(i * c + j) * w], &a.bytes[(j * r + i) * w], w);
  a.bytes = std::move(out);
}

}  // namespace detail

// Parses the bytes of a .npy file; `where` names it in errors ("'x.npz': array 'cost'").
inline Array parse(std::string_view b, const std::string& where) {
  if (b.size() < 10 || b.substr(0, 6) != std::string_view("\x93NUMPY", 6))
    throw DataError(where + ": not a .npy array (no \\x93NUMPY magic)");
  const auto major = static_cast<unsigned char>(b[6]);
  if (major < 1 || major > 3) throw DataError(where + ": unsupported .npy version " + std::to_string(major));
  std::size_t header_len = 0, start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(b[8]) | (static_cast<std::size_t>(static_cast<unsigned char>(b[9])) << 8);
    start = 10;
  } else {
    if (b.size() < 12) throw DataError(where + ": truncated .npy header");
    for (int k = 3; k >= 0; --k) header_len = (header_len << 8) | static_cast<unsigned char>(b[8 + k]);
    start = 12;
  }
  if (start + header_len > b.size()) throw DataError(where + ": truncated .npy header");
  const std::string h(b.substr(start, header_len));
  const std::string descr = detail::header_value(h, "descr", where);
  const std::string fortran = detail::header_value(h, "fortran_order", where);
  Array a;
  a.shape = detail::parse_shape(detail::header_value(h, "shape", where), where);
  if (descr.size() < 3 || (descr[0] != '<' && descr[0] != '|' && descr[0] != '='))
    throw DataError(where + ": unsupported dtype '" + descr + "' (little-endian numbers, bools or 'U' text only)");
  a.kind = descr[1];
  const std::size_t count = std::strtoul(descr.c_str() + 2, nullptr, 10);
  a.item_size = a.kind == 'U' ? 4 * count : count;
  const bool ok_size = (a.kind == 'f' && (count == 4 || count == 8)) || (a.kind == 'b' && count == 1) ||
                       ((a.kind == 'i' || a.kind == 'u') && (count == 1 || count == 2 || count == 4 || count == 8)) ||
                       (a.kind == 'U' && count >= 1 && count <= (std::size_t{1} << 20));
  if (!ok_size) throw DataError(where + ": unsupported dtype '" + descr + "'");
  std::size_t n = 1;
  for (auto d : a.shape) {
    if (d != 0 && n > SIZE_MAX / d) throw DataError(where + ": .npy shape is too large");
    n *= d;
  }
  if (n > SIZE_MAX / a.item_size) throw DataError(where + ": .npy shape is too large");
  const std::size_t data_bytes = n * a.item_size;
  const std::size_t avail = b.size() - start - header_len;
  if (avail < data_bytes)
    throw DataError(where + ": truncated .npy data (" + std::to_string(avail) + " bytes, shape needs " +
                    std::to_string(data_bytes) + ")");
  a.bytes.assign(b.data() + start + header_len, data_bytes);
  if (fortran == "True") detail::fortran_to_c(a, where);
  else if (fortran != "False") throw DataError(where + ": malformed .npy fortran_order '" + fortran + "'");
  return a;
}

// The bytes of a .npy (version 1.0) file holding `a`.
inline std::string serialize(const Array& a) {
  std::string shape = "(";
  for (std::size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ", ";
  if (a.shape.size() > 1) shape.resize(shape.size() - 2);
  else if (a.shape.size() == 1) shape.resize(shape.size() - 1);
  shape += ")";
  const std::string descr = std::string(a.kind == 'b' || a.item_size == 1 ? "|" : "<") + a.kind +
                            std::to_string(a.kind == 'U' ? a.item_size / 4 : a.item_size);
  std::string h = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  const std::size_t total = 10 + h.size() + 1;  // numpy pads magic + length + header to 64 bytes
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(h.size() & 0xff));
  out.push_back(static_cast<char>(h.size() >> 8));
  return out + h + a.bytes;
}

inline Array load_npy(const std::filesystem::path& path) {
  return parse(detail::read_all(path), "'" + path.string() + "'");
}
inline void save_npy(const Array& a, const std::filesystem::path& path) {
  write_file_atomically(path, serialize(a));
}

// ---- .npz ------------------------------------------------------------------------------------
using Archive = std::map<std::string, Array>;  // key = member name without ".npy"

namespace detail {

// [at, at + len) lies inside a buffer of `size` bytes (without overflow: offsets come from the file).
inline bool fits(std::uint64_t at, std::uint64_t len, std::size_t size) { return at <= size && len <= size - at; }

inline std::uint32_t u32(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(k)]);
  return v;
}
inline std::uint16_t u16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8));
}
inline std::uint64_t u64(std::string_view b, std::size_t at) {
  return u32(b, at) | (static_cast<std::uint64_t>(u32(b, at + 4)) << 32);
}
inline void put16(std::string& s, std::uint32_t v) {
  s.push_back(static_cast<char>(v & 0xff));
  s.push_back(static_cast<char>((v >> 8) & 0xff));
}
inline void put32(std::string& s, std::uint32_t v) {
  put16(s, v & 0xffff);
  put16(s, v >> 16);
}

inline std::string inflate_raw(std::string_view in, std::size_t out_size, const std::string& where) {
  std::string out(out_size, '\0');
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) throw Error(where + ": zlib inflateInit2 failed");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = ::inflate(&z, Z_FINISH);
  const std::size_t produced = z.total_out;
  ::inflateEnd(&z);
  if (rc != Z_STREAM_END || produced != out_size)
    throw DataError(where + ": corrupt deflate data (zlib status " + std::to_string(rc) + ")");
  return out;
}

inline std::string deflate_raw(const std::string& in, const std::string& where) {
  z_stream z{};
  if (deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw Error(where + ": zlib deflateInit2 failed");
  std::string out(::deflateBound(&z, static_cast<uLong>(in.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = ::deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  ::deflateEnd(&z);
  if (rc != Z_STREAM_END) throw Error(where + ": zlib deflate failed (status " + std::to_string(rc) + ")");
  return out;
}

inline std::uint32_t crc(std::string_view s) {
  return static_cast<std::uint32_t>(::crc32(0L, reinterpret_cast<const Bytef*>(s.data()), static_cast<uInt>(s.size())));
}

}  // namespace detail

// Reads every member of a .npz archive (zip central directory, zip64 sizes included).
inline Archive load_npz(const std::filesystem::path& path) {
  using namespace detail;
  const std::string file = "'" + path.string() + "'";
  const std::string buf = read_all(path);
  const std::string_view b(buf);
  if (b.size() < 22) throw DataError(file + ": not a .npz archive (too short for a zip file)");
  std::size_t eocd = std::string_view::npos;
  for (std::size_t i = b.size() - 22 + 1; i-- > 0 && b.size() - i <= 22 + 65535;)
    if (u32(b, i) == 0x06054b50) {
      eocd = i;
      break;
    }
  if (eocd == std::string_view::npos) throw DataError(file + ": not a .npz archive (no zip end-of-directory record)");
  std::uint64_t entries = u16(b, eocd + 10), cd_offset = u32(b, eocd + 16);
  if ((entries == 0xffff || cd_offset == 0xffffffffu) && eocd >= 20 && u32(b, eocd - 20) == 0x07064b50) {
    const std::uint64_t z64 = u64(b, eocd - 20 + 8);
    if (!fits(z64, 56, b.size()) || u32(b, z64) != 0x06064b50) throw DataError(file + ": corrupt zip64 end-of-directory record");
    entries = u64(b, z64 + 32);
    cd_offset = u64(b, z64 + 48);
  }
  Archive out;
  std::uint64_t p = cd_offset;
  for (std::uint64_t e = 0; e < entries; ++e) {
    if (!fits(p, 46, b.size()) || u32(b, p) != 0x02014b50) throw DataError(file + ": corrupt zip central directory");
    const std::uint16_t method = u16(b, p + 10);
    const std::uint32_t crc_expected = u32(b, p + 16);
    std::uint64_t csize = u32(b, p + 20), usize = u32(b, p + 24), local = u32(b, p + 42);
    const std::size_t name_len = u16(b, p + 28), extra_len = u16(b, p + 30), comment_len = u16(b, p + 32);
    if (!fits(p + 46, name_len + extra_len, b.size())) throw DataError(file + ": corrupt zip central directory");
    const std::string name(b.substr(p + 46, name_len));
    // zip64 extra field (id 1): the 0xffffffff fields follow in order usize, csize, offset.
    const std::uint64_t extra_end = p + 46 + name_len + extra_len;
    for (std::uint64_t x = p + 46 + name_len; x + 4 <= extra_end;) {
      const std::uint16_t id = u16(b, x), len = u16(b, x + 2);
      if (x + 4 + len > extra_end) throw DataError(file + ": corrupt zip extra field of '" + name + "'");
      std::uint64_t q = x + 4;
      if (id == 1) {
        if (usize == 0xffffffffu && q + 8 <= x + 4 + len) usize = u64(b, q), q += 8;
        if (csize == 0xffffffffu && q + 8 <= x + 4 + len) csize = u64(b, q), q += 8;
        if (local == 0xffffffffu && q + 8 <= x + 4 + len) local = u64(b, q);
      }
      x += 4 + len;
    }
    p += 46 + name_len + extra_len + comment_len;
    const std::string key = name.ends_with(".npy") ? name.substr(0, name.size() - 4) : name;
    const std::string where = file + ": array '" + key + "'";
    if (!fits(local, 30, b.size()) || u32(b, local) != 0x04034b50) throw DataError(where + ": corrupt zip local header");
    const std::uint64_t data = local + 30 + u16(b, local + 26) + u16(b, local + 28);
    if (!fits(data, csize, b.size())) throw DataError(where + ": truncated member");
    // Deflate expands at most ~1032:1: a larger stated size is corrupt, not a reason to allocate it.
    if ((method == 0 && usize != csize) || usize > 1032 * csize + 1024)
      throw DataError(where + ": member sizes do not match (corrupt archive)");
    std::string raw;
    if (method == 0) raw.assign(b.substr(data, csize));
    else if (method == 8) raw = inflate_raw(b.substr(data, csize), usize, where);
    else throw DataError(where + ": unsupported zip compression method " + std::to_string(method));
    if (raw.size() != usize || crc(raw) != crc_expected) throw DataError(where + ": CRC or size mismatch (corrupt archive)");
    out[key] = parse(raw, where);
  }
  return out;
}

// Writes an archive numpy.load reads (members stored, or deflated when `compress`).
inline void save_npz(const Archive& arrays, const std::filesystem::path& path, bool compress = false) {
  using namespace detail;
  std::string body, directory;
  for (const auto& [key, a] : arrays) {
    const std::string name = key + ".npy", where = "'" + path.string() + "': array '" + key + "'";
    const std::string raw = serialize(a);
    const std::string stored = compress ? deflate_raw(raw, where) : raw;
    if (raw.size() >= 0xffffffffu || body.size() + stored.size() >= 0xffffffffu)
      throw InvalidArgument(where + ": .npz members and archives of 4 GiB or more are not supported; use HDF5");
    const std::uint32_t sum = crc(raw), offset = static_cast<std::uint32_t>(body.size());
    auto common = [&](std::string& s) {
      put16(s, compress ? 8 : 0);  // method
      put16(s, 0);                 // time
      put16(s, 0x21);              // date 1980-01-01
      put32(s, sum);
      put32(s, static_cast<std::uint32_t>(stored.size()));
      put32(s, static_cast<std::uint32_t>(raw.size()));
      put16(s, static_cast<std::uint32_t>(name.size()));
      put16(s, 0);  // extra length
    };
    put32(body, 0x04034b50);
    put16(body, 20);  // version needed
    put16(body, 0);   // flags
    common(body);
    body += name;
    body += stored;
    put32(directory, 0x02014b50);
    put16(directory, 20);  // version made by
    put16(directory, 20);
    put16(directory, 0);
    common(directory);
    put16(directory, 0);  // comment length
    put16(directory, 0);  // disk
    put16(directory, 0);  // internal attributes
    put32(directory, 0);  // external attributes
    put32(directory, offset);
    directory += name;
  }
  std::string end;
  put32(end, 0x06054b50);
  put16(end, 0);
  put16(end, 0);
  put16(end, static_cast<std::uint32_t>(arrays.size()));
  put16(end, static_cast<std::uint32_t>(arrays.size()));
  put32(end, static_cast<std::uint32_t>(directory.size()));
  put32(end, static_cast<std::uint32_t>(body.size()));
  put16(end, 0);
  write_file_atomically(path, body + directory + end);
}

// The extension decides the format of array files a user passes.
inline bool is_npy(const std::filesystem::path& p) { return p.extension() == ".npy"; }
inline bool is_npz(const std::filesystem::path& p) { return p.extension() == ".npz"; }

// A member of an archive, or an error naming the file, the key and the keys it has.
inline const Array& member(const Archive& a, const std::string& key, const std::filesystem::path& path) {
  const auto it = a.find(key);
  if (it != a.end()) return it->second;
  std::string keys;
  for (const auto& [k, v] : a) keys += (keys.empty() ? "" : ", ") + k;
  throw DataError("'" + path.string() + "': no array '" + key + "' (the archive has: " + (keys.empty() ? "none" : keys) + ")");
}

}  // namespace otdf::data::npy
