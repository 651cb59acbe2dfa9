#pragma once
// A whole string as a double ("1e6", "0.25", "nan"): nullopt when any character is left over
// or nothing parses. Shared by the run-config reader and the cost-scale option.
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

}  // namespace otdf
