// The tile lists' sort (src/plan/frame_plan.cpp): short lists of distinct 64-bit keys, a
// rank sort in SIMD vectors (every key's rank is how many keys are smaller: no branches to
// mispredict, unlike std::sort's on a few dozen random keys), longer ones std::sort.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ell {

// Lists up to this long are rank-sorted (n^2 / lanes compares; at a million ellipsoids
// the 16 px tiles hold 10 candidates at the median, 106 at the 90th percentile, 154 at most).
inline constexpr std::size_t kRankSortMax = 256;

// Sorts keys[0, n) ascending. The keys must be distinct, with the top bit clear (the plan's
// are (float bits of a positive t) << 32 | number). `target`: the Highway target to run on
// (its bit; 0: the best this CPU supports).
void SortDistinctKeys(std::uint64_t* keys, std::size_t n, std::int64_t target = 0);

}  // namespace ell
