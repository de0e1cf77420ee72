// Per-target pixel writers of the tile kernels: the background and unlit fills
// (TilePath::kBackground, an unlit kCovered tile, and the renderer's runs of such tiles),
// the packets' 8-bit and float stores, and the prefetches and staged copies of frames beyond
// the caches. Included by trace_tile.cpp after hwy/highway.h, once per target; the include
// guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_STORE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_STORE_INL_H_
#undef ELL_KERNELS_STORE_INL_H_
#else
#define ELL_KERNELS_STORE_INL_H_
#endif

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "hwy/cache_control.h"
#include "hwy/highway.h"
#include "kernels/shade-inl.h"
#include "kernels/trace_tile.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Background (zero bytes, in 8-bit and float alike) for `count` pixels from element
// `offset` of the frame: vector stores in line, no call (a memset call spills the packet's
// vectors around it). In a non-temporal frame whole aligned cache lines (64-byte vectors)
// are streamed, as StorePackedRgba8 streams its pixels: an ordinary store reads the line
// from memory first; the kernel ends with hwy::FlushStream(). PERF: BM_Frame/*/canonical*/16384
HWY_INLINE void ClearPixels(const PixelBuffer& out, std::ptrdiff_t offset, std::size_t count) {
  const std::size_t elem = out.ElementBytes();
  const std::size_t bytes = count * out.channels * elem;
  std::uint8_t* HWY_RESTRICT dst = static_cast<std::uint8_t*>(out.data) + offset * elem;
  const hn::ScalableTag<std::uint8_t> d;
  const hn::CappedTag<std::uint8_t, 16> d16;
  std::size_t i = 0;
  if (StreamsWholeLine(d, out.non_temporal, dst))
    for (; i + kCacheLine <= bytes; i += kCacheLine) hn::Stream(hn::Zero(d), d, dst + i);
  for (; i + hn::Lanes(d) <= bytes; i += hn::Lanes(d)) hn::StoreU(hn::Zero(d), d, dst + i);
  for (; i + hn::Lanes(d16) <= bytes; i += hn::Lanes(d16)) hn::StoreU(hn::Zero(d16), d16, dst + i);
  if (i < bytes) std::memset(dst + i, 0, bytes - i);  // a packet cut by the tile's edge
}

// A pixel's bytes repeated: byte j is pixel[j % pixel bytes]. kPatternPeriod is a whole
// number of pixels (3, 4, 12 or 16 bytes) and of vectors (16, 32 or 64 bytes), so a row
// that begins on a pixel has byte i equal to pattern[i % kPatternPeriod], and a vector of
// the row read from there (the array holds one more vector) is whole.
constexpr std::size_t kPatternPeriod = 192;
struct PixelPattern {
  HWY_ALIGN std::uint8_t bytes[kPatternPeriod + 64];
  bool zero = true;
  PixelPattern(const std::uint8_t* pixel, std::size_t pixel_bytes) {
    for (std::size_t j = 0; j < pixel_bytes; ++j) zero = zero && pixel[j] == 0;
    std::memcpy(bytes, pixel, pixel_bytes);
    for (std::size_t have = pixel_bytes; have < sizeof bytes; have *= 2)  // whole pixels
      std::memcpy(bytes + have, bytes, std::min(have, sizeof bytes - have));
  }
};

// i += by and phase += by, the phase kept below kPatternPeriod (phase = i % kPatternPeriod).
HWY_INLINE void Advance(std::size_t by, std::size_t& i, std::size_t& phase) {
  i += by, phase += by;
  if (phase >= kPatternPeriod) phase -= kPatternPeriod;
}

