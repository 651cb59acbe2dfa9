#pragma once
// The message of the otdf::Error that f() throws, or "(no error)" (which contains none of the
// phrases the tests look for, so a missing error fails the check that reads it).
#include <string>

#include "otdf/core/error.hpp"

namespace otdf::test {

std::string error_of(auto&& f) {
  try {
    f();
  } catch (const otdf::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace otdf::test
