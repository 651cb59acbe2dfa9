#pragma once
// Shared parts of the loader fuzz harnesses. The contract every harness checks: an input
// either loads, or the loader throws an otdf::Error (derived) with a non-empty message. Any
// other exception, a crash, a sanitizer report or a hang is a failure (abort()).
//
// OTDF_FUZZ_HARNESS(name) { ... return loaded; } defines the harness body once as
// otdf_fuzz_one (what tests/fuzz/fuzz_driver.cpp calls) and LLVMFuzzerTestOneInput (what
// libFuzzer calls).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <new>
#include <string>
#include <system_error>

#include "otdf/core/error.hpp"

#define OTDF_FUZZ_HARNESS(NAME)                                                            \
  static bool otdf_fuzz_body(const std::uint8_t* data, std::size_t size);                 \
  extern "C" bool otdf_fuzz_one(const std::uint8_t* data, std::size_t size) {             \
    return otdf_fuzz_body(data, size);                                                     \
  }                                                                                        \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {     \
    (void)otdf_fuzz_body(data, size);                                                      \
    return 0;                                                                              \
  }                                                                                        \
  static bool otdf_fuzz_body(const std::uint8_t* data, std::size_t size)

// Under ASan, an allocation beyond 1 GiB is a reported failure (not a std::bad_alloc), so
// a loader that sizes a buffer from an untrusted header is caught. ASAN_OPTIONS adds to this.
#if defined(__SANITIZE_ADDRESS__)
#define OTDF_FUZZ_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define OTDF_FUZZ_ASAN 1
#endif
#endif
#ifdef OTDF_FUZZ_ASAN
extern "C" const char* __asan_default_options() {  // NOLINT: the sanitizer's hook
  return "max_allocation_size_mb=1024:allocator_may_return_null=0";
}
#endif

namespace otdf::fuzz {

namespace fs = std::filesystem;

// A scratch directory of this process, removed at exit.
class Scratch {
 public:
  Scratch() : dir_(fs::temp_directory_path() / ("otdf-fuzz-" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  [[nodiscard]] fs::path file(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

inline const Scratch& scratch() {
  static const Scratch s;  // created on first use, immutable after
  return s;
}

inline void write_bytes(const fs::path& p, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write scratch file '%s'\n", p.c_str());
    std::abort();
  }
}

[[noreturn]] inline void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz: CONTRACT VIOLATION: %s: %s\n", what, detail.c_str());
  std::abort();
}

// Runs f(); true when it returned, false when it threw an otdf::Error with a message.
template <class F>
bool loads_or_refuses(const char* what, F&& f) {
  try {
    f();
    return true;
  } catch (const otdf::Error& e) {
    if (std::string(e.what()).empty()) fail(what, "otdf::Error with an empty message");
    if (std::getenv("OTDF_FUZZ_VERBOSE")) std::fprintf(stderr, "fuzz: %s refused: %s\n", what, e.what());
    return false;
  } catch (const std::bad_alloc&) {
    fail(what, "std::bad_alloc (an allocation sized by the input?)");
  } catch (const std::exception& e) {
    fail(what, std::string("exception not derived from otdf::Error: ") + e.what());
  } catch (...) {
    fail(what, "unknown exception type");
  }
}

// Reads little-endian fields from the input; past the end every read returns 0.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::uint8_t u8() { return pos_ < n_ ? p_[pos_++] : 0; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(u16()) | (static_cast<std::uint32_t>(u16()) << 16); }
  std::uint64_t u64() { return static_cast<std::uint64_t>(u32()) | (static_cast<std::uint64_t>(u32()) << 32); }
  [[nodiscard]] bool empty() const { return pos_ >= n_; }
  [[nodiscard]] std::size_t left() const { return pos_ < n_ ? n_ - pos_ : 0; }

 private:
  const std::uint8_t* p_;
  std::size_t n_, pos_ = 0;
};

}  // namespace otdf::fuzz