// Writes [dst, dst + bytes) of a row that begins on a pixel with the pattern. kStream: non-
// temporal stores wherever dst is 16-byte aligned, whole vectors where it is aligned to them
// (a 64-byte stream writes a cache line at once: on long runs twice as fast as four 16-byte
// ones), ordinary stores for the unaligned ends; the lines are never read from memory first,
// and the caller ends with hwy::FlushStream(). Else ordinary unaligned vector stores.
template <bool kStream>
HWY_INLINE void WritePattern(std::uint8_t* HWY_RESTRICT dst, std::size_t bytes,
                             const PixelPattern& pattern) {
  const hn::CappedTag<std::uint8_t, 16> d16;
  const hn::ScalableTag<std::uint8_t> d;
  const std::size_t n16 = hn::Lanes(d16), n = hn::Lanes(d);
  static_assert(kPatternPeriod % 16 == 0 && HWY_MAX_BYTES <= 64);
  const std::uint8_t* p = pattern.bytes;
  std::size_t i = 0, phase = 0;  // phase = i % kPatternPeriod
  if constexpr (kStream) {
    const auto misalignment = [dst](std::size_t at, std::size_t to) {
      return (to - (reinterpret_cast<std::uintptr_t>(dst) + at) % to) % to;
    };
    const std::size_t head = std::min(bytes, misalignment(0, n16));
    std::memcpy(dst, p, head);
    Advance(head, i, phase);
    for (const std::size_t wide = std::min(bytes, i + misalignment(i, n)); i + n16 <= wide;
         Advance(n16, i, phase))
      hn::Stream(hn::LoadU(d16, p + phase), d16, dst + i);
    // Whole periods: their vectors loaded once, then only stores (on AVX3 a period is three
    // lines, seven instructions a loop, where the loop below takes about seven a line: a
    // load, the store and the phase's update). PERF:
    // BM_FrameOverFloor/canonical-unlit/16384/threads:1 (stream_ms against memset_ms)
    constexpr std::size_t kVectors = kPatternPeriod / hn::MaxLanes(d);  // 3, 6 or 12
    if constexpr (kVectors <= 12) {  // (not HWY_SCALAR's one-byte vectors)
      hn::Vec<decltype(d)> period[kVectors];
      for (std::size_t k = 0; k < kVectors; ++k)
        period[k] = hn::LoadU(d, p + (phase + k * n) % kPatternPeriod);
      for (; i + kPatternPeriod <= bytes; i += kPatternPeriod)  // (phase unchanged)
        for (std::size_t k = 0; k < kVectors; ++k) hn::Stream(period[k], d, dst + i + k * n);
    }
    for (; i + n <= bytes; Advance(n, i, phase)) hn::Stream(hn::LoadU(d, p + phase), d, dst + i);
    for (; i + n16 <= bytes; Advance(n16, i, phase))
      hn::Stream(hn::LoadU(d16, p + phase), d16, dst + i);
  } else {
    for (; i + n <= bytes; Advance(n, i, phase)) hn::StoreU(hn::LoadU(d, p + phase), d, dst + i);
  }
  std::memcpy(dst + i, p + phase, bytes - i);
}

// Columns [x0, x1) of rows [y0, y1) all one pixel (out.channels elements of out.type). In a
// non-temporal frame a row run of at least kStreamRunBytes is streamed (WritePattern), or
// with `stream_runs` false written with ordinary vector stores, which some machines run
// faster in some of their phases (FillPolicy); shorter runs share cache lines with the
// tiles beside them, and streaming part of a line costs more than reading it. Zero bytes
// of the other runs go through memset, but not a long run's: at its size glibc's memset is
// rep stosb, no faster here than streaming and slower than ordinary vector stores
// (BM_FrameOverFloor's memset_ms). PERF: BM_Formula/*/canonical*/16384, most of whose
// frame is the background of tiles without candidates, and BM_Ours/random1000 at 4096^2,
// whose empty tiles are single ones between candidate tiles.
void FillRectImpl(const PixelBuffer& out, int x0, int x1, int y0, int y1,
                  const std::uint8_t* pixel, bool stream_runs) {
  const std::size_t elem = out.ElementBytes();
  const std::size_t bytes = std::size_t(x1 - x0) * out.channels * elem;
  const PixelPattern pattern(pixel, out.channels * elem);
  const bool long_run = LongRun(out, x0, x1);
  const bool stream = long_run && stream_runs;
  for (int y = y0; y < y1; ++y) {
    std::uint8_t* row = static_cast<std::uint8_t*>(out.data) +
                        ((y - out.y_origin) * out.row_stride + x0 * out.channels) * elem;
    if (stream)
      WritePattern<true>(row, bytes, pattern);
    else if (pattern.zero && !long_run)
      std::memset(row, 0, bytes);
    else
      WritePattern<false>(row, bytes, pattern);
  }
  if (stream) hwy::FlushStream();  // visible to other threads once written
}

