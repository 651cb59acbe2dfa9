#pragma once
// Checks the subcommands share, done before any work starts:
// - integer flags parsed strictly (CLI11 itself clamps "99999999999999999999" to INT64_MAX
//   and wraps "-1" to 2^64-1 for unsigned options);
// - input files that exist and are files (a directory is named as one);
// - output files that are writable, not a directory, not one of the inputs, and not a file
//   of another kind that the write would destroy (unless --force).
#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"

namespace otdf::cli {

namespace fs = std::filesystem;

// A CLI11 check: the value is a base-10 integer of type T in [lo, hi], parsed exactly.
template <class T = long long>
CLI::Validator integer_in(T lo, T hi = std::numeric_limits<T>::max()) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        T v{};
        const char* end = s.data() + s.size();
        const auto r = std::from_chars(s.data(), end, v);
        if (r.ec == std::errc::result_out_of_range) return "'" + s + "' is out of range " + range;
        if (r.ec != std::errc{} || r.ptr != end) return "'" + s + "' is not an integer in " + range;
        if (v < lo || v > hi) return "'" + s + "' is out of range " + range;
        return {};
      },
      "INT in " + range);
}
inline CLI::Validator seed_value() { return integer_in<std::uint64_t>(0); }

// CLI11 choices (CLI::IsMember) from a fixed array of names, e.g. env::shift_names.
template <std::size_t N>
std::vector<std::string> choices(const char* const (&names)[N]) {
  return {std::begin(names), std::end(names)};
}
inline CLI::Validator thread_count() { return integer_in<long long>(0, 4096); }

// An input file given by `flag`: it exists and is not a directory.
inline void require_input_file(const std::string& path, const std::string& flag) {
  if (fs::is_directory(path)) throw InvalidArgument(flag + ": '" + path + "' is a directory, not a file");
  if (!fs::is_regular_file(path)) throw InvalidArgument(flag + ": file '" + path + "' does not exist");
}

struct OutputCheck {
  std::string flag;                                      // "--out"
  std::vector<std::pair<std::string, std::string>> inputs;  // (flag, path) the output must not be
  std::function<bool(const fs::path&)> is_replaceable;   // an existing file of the kind written
  std::string kind;                                      // "score file"
  bool force = false;
};

// Validates an output path before the work is done. Returns true when an existing file of the
// same kind will be replaced (the caller says so); throws InvalidArgument (exit 2) for a
// directory, an input, or a file of another kind without --force, and IoError (exit 1) for a
// missing directory or one that cannot be written (read-only file system, permissions).
inline bool check_output_file(const std::string& out, const OutputCheck& c) {
  const fs::path p(out);
  if (fs::is_directory(p)) throw InvalidArgument(c.flag + " '" + out + "' is a directory; give a file name");
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir))
    throw IoError("cannot write " + c.flag + " '" + out + "': directory '" + dir.string() + "' does not exist");
  bool replaces = false;
  if (fs::exists(p)) {
    for (const auto& [flag, in] : c.inputs) {
      std::error_code ec;
      if (!in.empty() && fs::equivalent(p, in, ec))
        throw InvalidArgument(c.flag + " '" + out + "' is the same file as " + flag + " '" + in +
                              "'; refusing to overwrite an input");
    }
    if (!c.is_replaceable(p) && !c.force)
      throw InvalidArgument(c.flag + " '" + out + "' exists and is not a " + c.kind +
                            "; refusing to overwrite it (pass --force to replace it)");
    replaces = true;
  }
  // Prove the directory is writable now, not after hours of work: write (and, uncommitted,
  // remove) the temp file the final write will use.
  AtomicFile probe(p);
  probe.write_all(std::string_view{});
  return replaces;
}

}  // namespace otdf::cli
