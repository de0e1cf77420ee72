// The tile lists' rank sort (tile_sort.h), compiled once per SIMD target by
// hwy/foreach_target.h; the HWY_ONCE part dispatches once per call.
#include "src/plan/tile_sort.h"

#include <algorithm>
#include <limits>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "src/plan/tile_sort.cpp"  // relative to the include path
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h, which re-includes this file once per target.
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void SortDistinctKeysImpl(std::uint64_t* keys, std::size_t n) {
  const hn::ScalableTag<std::int64_t> d;
  constexpr std::size_t kMaxLanes = hn::MaxLanes(d);
  if (n > kRankSortMax) return std::sort(keys, keys + n);
  const std::size_t lanes = hn::Lanes(d);
  // Keys as signed (their top bit is clear), padded to whole vectors with the largest
  // value, which no key is above: a padding lane's rank is n, never stored.
  alignas(64) std::int64_t key[kRankSortMax + kMaxLanes], rank[kRankSortMax + kMaxLanes];
  std::copy(keys, keys + n, key);
  const std::size_t padded = (n + lanes - 1) / lanes * lanes;
  std::fill(key + n, key + padded, std::numeric_limits<std::int64_t>::max());
  for (std::size_t b = 0; b < padded; b += lanes) {
    const auto mine = hn::Load(d, key + b);
    auto below = hn::Zero(d);  // minus the count of keys below each lane's
    for (std::size_t j = 0; j < n; ++j)
      below = hn::Add(below, hn::VecFromMask(d, hn::Lt(hn::Set(d, key[j]), mine)));
    hn::Store(hn::Neg(below), d, rank + b);
  }
  for (std::size_t i = 0; i < n; ++i) keys[rank[i]] = std::uint64_t(key[i]);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "src/base/simd_targets.h"

namespace ell {

void SortDistinctKeys(std::uint64_t* keys, std::size_t n, std::int64_t target) {
  static const TargetFn<decltype(&HWY_STATIC_DISPATCH(SortDistinctKeysImpl))> kTable[] =
      ELL_TARGET_TABLE(SortDistinctKeysImpl);
  ForTarget(kTable, target)(keys, n);
}

}  // namespace ell
#endif  // HWY_ONCE
