// Dispatching source for the store probe (compiled once per target).
#include "bench/store_probe.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "bench/store_probe.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h.
#include "hwy/cache_control.h"
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace ell::bench::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void StoreZerosImpl(std::uint8_t* HWY_RESTRICT dst, std::size_t bytes, StoreKind kind,
                    const std::uint8_t* end) {
  const hn::ScalableTag<std::uint8_t> d;
  const std::size_t n = hn::Lanes(d);
  const auto zero = hn::Zero(d);
  std::size_t i = 0;
  switch (kind) {
    case StoreKind::kStream:
      for (; i + n <= bytes; i += n) hn::Stream(zero, d, dst + i);
      break;
    case StoreKind::kPlain:
    case StoreKind::kCached:
      for (; i + n <= bytes; i += n) hn::Store(zero, d, dst + i);
      break;
    case StoreKind::kPlainPrefetch:
      for (; i + n <= bytes; i += n) {
        if (i % 64 == 0 && dst + i + kPrefetchAhead < end) hwy::Prefetch(dst + i + kPrefetchAhead);
        hn::Store(zero, d, dst + i);
      }
      break;
  }
  for (; i < bytes; ++i) dst[i] = 0;  // (HWY_SCALAR's lanes, or a length not of whole vectors)
}

}  // namespace ell::bench::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ell::bench {
HWY_EXPORT(StoreZerosImpl);
void StoreZeros(std::uint8_t* dst, std::size_t bytes, StoreKind kind, const std::uint8_t* end) {
  HWY_DYNAMIC_DISPATCH(StoreZerosImpl)(dst, bytes, kind, end);
}
void StoreFence() { hwy::FlushStream(); }
const char* StoreKindName(StoreKind kind) {
  switch (kind) {
    case StoreKind::kStream: return "stream";
    case StoreKind::kPlain: return "plain";
    case StoreKind::kPlainPrefetch: return "plain-prefetch";
    case StoreKind::kCached: return "cached";
  }
  return "?";
}
}  // namespace ell::bench
#endif
