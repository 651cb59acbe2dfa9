// HugePageAllocator: alignment of small and huge-page-sized blocks, usable as a vector
// allocator (growth keeps the contents), and the THP advice really applies on Linux.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "otdf/core/memory.hpp"

namespace core_test_memory {

namespace {
std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }
}  // namespace

TEST_CASE("HugePageAllocator: cache-line alignment for small blocks, 2 MiB for big ones") {
  otdf::HugePageAllocator<double> alloc;
  double* small = alloc.allocate(10);
  CHECK(address(small) % 64 == 0);
  alloc.deallocate(small, 10);
  const std::size_t big_count = (std::size_t(3) << 20) / sizeof(double);  // 3 MiB
  double* big = alloc.allocate(big_count);
  CHECK(address(big) % (std::size_t(2) << 20) == 0);
  for (std::size_t i = 0; i < big_count; ++i) big[i] = static_cast<double>(i);
  double sum = 0;
  for (std::size_t i = 0; i < big_count; ++i) sum += big[i];
  CHECK(sum == doctest::Approx(0.5 * static_cast<double>(big_count) * static_cast<double>(big_count - 1)));
  alloc.deallocate(big, big_count);
  CHECK_THROWS_AS((void)alloc.allocate(otdf::HugePageAllocator<double>::max_size() + 1), std::bad_array_new_length);
}

TEST_CASE("HugePageAllocator in a vector: growth and copies keep the values") {
  std::vector<float, otdf::HugePageAllocator<float>> v;
  for (int i = 0; i < 1000; ++i) v.push_back(static_cast<float>(i));
  v.resize(std::size_t(1) << 20);  // crosses into the huge-page path on reallocation
  CHECK(address(v.data()) % (std::size_t(2) << 20) == 0);
  for (int i = 0; i < 1000; ++i) REQUIRE(v[static_cast<std::size_t>(i)] == static_cast<float>(i));
  const auto copy = v;
  CHECK(copy[999] == 999.0f);
  // value construction with an argument still initialises
  std::vector<int, otdf::HugePageAllocator<int>> w(5, 7);
  for (int x : w) CHECK(x == 7);
}

// THP is granted for sure only when madvise'd regions may be compacted on fault (defrag
// "always", "defer+madvise" or "madvise") and the process has not opted out (prctl).
bool huge_pages_expected() {
  std::string enabled, defrag, line;
  std::ifstream e("/sys/kernel/mm/transparent_hugepage/enabled"), d("/sys/kernel/mm/transparent_hugepage/defrag");
  if (!std::getline(e, enabled) || !std::getline(d, defrag)) return false;
  if (enabled.find("[never]") != std::string::npos) return false;
  if (defrag.find("[always]") == std::string::npos && defrag.find("madvise]") == std::string::npos) return false;
  std::ifstream status("/proc/self/status");
  while (std::getline(status, line))
    if (line.rfind("THP_enabled:", 0) == 0) return line.find('1') != std::string::npos;
  return true;
}

// AnonHugePages (kB) of the mapping that contains p, or -1 when not found.
long anon_huge_kb(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    unsigned long lo = 0, hi = 0;
    if (std::sscanf(line.c_str(), "%lx-%lx ", &lo, &hi) == 2) {
      inside = address(p) >= lo && address(p) < hi;
    } else if (inside && line.rfind("AnonHugePages:", 0) == 0) {
      return std::stol(line.substr(14));
    }
  }
  return -1;
}

TEST_CASE("HugePageAllocator: a big touched block is backed by huge pages when THP allows it") {
  if (!huge_pages_expected()) {
    MESSAGE("transparent huge pages off or without fault-time compaction here: advice not checked");
    return;
  }
  const std::size_t count = (std::size_t(64) << 20) / sizeof(double);
  std::vector<double, otdf::HugePageAllocator<double>> v(count);
  for (std::size_t i = 0; i < count; i += 512) v[i] = 1.0;  // touch every 4 KiB page
  CHECK(anon_huge_kb(v.data()) >= 2048);
}

}  // namespace core_test_memory
