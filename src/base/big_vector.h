// Storage for the big per-frame arrays (the plan's per-ellipsoid records and tile lists, the
// scene's SoA, frame and band buffers). Every fresh 4 KiB page costs a fault, which for the
// plan of a million ellipsoids adds up to more than its work; blocks of 2 MiB or more are
// therefore 2 MiB-aligned and advised for transparent huge pages (the kernel's "madvise"
// mode), one fault per 2 MiB. (Advice does not turn pages the heap already faulted in into
// huge ones: arrays grown by push_back, as a random scene's are, end up in 4 KiB pages;
// mapping big blocks fresh fixed that and was no faster on BM_Plan and BM_Ours at a million
// ellipsoids.) Smaller blocks are ordinary aligned new. The kernels only read what lives in
// these; they never allocate. PERF: BM_Plan/random1000000
// resize(n) leaves elements of trivial types uninitialised (default-initialised, as `new T`
// does), so the first write to a page is the parallel loop that fills it, not a zero fill
// on one thread before it: callers write every element they resize.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace ell {

inline constexpr std::size_t kHugePage = std::size_t(2) << 20;

// Raw bytes: huge-page backed when `bytes` >= kHugePage. Free with FreeBytes(p, bytes).
inline void* AllocateBytes(std::size_t bytes, std::size_t alignment) {
  if (bytes >= kHugePage) {
    const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, rounded);
    if (!p) throw std::bad_alloc();
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure leaves ordinary pages
    return p;
  }
  return ::operator new(bytes, std::align_val_t(alignment));
}

inline void FreeBytes(void* p, std::size_t bytes, std::size_t alignment) noexcept {
  if (bytes >= kHugePage)
    std::free(p);
  else
    ::operator delete(p, std::align_val_t(alignment));
}

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(AllocateBytes(n * sizeof(T), alignof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { FreeBytes(p, n * sizeof(T), alignof(T)); }
  // Value-less construction default-initialises (no zero fill); with arguments, as usual.
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  friend bool operator==(const HugePageAllocator&, const HugePageAllocator&) noexcept {
    return true;
  }
};

template <class T>
using BigVector = std::vector<T, HugePageAllocator<T>>;

// Advises a BigVector's storage, not yet written, back to ordinary pages: for an array of
// which only scattered elements will be written, where each huge page they touch would be
// cleared whole.
template <class T>
void AdviseOrdinaryPages(BigVector<T>& v) {
  const std::size_t bytes = v.capacity() * sizeof(T);
  if (bytes >= kHugePage)
    madvise(v.data(), (bytes + kHugePage - 1) / kHugePage * kHugePage, MADV_NOHUGEPAGE);
}

}  // namespace ell
