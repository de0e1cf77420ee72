// Per-target: unlit TilePath::kLone tiles of 8-bit frames, a packet a discriminant, a
// compare and a store (UnlitLoneRows, whose comment says when it is taken and what it
// assumes). Included by trace_tile.cpp after hwy/highway.h, once per target; the include
// guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_LONE_ROWS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_LONE_ROWS_INL_H_
#undef ELL_KERNELS_LONE_ROWS_INL_H_
#else
#define ELL_KERNELS_LONE_ROWS_INL_H_
#endif

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "hwy/highway.h"
#include "kernels/quadric-inl.h"
#include "kernels/store-inl.h"
#include "kernels/trace_tile.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// TilePath::kLone, unlit: an 8-bit edge tile of a lone ellipsoid (the tile's only
// candidate, near-only: every lane its discriminant covers is a hit at its near root,
// beyond the window): a pixel is
// the plan's colour where disc >= 0 and background elsewhere, so a packet is its
// discriminant, a compare and a store, with no scan of the list, no PixelDirection in
// double and no winner to merge. The pair loop's deferred candidate gives the same bytes,
// tests and hits (TestLoneEdgeTilesAreThePairLoops): the same rows in pairs, the same
// packets tested (Overlaps), the same discriminant. Most edge tiles of the canonical frame
// are lone. PERF: BM_CanonicalTiles/avx3/unlit, BM_FrameOverFloor/canonical-unlit/16384
template <int kChannels>
HWY_INLINE void UnlitLoneRows(const FrameConstants& f, const TileJob& job, std::uint32_t id,
                              TileCounts& counts) {
  const hn::ScalableTag<float> d;
  using V = hn::Vec<decltype(d)>;
  const hn::RebindToSigned<decltype(d)> di;
  const std::size_t lanes = hn::Lanes(d);
  const V lane_index = hn::Iota(d, 0.0f);
  const PixelQuadricF& p = f.pixel_quadric_f[id];
  const CandidateBounds& bounds = f.bounds[id];
  const PixelBuffer& out = job.out;
  const auto colour = hn::Set(di, f.unlit_rgb8[id]);
  PrefetchRows(out, job.x0, job.x1, job.y0, std::min(job.y0 + 2, job.y1));
  for (int y = job.y0; y < job.y1; y += 2) {
    if (y + 2 < job.y1) PrefetchRows(out, job.x0, job.x1, y + 2, std::min(y + 4, job.y1));
    const int rows = std::min(2, job.y1 - y);
    const PixelRow terms[2] = {PixelRowTerms(p, float(y) - p.ye),
                               PixelRowTerms(p, float(y + rows - 1) - p.ye)};
    for (int x = job.x0; x < job.x1; x += int(lanes)) {
      const std::size_t count = std::min<std::size_t>(lanes, std::size_t(job.x1 - x));
      const bool tested = Overlaps(bounds, x, x + int(count), y, y + rows);
      const V u = hn::Sub(hn::Add(lane_index, hn::Set(d, float(x))), hn::Set(d, p.xe));
      for (int r = 0; r < rows; ++r) {
        auto hit = hn::FirstN(di, tested ? count : 0);
        if (tested)
          hit = hn::And(hit, hn::RebindMask(di, hn::Ge(PixelRowDisc(d, p, u, terms[r]),
                                                       hn::Zero(d))));
        StorePacked8(di, out,
                     static_cast<std::uint8_t*>(out.data) +
                         (y + r - out.y_origin) * out.row_stride + x * kChannels,
                     kChannels, count, hit, colour);
        counts.hits += hn::CountTrue(di, hit);
      }
      if (tested) counts.tests += count * std::size_t(rows);
    }
  }
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_LONE_ROWS_INL_H_
