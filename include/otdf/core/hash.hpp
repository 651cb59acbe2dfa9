#pragma once
// Content hashes that tie derived files (scores, checkpoints) to the data they came from.
// 64-bit FNV-1a over raw bytes, printed as 16 hex digits; CRC-32 for checkpoint bodies.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

namespace otdf {

class Fnv1a64 {
 public:
  void update(const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) {
      h_ ^= p[i];
      h_ *= 0x100000001B3ULL;
    }
  }
  template <class T>
  void update_value(const T& v) { update(&v, sizeof(T)); }
  [[nodiscard]] std::uint64_t value() const { return h_; }
  [[nodiscard]] std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  std::uint64_t h_ = 0xCBF29CE484222325ULL;
};

// A 64-bit fingerprint of a large byte stream at memory speed, for checking that processes
// hold the same data (not a file hash: those are FNV-1a above). FNV-style over 64-bit words in
// 4 interleaved lanes (a byte-wise FNV chain runs at ~1 GB/s); the value depends only on the
// bytes in order, not on how they were split into update() calls.
class Fingerprint64 {
 public:
  void update(const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    total_ += bytes;
    if (used_ > 0) {  // complete the pending block first
      const std::size_t take = std::min(bytes, sizeof buf_ - used_);
      std::memcpy(buf_ + used_, p, take);
      used_ += take;
      p += take;
      bytes -= take;
      if (used_ < sizeof buf_) return;
      block(buf_);
      used_ = 0;
    }
    for (; bytes >= sizeof buf_; p += sizeof buf_, bytes -= sizeof buf_) block(p);
    std::memcpy(buf_, p, bytes);
    used_ = bytes;
  }
  [[nodiscard]] std::uint64_t value() const {
    Fnv1a64 h;
    h.update(lane_, sizeof lane_);
    h.update(buf_, used_);
    h.update_value(total_);
    return h.value();
  }

 private:
  void block(const unsigned char* p) {
    for (int k = 0; k < 4; ++k) {
      std::uint64_t w;
      std::memcpy(&w, p + 8 * k, 8);
      lane_[k] = (lane_[k] ^ w) * 0x100000001B3ULL;
    }
  }
  std::uint64_t lane_[4] = {0xCBF29CE484222325ULL, 0x84222325CBF29CE4ULL, 0x9E3779B97F4A7C15ULL, 0xC2B2AE3D27D4EB4FULL};
  unsigned char buf_[32] = {};
  std::size_t used_ = 0;
  std::uint64_t total_ = 0;
};

namespace detail {
inline const std::array<std::uint32_t, 256>& crc32_table() {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}
}  // namespace detail

inline std::uint32_t crc32(const void* data, std::size_t bytes, std::uint32_t crc = 0) {
  const auto& t = detail::crc32_table();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < bytes; ++i) crc = t[(crc ^ p[i]) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

}  // namespace otdf