// The background: zero bytes, in 8-bit and float alike.
void ClearRectImpl(const PixelBuffer& out, int x0, int x1, int y0, int y1, bool stream_runs) {
  const std::uint8_t zero[4 * sizeof(float)] = {};
  FillRectImpl(out, x0, x1, y0, y1, zero, stream_runs);
}

// Columns [x0, x1) of rows [y0, y1) all the colour of unlit candidate `id`, alpha 1.
void FillUnlitRectImpl(const FrameConstants& f, const PixelBuffer& out, int x0, int x1, int y0,
                       int y1, std::uint32_t id, bool stream_runs) {
  std::uint8_t pixel[4 * sizeof(float)];
  if (out.type == PixelType::kU8) {
    const std::int32_t rgb = f.unlit_rgb8[id];
    const std::uint8_t p8[4] = {std::uint8_t(rgb), std::uint8_t(rgb >> 8),
                                std::uint8_t(rgb >> 16), 255};
    std::memcpy(pixel, p8, sizeof p8);
  } else {
    const float* rgb = f.unlit_f[id].rgb;
    const float p32[4] = {rgb[0], rgb[1], rgb[2], 1.0f};
    std::memcpy(pixel, p32, sizeof p32);
  }
  FillRectImpl(out, x0, x1, y0, y1, pixel, stream_runs);
}

// 8-bit pixels, `count` of them from `dst` (`channels` 3 or 4), from lanes packed R | G << 8
// | B << 16 (`rgb`; the top byte is not read: RGB8 leaves it unstored, RGBA8 sets it to 255):
// background (all zero) where a lane missed (`hit_i`; kAllHit: none did), alpha 255 where
// it hit. The lit colours (StoreLit) and the plan's unlit ones (FrameConstants::unlit_rgb8)
// alike.
template <bool kAllHit = false, class DI, class MI, class VI = hn::Vec<DI>>
HWY_INLINE void StorePacked8(DI di, const PixelBuffer& out, std::uint8_t* HWY_RESTRICT dst,
                             int channels, std::size_t count, MI hit_i, VI rgb) {
  if (channels == 4) rgb = hn::Or(rgb, hn::Set(di, kAlpha8));
  if constexpr (!kAllHit) rgb = hn::IfThenElseZero(hit_i, rgb);
  if (channels == 4)
    StorePackedRgba8(di, count, rgb, out.non_temporal, dst);
  else
    StorePackedRgb8(di, count, rgb, dst);
}

// Lit colours of `count` pixels to the frame from element `offset`, interleaved: black
// where no lane hit (`hit_i`), alpha = coverage, quantized for 8-bit frames.
// kAllHit: every lane hit (a covered tile), so no lane is masked. kU8Channels 3 or 4: the
// frame is known to be 8-bit with that many channels, so only that store is compiled in
// (a loop that stores no other way holds no other store's constants); 0: as `out` says.
template <bool kAllHit = false, int kU8Channels = 0, class D, class V = hn::Vec<D>,
          class MI = hn::Mask<hn::RebindToSigned<D>>>
