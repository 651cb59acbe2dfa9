// A small deterministic mutation loop for the loader harnesses, so they run with g++ (and
// without libFuzzer). Each harness defines LLVMFuzzerTestOneInput(data, size); with clang the
// same file links against libFuzzer instead of this driver (OTDF_LIBFUZZER, tests/fuzz).
//
//   fuzz_X [--iterations N] [--seconds S] [--seed K] [--max-len L] [--dict FILE]
//          [--artifact DIR] CORPUS_DIR_OR_FILE...      mutation run from the seed inputs
//   fuzz_X --replay DIR_OR_FILE...                      run each input once (regressions)
//
// The run is reproducible: an explicit seeded generator, a fixed iteration count, inputs in
// sorted order, and a pool that grows only by outcome (deterministic for one binary).
// --seconds is a safety cap only: a run that hits it did not do its fixed iteration count, so
// it fails (exit 1), saying how far it got. Before every input the driver
// keeps a copy so that a crash (abort by a sanitizer, a failed check, a timeout) writes the
// offending input to DIR/crash-<hash> and prints its path: copy it to
// tests/fuzz/regressions/<harness>/ and it is replayed on every run.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

// Defined by OTDF_FUZZ_HARNESS (fuzz_util.hpp): true when the input loaded successfully.
extern "C" bool otdf_fuzz_one(const std::uint8_t* data, std::size_t size);

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

