#include <doctest/doctest.h>

#include <string>

#include "otdf/core/enum_names.hpp"

namespace core_test_enum_names {
enum class Fruit { apple, pear, plum };
enum class Unnamed { a, b };
}  // namespace core_test_enum_names

// The table is a specialization in otdf's namespace, outside the file's own.
template <>
struct otdf::EnumNames<core_test_enum_names::Fruit> {
  using F = core_test_enum_names::Fruit;
  static constexpr const char* parameter = "fruit";
  // plum is listed twice: "plum" is canonical (first), "prune" an accepted alias.
  static constexpr std::array<EnumName<F>, 4> names{
      {{F::apple, "apple"}, {F::pear, "pear"}, {F::plum, "plum"}, {F::plum, "prune"}}};
};

namespace core_test_enum_names {

static_assert(otdf::NamedEnum<Fruit>);
static_assert(!otdf::NamedEnum<Unnamed>);  // no table, no derived functions
static_assert(!otdf::NamedEnum<int>);

TEST_CASE("enum names: parse and print derive from one table, aliases parse to the canonical value") {
  CHECK(otdf::parse_enum<Fruit>("apple") == Fruit::apple);
  CHECK(otdf::parse_enum<Fruit>("prune") == Fruit::plum);
  CHECK(std::string(otdf::to_string(Fruit::plum)) == "plum");
  for (const auto& n : otdf::EnumNames<Fruit>::names)  // round trip through the canonical name
    CHECK(otdf::parse_enum<Fruit>(otdf::to_string(n.value)) == n.value);
  CHECK(otdf::enum_choices<Fruit>() == std::vector<std::string>{"apple", "pear", "plum"});
  CHECK(otdf::enum_choice_list<Fruit>() == "apple, pear or plum");
  Fruit f = Fruit::apple;
  CHECK_FALSE(otdf::try_parse_enum<Fruit>("Apple", f));  // case-sensitive
  CHECK(f == Fruit::apple);
}

TEST_CASE("enum names: a bad value names the parameter, the value and the choices") {
  CHECK_THROWS_WITH_AS(otdf::parse_enum<Fruit>("kiwi"), "unknown fruit 'kiwi' (expected apple, pear or plum)",
                       otdf::InvalidArgument);
  CHECK_THROWS_AS(otdf::parse_enum<Fruit>(""), otdf::InvalidArgument);
}

}  // namespace core_test_enum_names