HWY_INLINE void StoreLit(D d, const PixelBuffer& out, std::ptrdiff_t offset, std::size_t count,
                         MI hit_i, V red, V green, V blue) {
  const hn::RebindToSigned<D> di;
  const auto hit = hn::RebindMask(d, hit_i);
  if (kU8Channels != 0 || out.type == PixelType::kU8) {
    // Packed R | G << 8 | B << 16, its top byte R's 0x4B (Quantize; G's and B's are shifted
    // out), which StorePacked8 does not read; the lanes that missed are cleared there whole,
    // one operation where clearing their colours took three.
    const auto rgb = hn::Or(hn::Or(Quantize(d, red), hn::ShiftLeft<8>(Quantize(d, green))),
                            hn::ShiftLeft<16>(Quantize(d, blue)));
    StorePacked8<kAllHit>(di, out, static_cast<std::uint8_t*>(out.data) + offset,
                          kU8Channels == 0 ? out.channels : kU8Channels, count, hit_i, rgb);
  } else {
    if constexpr (!kAllHit) {
      red = hn::IfThenElseZero(hit, red);
      green = hn::IfThenElseZero(hit, green);
      blue = hn::IfThenElseZero(hit, blue);
    }
    StorePixels(d, out.channels, count, red, green, blue,
                hn::IfThenElseZero(hit, hn::Set(d, 1.0f)), static_cast<float*>(out.data) + offset);
  }
}

// Asks for the lines of rows [y0, y1) x columns [x0, x1) of a frame beyond the caches
// (non-temporal) ahead of their stores: an ordinary store there first reads its line from
// memory, and once the store queue is full of such misses the core waits; a prefetch
// (hwy::Prefetch, prefetcht0: the line comes in exclusive when no other core holds it, so
// the store needs no second request) a row group ahead overlaps those reads with the
// group's shading. PERF: BM_FrameOverFloor/canonical/16384
HWY_INLINE void PrefetchRows(const PixelBuffer& out, int x0, int x1, int y0, int y1) {
  if (!out.non_temporal) return;
  const std::size_t elem = out.ElementBytes();
  for (int y = y0; y < y1; ++y) {
    const auto* row = static_cast<const std::uint8_t*>(out.data) +
                      ((y - out.y_origin) * out.row_stride + x0 * out.channels) * elem;
    const std::size_t bytes = std::size_t(x1 - x0) * out.channels * elem;
    const std::uintptr_t first = reinterpret_cast<std::uintptr_t>(row) / kCacheLine;
    const std::uintptr_t last = (reinterpret_cast<std::uintptr_t>(row) + bytes - 1) / kCacheLine;
    for (std::uintptr_t line = first; line <= last; ++line)
      hwy::Prefetch(reinterpret_cast<const std::uint8_t*>(line * kCacheLine));
  }
}

// Copies `bytes` from `src` to `dst`, which lie at the same offset within a cache line:
// non-temporal stores of the whole lines between, ordinary ones (memcpy) for the parts of
// lines at the ends, which the pixels beside them share; the caller ends with
// hwy::FlushStream(). For rows staged in the caches on their way into a frame beyond them.
HWY_INLINE void StreamCopy(std::uint8_t* HWY_RESTRICT dst, const std::uint8_t* HWY_RESTRICT src,
                           std::size_t bytes) {
  const hn::ScalableTag<std::uint8_t> d8;
  const std::size_t n = hn::Lanes(d8);
  const std::size_t to_line = reinterpret_cast<std::uintptr_t>(dst) % kCacheLine;
  const std::size_t head = std::min(bytes, (kCacheLine - to_line) % kCacheLine);
  std::memcpy(dst, src, head);
  std::size_t i = head;
  for (; i + kCacheLine <= bytes; i += kCacheLine)
    for (std::size_t k = 0; k < kCacheLine; k += n)
      hn::Stream(hn::Load(d8, src + i + k), d8, dst + i + k);
  std::memcpy(dst + i, src + i, bytes - i);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_STORE_INL_H_
