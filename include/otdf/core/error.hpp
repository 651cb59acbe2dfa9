#pragma once
// Error types. Every message names the offending file, key, row or parameter.
#include <stdexcept>
#include <string>

namespace otdf {

// Base of every error otdf throws; programs map it to exit status 1.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A parameter value outside its domain (programs map it to exit status 2 when it came from
// the command line).
struct InvalidArgument : Error {
  using Error::Error;
};

// Input data that cannot be used: missing key, shape mismatch, NaN, zero-norm row, ...
struct DataError : Error {
  using Error::Error;
};

// I/O failure: unreadable file, truncated body, bad checksum.
struct IoError : Error {
  using Error::Error;
};

namespace detail {
template <class E = InvalidArgument>
inline void require(bool ok, const std::string& message) {
  if (!ok) throw E(message);
}
}  // namespace detail

}  // namespace otdf
