#pragma once
// Well-formed UTF-8, one sequence at a time (no overlong forms, surrogates or code points past
// U+10FFFF): the config reader refuses other text, the SVG writer replaces it.
#include <cstddef>
#include <cstdint>
#include <string>

namespace otdf {

struct Utf8Sequence {
  std::size_t length = 0;  // bytes of the valid sequence starting at the position; 0 = invalid there
  std::uint32_t code_point = 0;
};

inline Utf8Sequence utf8_sequence_at(const std::string& s, std::size_t i) {
  const auto c = static_cast<unsigned char>(s[i]);
  std::size_t len = 0;
  std::uint32_t cp = 0;
  if (c < 0x80) len = 1, cp = c;
  else if ((c & 0xE0) == 0xC0) len = 2, cp = c & 0x1Fu;
  else if ((c & 0xF0) == 0xE0) len = 3, cp = c & 0x0Fu;
  else if ((c & 0xF8) == 0xF0) len = 4, cp = c & 0x07u;
  else return {};
  if (i + len > s.size()) return {};
  for (std::size_t k = 1; k < len; ++k) {
    const auto d = static_cast<unsigned char>(s[i + k]);
    if ((d & 0xC0) != 0x80) return {};
    cp = (cp << 6) | (d & 0x3Fu);
  }
  static constexpr std::uint32_t min_cp[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < min_cp[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return {};
  return {len, cp};
}

inline bool is_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto seq = utf8_sequence_at(s, i);
    if (seq.length == 0) return false;
    i += seq.length;
  }
  return true;
}

}  // namespace otdf
