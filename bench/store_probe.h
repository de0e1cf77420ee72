// How a core's stores share it with arithmetic: the probe behind BM_StoreOverlap
// (bench/render_bench.cpp), which asks whether the renderer could hide its fills (stores to
// memory beyond the caches) behind the kernel's shading by interleaving the two on one core,
// and what a store to L1 (a spilled register) costs beside FMAs.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ell::bench {

enum class StoreKind {
  kStream,          // non-temporal vector stores, as the renderer's fills (no fence here)
  kPlain,           // ordinary vector stores: each line is read before it is written
  kPlainPrefetch,   // ordinary stores, each line prefetched kPrefetchAhead bytes before
  kCached,          // ordinary stores, but BM_StoreOverlap rewrites one 4 KiB buffer that
                    // stays in L1: the cost of a spilled vector register
};
inline constexpr std::size_t kPrefetchAhead = 8192;
const char* StoreKindName(StoreKind kind);

// Zero bytes [dst, dst + bytes) by `kind`: dst aligned to 64 bytes (whole vectors on every
// target), a tail shorter than a vector written byte by byte; a prefetch never reaches past
// `end` (unused but by kPlainPrefetch).
void StoreZeros(std::uint8_t* dst, std::size_t bytes, StoreKind kind, const std::uint8_t* end);
// Waits until every streamed store is visible (hwy::FlushStream).
void StoreFence();

}  // namespace ell::bench