namespace {

// The input being run, for the crash handler (a signal handler can reach nothing else).
struct CrashState {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  char path[4096] = {0};  // where the handler writes it; empty = do not write
};
CrashState g_crash;  // NOLINT: only the signal handler and the loop below touch it

void write_crash(int sig) {
  if (g_crash.path[0] && g_crash.data) {
    const int fd = ::open(g_crash.path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      std::size_t done = 0;
      while (done < g_crash.size) {
        const ssize_t w = ::write(fd, g_crash.data + done, g_crash.size - done);
        if (w <= 0) break;
        done += static_cast<std::size_t>(w);
      }
      ::close(fd);
      const char* m1 = "\nfuzz: the crashing input was written to ";
      (void)!::write(2, m1, std::strlen(m1));
      (void)!::write(2, g_crash.path, std::strlen(g_crash.path));
      (void)!::write(2, "\n", 1);
    }
  }
  if (sig == SIGALRM) {
    const char* m = "fuzz: one input ran longer than the per-input limit (hang)\n";
    (void)!::write(2, m, std::strlen(m));
  }
  std::signal(sig, SIG_DFL);
  if (sig == SIGALRM) std::abort();
  std::raise(sig);
}

Bytes read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::vector<fs::path> list_inputs(const std::vector<std::string>& args) {
  std::vector<fs::path> out;
  for (const auto& a : args) {
    if (fs::is_directory(a)) {
      for (const auto& e : fs::recursive_directory_iterator(a))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
    } else if (fs::is_regular_file(a)) {
      out.emplace_back(a);
    } else {
      std::fprintf(stderr, "fuzz: '%s' is neither a file nor a directory\n", a.c_str());
      std::exit(2);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// libFuzzer / AFL dictionary: lines of name="token" or "token", with \\, \" and \xNN escapes.
std::vector<Bytes> read_dict(const fs::path& p) {
  std::vector<Bytes> out;
  std::ifstream in(p);
  if (!in) {
    std::fprintf(stderr, "fuzz: cannot read dictionary '%s'\n", p.c_str());
    std::exit(2);
  }
  std::string line;
  while (std::getline(in, line)) {
    const auto q = line.find('"');
    if (line.empty() || line[0] == '#' || q == std::string::npos) continue;
    const auto e = line.rfind('"');
    if (e <= q) continue;
    Bytes tok;
    for (std::size_t i = q + 1; i < e; ++i) {
      if (line[i] == '\\' && i + 1 < e) {
        if (line[i + 1] == 'x' && i + 3 < e) {
          tok.push_back(static_cast<std::uint8_t>(std::stoi(line.substr(i + 2, 2), nullptr, 16)));
          i += 3;
        } else {
          tok.push_back(static_cast<std::uint8_t>(line[i + 1]));
          ++i;
        }
      } else {
        tok.push_back(static_cast<std::uint8_t>(line[i]));
      }
    }
    if (!tok.empty()) out.push_back(tok);
  }
  return out;
}

class Mutator {
 public:
  Mutator(std::uint64_t seed, std::size_t max_len, std::vector<Bytes> dict)
      : rng_(seed), max_len_(max_len), dict_(std::move(dict)) {}

  std::uint64_t below(std::uint64_t n) { return n ? rng_() % n : 0; }

  // 1-4 stacked mutations of `in`, `other` for splices.
  Bytes mutate(const Bytes& in, const Bytes& other) {
    Bytes b = in;
    const int rounds = 1 + static_cast<int>(below(4));
    for (int r = 0; r < rounds; ++r) once(b, other);
    if (b.size() > max_len_) b.resize(max_len_);
    return b;
  }

 private:
  void once(Bytes& b, const Bytes& other) {
    const std::uint64_t op = below(dict_.empty() ? 10 : 12);
    const std::size_t n = b.size();
    switch (op) {
      case 0:  // flip one bit
        if (n) b[below(n)] ^= static_cast<std::uint8_t>(1u << below(8));
        break;
      case 1:  // set one byte
        if (n) b[below(n)] = static_cast<std::uint8_t>(below(256));
        break;
      case 2: {  // insert random bytes
        const std::size_t pos = below(n + 1), len = 1 + below(8);
        Bytes ins(len);
        for (auto& c : ins) c = static_cast<std::uint8_t>(below(256));
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(pos), ins.begin(), ins.end());
        break;
      }
      case 3: {  // delete a range
        if (!n) break;
        const std::size_t pos = below(n), len = 1 + below(std::min<std::size_t>(n - pos, 16));
        b.erase(b.begin() + static_cast<std::ptrdiff_t>(pos), b.begin() + static_cast<std::ptrdiff_t>(pos + len));
        break;
      }
      case 4: {  // duplicate a range
        if (!n) break;
        const std::size_t pos = below(n), len = 1 + below(std::min<std::size_t>(n - pos, 32));
        Bytes part(b.begin() + static_cast<std::ptrdiff_t>(pos), b.begin() + static_cast<std::ptrdiff_t>(pos + len));
        const std::size_t at = below(n + 1);
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), part.begin(), part.end());
        break;
      }
      case 5: {  // splice: head of this, tail of another input
        if (other.empty()) break;
        const std::size_t cut = below(n + 1), from = below(other.size());
        b.resize(cut);
        b.insert(b.end(), other.begin() + static_cast<std::ptrdiff_t>(from), other.end());
        break;
      }
      case 6: {  // an interesting little-endian integer (1, 2, 4 or 8 bytes)
        if (!n) break;
        static constexpr std::uint64_t values[] = {0, 1, 2, 0x7f, 0x80, 0xff, 0x7fff, 0x8000, 0xffff, 0x7fffffff,
                                                   0x80000000u, 0xffffffffu, 0x7fffffffffffffffULL,
                                                   0x8000000000000000ULL, ~0ULL, 1ULL << 60, 1ULL << 32, 64, 1000};
        const std::uint64_t v = values[below(std::size(values))];
        const std::size_t width = std::size_t{1} << below(4);
        const std::size_t pos = below(n);
        for (std::size_t k = 0; k < width && pos + k < n; ++k) b[pos + k] = static_cast<std::uint8_t>(v >> (8 * k));
        break;
      }
      case 7: {  // add or subtract a small number from one byte
        if (n) b[below(n)] += static_cast<std::uint8_t>(below(33) - 16);
        break;
      }
      case 8: {  // copy a range over another place
        if (n < 2) break;
        const std::size_t from = below(n), to = below(n), len = 1 + below(std::min(n - std::max(from, to), std::size_t{16}));
        std::memmove(&b[to], &b[from], len);
        break;
      }
      case 9:  // truncate
        if (n) b.resize(below(n));
        break;
      case 10: {  // insert a dictionary token
        const Bytes& tok = dict_[below(dict_.size())];
        const std::size_t pos = below(n + 1);
        b.insert(b.begin() + static_cast<std::ptrdiff_t>(pos), tok.begin(), tok.end());
        break;
      }
      default: {  // overwrite with a dictionary token
        const Bytes& tok = dict_[below(dict_.size())];
        const std::size_t pos = below(n + 1);
        for (std::size_t k = 0; k < tok.size(); ++k) {
          if (pos + k < b.size()) b[pos + k] = tok[k];
          else b.push_back(tok[k]);
        }
        break;
      }
    }
  }

  std::mt19937_64 rng_;
  std::size_t max_len_;
  std::vector<Bytes> dict_;
};

std::string hex_hash(const Bytes& b) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a
  for (auto c : b) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

bool run_one(const Bytes& b, const fs::path& artifact_dir, unsigned per_input_seconds) {
  g_crash.data = b.data();
  g_crash.size = b.size();
  if (!artifact_dir.empty()) {
    const std::string p = (artifact_dir / ("crash-" + hex_hash(b))).string();
    std::snprintf(g_crash.path, sizeof g_crash.path, "%s", p.c_str());
  }
  if (per_input_seconds) ::alarm(per_input_seconds);
  const bool rc = otdf_fuzz_one(b.data(), b.size());
  if (per_input_seconds) ::alarm(0);
  g_crash.data = nullptr;
  return rc;
}

[[noreturn]] void usage() {
  std::fprintf(stderr,
               "usage: fuzz_X [--iterations N] [--seconds S] [--seed K] [--max-len L] [--dict FILE] "
               "[--artifact DIR] [--per-input-seconds S] CORPUS...\n       fuzz_X --replay INPUT...\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t iterations = 1000, seed = 1;
  double seconds = 300;
  std::size_t max_len = 1 << 16;
  unsigned per_input = 20;
  bool replay = false;
  fs::path artifact = fs::temp_directory_path();
  std::vector<Bytes> dict;
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage();
      return argv[++i];
    };
    if (a == "--iterations") iterations = std::stoull(value());
    else if (a == "--seconds") seconds = std::stod(value());
    else if (a == "--seed") seed = std::stoull(value());
    else if (a == "--max-len") max_len = std::stoull(value());
    else if (a == "--per-input-seconds") per_input = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--dict") dict = read_dict(value());
    else if (a == "--artifact") artifact = value();
    else if (a == "--replay") replay = true;
    else if (a.rfind("--", 0) == 0) usage();
    else inputs.push_back(a);
  }
  if (inputs.empty()) usage();
  fs::create_directories(artifact);
  for (int sig : {SIGABRT, SIGALRM}) std::signal(sig, write_crash);
#if !defined(__SANITIZE_ADDRESS__)
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, write_crash);
#endif

  const auto files = list_inputs(inputs);
  std::vector<Bytes> pool;
  for (const auto& f : files) {
    Bytes b = read_file(f);
    std::fprintf(stderr, "fuzz: %s %s (%zu bytes)\n", replay ? "replay" : "seed", f.c_str(), b.size());
    run_one(b, artifact, per_input);
    pool.push_back(std::move(b));
  }
  if (replay) {
    std::fprintf(stderr, "fuzz: %zu inputs replayed, no failure\n", files.size());
    return 0;
  }
  if (pool.empty()) pool.emplace_back();

  Mutator mut(seed, max_len, std::move(dict));
  const auto start = std::chrono::steady_clock::now();
  const std::size_t seeds = pool.size(), max_pool = 1024;
  std::uint64_t done = 0, accepted = 0;
  for (; done < iterations; ++done) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > seconds) {
      std::fprintf(stderr,
                   "fuzz: time cap of %g s reached after %llu of %llu iterations: the run is not the fixed one "
                   "(raise --seconds or lower --iterations)\n",
                   seconds, static_cast<unsigned long long>(done), static_cast<unsigned long long>(iterations));
      return 1;
    }
    const Bytes& base = pool[mut.below(pool.size())];
    const Bytes& other = pool[mut.below(pool.size())];
    Bytes b = mut.mutate(base, other);
    // An input that loaded successfully reached deep code: keep it as a base for further
    // mutation, so the run digs past the first checks.
    if (run_one(b, artifact, per_input)) {
      ++accepted;
      if (pool.size() < max_pool) pool.push_back(std::move(b));
      else pool[seeds + mut.below(max_pool - seeds)] = std::move(b);
    }
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "fuzz: %llu iterations in %.1f s (seed %llu, %zu seed inputs, %llu loaded), no failure\n",
               static_cast<unsigned long long>(done), elapsed, static_cast<unsigned long long>(seed), seeds,
               static_cast<unsigned long long>(accepted));
  return 0;
}
