#pragma once
// One name table per enum, from which parsing, printing, CLI choices and config validation
// all derive, so a value's spelling exists in exactly one place.
//
//   enum class Color { red, green };
//   template <> struct otdf::EnumNames<Color> {
//     static constexpr const char* parameter = "color";      // named in error messages
//     static constexpr std::array<EnumName<Color>, 3> names{{
//         {Color::red, "red"}, {Color::green, "green"}, {Color::green, "lime"}}};  // first = canonical
//   };
//   parse_enum<Color>("lime") == Color::green;  to_string(Color::red) == "red"
#include <array>
#include <concepts>
#include <cstddef>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "otdf/core/error.hpp"

namespace otdf {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

// Specialize with `parameter` (what the value is called in messages) and `names`.
template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = std::is_enum_v<E> && requires {
  { EnumNames<E>::parameter } -> std::convertible_to<const char*>;
  EnumNames<E>::names.size();
};

// The canonical (first listed) name of a value.
template <NamedEnum E>
constexpr const char* to_string(E value) {
  for (const auto& n : EnumNames<E>::names)
    if (n.value == value) return n.name;
  return "?";
}

// Canonical names, one per value, in table order (CLI choices, messages).
template <NamedEnum E>
std::vector<std::string> enum_choices() {
  std::vector<std::string> out;
  for (const auto& n : EnumNames<E>::names)
    if (std::string_view(to_string(n.value)) == n.name) out.emplace_back(n.name);
  return out;
}

// "a, b or c".
template <NamedEnum E>
std::string enum_choice_list() {
  const auto c = enum_choices<E>();
  std::string s;
  for (std::size_t i = 0; i < c.size(); ++i) s += (i == 0 ? "" : i + 1 == c.size() ? " or " : ", ") + c[i];
  return s;
}

template <NamedEnum E>
constexpr bool try_parse_enum(std::string_view s, E& out) {
  for (const auto& n : EnumNames<E>::names)
    if (s == n.name) {
      out = n.value;
      return true;
    }
  return false;
}

// Throws InvalidArgument "unknown <parameter> 's' (expected a, b or c)".
template <NamedEnum E>
E parse_enum(std::string_view s) {
  E v{};
  if (!try_parse_enum(s, v))
    throw InvalidArgument("unknown " + std::string(EnumNames<E>::parameter) + " '" + std::string(s) + "' (expected " +
                          enum_choice_list<E>() + ")");
  return v;
}

}  // namespace otdf
