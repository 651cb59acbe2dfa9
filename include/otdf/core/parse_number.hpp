#pragma once
// Doubles to and from text. parse_whole_double: a whole string as a double ("1e6", "0.25",
// "nan"), nullopt when any character is left over or nothing parses (the run-config reader,
// the cost-scale option). shortest_text: the shortest text that reads back as the same double.
#include <charconv>
#include <cstddef>
#include <exception>
#include <optional>
#include <string>

namespace otdf {

inline std::optional<double> parse_whole_double(const std::string& s) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used == 0 || used != s.size()) return std::nullopt;
  return v;
}

// 0.0003 rather than 0.000300, 1e-07 rather than 0.000000 (std::to_string's fixed 6 decimals).
inline std::string shortest_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace otdf
