#pragma once
// Allocation for large, streamed buffers (the stored Sinkhorn kernel: n·m scalars read once
// per iteration).
//  * No value-initialisation: std::vector::resize would otherwise zero every byte before the
//    caller overwrites it, one extra pass over memory that is about to be written anyway.
//  * Big blocks are aligned to 2 MiB and advised as transparent huge pages (Linux): a fresh
//    400 MB buffer then takes ~200 page faults instead of ~100 000, which on a virtual
//    machine costs about as much as tens of Sinkhorn sweeps, and the streaming sweeps miss
//    the TLB far less. Where THP is off or unavailable the advice is a no-op.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace otdf {

template <class T>
class HugePageAllocator {
 public:
  using value_type = T;
  static constexpr std::size_t huge_page = std::size_t(2) << 20;
  static constexpr std::size_t small_alignment = 64;  // a cache line; enough for AVX-512 loads

  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

  T* allocate(std::size_t count) {
    if (count > max_size()) throw std::bad_array_new_length();
    const std::size_t bytes = count * sizeof(T);
    const bool big = bytes >= huge_page;
    const std::size_t align = big ? huge_page : small_alignment;
    // aligned_alloc needs a size that is a multiple of the alignment
    void* p = std::aligned_alloc(align, round_up(bytes == 0 ? 1 : bytes, align));
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (big) (void)::madvise(p, round_up(bytes, huge_page), MADV_HUGEPAGE);
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }

  // Default-initialise (a no-op for trivial types) instead of value-initialising.
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }

  [[nodiscard]] static constexpr std::size_t max_size() noexcept { return (std::size_t(-1) / 2) / sizeof(T); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }

 private:
  static constexpr std::size_t round_up(std::size_t x, std::size_t a) { return (x + a - 1) / a * a; }
};

}  // namespace otdf
