// Per-target: the rows in step, lit TilePath::kCovered and kLone tiles eight rows at a time
// (ShadeCoveredRows, whose comment says when it is taken and what it assumes). Included by
// trace_tile.cpp after hwy/highway.h, once per target; the include guard flips with
// HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_COVERED_ROWS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_COVERED_ROWS_INL_H_
#undef ELL_KERNELS_COVERED_ROWS_INL_H_
#else
#define ELL_KERNELS_COVERED_ROWS_INL_H_
#endif

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "hwy/highway.h"
#include "kernels/quadric-inl.h"
#include "kernels/shade-inl.h"
#include "kernels/store-inl.h"
#include "kernels/trace_tile.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The rows in step (TilePath::kCovered and kLone, lit): a covered tile of an RGB8 frame under
// a camera whose pixel grid follows the axes (AxisCamera), its cover well conditioned (the
// cheap normal), eight rows at a time. Every packet's only candidate is the cover, near-
// only, and every pixel a hit at its near root, so a packet is that root (NearRoot: no far
// root, no t >= 1 test), its shading with the normal facing the viewer (no flip) and its
// store (no masks), and eight packets are shaded in step (ShadeLitSole) where the pair loop
// has two. The rows left over (a tile cut by the frame's edge or a band) go to that loop,
// which tests and flips as for any tile. Eight rows is what the registers hold without
// spilling. PERF: BM_CanonicalTiles/*/lit. The packets' directions are AxisDirs, 23 vectors
// fewer than LaneDirs, which on targets with 16 vector registers spill; on AVX3 it pays
// because the shading reads its per-ellipsoid values where it uses them (Reread), which
// leaves the registers it frees to the packets. Only the RGB8 store is compiled in
// (StoreLit), so the loop holds no other store's constants. RGBA and float frames, other
// cameras and ill-conditioned covers take the pair loop. kMasked (kLone): ellipsoid `id` is
// the tile's only candidate but need not cover it (an edge tile of a lone ellipsoid): a lane
// hits where its discriminant is >= 0, as in the pair loop, whose rule for which packets
// test it is kept too (a pair of rows, a packet wide, overlapping its rectangle; the others
// are background untested), and the misses are stored as background (PERF:
// BM_CanonicalTiles/avx3/lit, BM_FrameOverFloor/canonical/16384 kernel_ms). Returns the
// first row left over.
template <bool kRefine, class Lights, bool kMasked>
HWY_NOINLINE int ShadeCoveredRows(const FrameConstants& f, const TileJob& job, std::uint32_t id,
                                  TileCounts& counts) {
  constexpr std::size_t kRows = 8;
  using DF = hn::ScalableTag<float>;
  using DI = hn::RebindToSigned<DF>;
  const DF d;
  using V = hn::Vec<DF>;
  const DI di;
  const std::size_t lanes = hn::Lanes(d);
  const V lane_index = hn::Iota(d, 0.0f);
  const CandidateBounds& bounds = f.bounds[id];
  const SoleShade sole(f, id);  // read where used, not held in registers (Reread)
  const PixelQuadricF& p = f.pixel_quadric_f[id];
  const PixelBuffer& out = job.out;
  const auto all_hit = hn::FirstN(di, lanes);
  // Packet r's first direction, as the pair loop's: PixelDirection for even rows, the row
  // above's + dy for odd ones.
  const auto first_direction = [&](int x, int y, std::size_t r, const glm::dvec3& above) {
    return r % 2 == 0 ? PixelDirection(f, x, y) : above + f.dir_dy;
  };
  constexpr int kU8Channels = 3;
  using Dirs = AxisDirs<DF, kRows>;
  OneLightTerms<kRows> one;  // a frame with one light: its dot products
  one.record = OneLightFor(f, id);
  // An RGB8 frame beyond the caches (non-temporal): a row group's pixels are staged in the
  // caches, up to kStagedRowPixels of each row at a time, and copied into the frame with
  // non-temporal stores of their whole lines (StreamCopy), which are not read from memory
  // first as the packets' ordinary 48-byte stores had them read (their prefetches, a group
  // ahead, doubled the memory traffic of these pixels). RGBA8 packets stream their own
  // lines (StorePackedRgba8). PERF: BM_FrameOverFloor/canonical/16384 (kernel_ms)
  constexpr int kStagePixels = kStagedRowPixels;
  constexpr std::size_t kStageStride =
      (kStagePixels * 3 + 2 * kCacheLine - 1) / kCacheLine * kCacheLine;
  const bool stage = out.non_temporal;
  alignas(64) std::uint8_t staged[kRows * kStageStride];
  PixelBuffer stage_out = out;
  stage_out.data = staged;
  int y0 = job.y0;
  if (!stage) PrefetchRows(out, job.x0, job.x1, y0, std::min(y0 + int(kRows), job.y1));
  for (; y0 + int(kRows) <= job.y1; y0 += int(kRows)) {
    if (!stage)
      PrefetchRows(out, job.x0, job.x1, y0 + int(kRows), std::min(y0 + 2 * int(kRows), job.y1));
    // Each row's terms, once for the row group: the packets read them where they use them
    // (Reread), as broadcasts from memory into the FMAs, where each packet had formed them
    // again (four scalar FMAs and three broadcasts a packet). PERF: BM_CanonicalTiles/avx3/lit
    PixelRow rows[kRows];
    for (std::size_t r = 0; r < kRows; ++r) rows[r] = PixelRowTerms(p, float(y0 + int(r)) - p.ye);
    Dirs dirs;
    {  // each row's y and z, the same at every column
      glm::dvec3 first;
      for (std::size_t r = 0; r < kRows; ++r) {
        first = first_direction(job.x0, y0 + int(r), r, first);
        dirs.SetRow(r, float(first.y), float(first.z));
        if (one.record) {
          one.p_inv2_row[r] = dirs.RowLin(r, one.record->p_inv2);
          one.neg2p_row[r] = dirs.RowLin(r, f.lights_f[0].neg2_position);
        }
      }
      dirs.SetScales(sole.i2);
    }
    for (int cx0 = job.x0, cx1; cx0 < job.x1; cx0 = cx1) {
      cx1 = stage ? std::min(job.x1, cx0 + kStagePixels) : job.x1;
      // Where row r's pixel x goes: the frame, or its row of the stage at the same offset
      // within a cache line as in the frame.
      const PixelBuffer& dst = stage ? stage_out : out;
      std::uint8_t* frame_row[kRows];
      std::ptrdiff_t row_offset[kRows];  // of column cx0 in dst
      for (std::size_t r = 0; r < kRows; ++r) {
        const std::ptrdiff_t in_frame = (y0 + int(r) - out.y_origin) * out.row_stride +
                                        cx0 * kU8Channels;
        frame_row[r] = static_cast<std::uint8_t*>(out.data) + in_frame;
        row_offset[r] = stage ? std::ptrdiff_t(r * kStageStride +
                                               reinterpret_cast<std::uintptr_t>(frame_row[r]) %
                                                   kCacheLine)
                              : in_frame;
      }
      for (int x = cx0; x < cx1; x += int(lanes)) {
        const std::size_t count = std::min<std::size_t>(lanes, std::size_t(cx1 - x));
        const V u = hn::Sub(hn::Add(lane_index, hn::Set(d, float(x))), hn::Set(d, p.xe));
        PacketArray<DF, kRows> t, facing, red, green, blue;
        {  // x the same in every row (y and z ignored: found above)
          V dir_x, unused_y, unused_z;
          PacketDirections(d, f, PixelDirection(f, x, y0), dir_x, unused_y, unused_z);
          dirs.x.Set(0, dir_x);
        }
        // kMasked: which of the group's row pairs test the candidate, as the pair loop's
        // rectangle test decides.
        const int x_end = x + int(count);
        bool tested[kRows / 2];
        std::size_t tested_rows = 0;
        for (std::size_t q = 0; q < kRows / 2; ++q) {
          const int y = y0 + 2 * int(q);
          tested[q] = !kMasked || Overlaps(bounds, x, x_end, y, y + 2);
          tested_rows += tested[q] ? 2 : 0;
        }
        if (kMasked && tested_rows == 0) {  // background, untested
          for (std::size_t r = 0; r < kRows; ++r)
            StoreLit<false, kU8Channels>(d, dst, row_offset[r] + (x - cx0) * kU8Channels, count,
                                         hn::FirstN(di, 0), hn::Zero(d), hn::Zero(d),
                                         hn::Zero(d));
          continue;
        }
        const PixelRow* row = Reread(rows);
        PacketArray<DI, kRows> hit;  // (kMasked) the rows' hit masks as vectors
        HWY_UNROLL(8)
        for (std::size_t r = 0; r < kRows; ++r) {
          const V disc = PixelRowDisc(d, p, u, row[r]);
          if constexpr (kMasked)
            hit.Set(r, hn::VecFromMask(di, hn::And(hn::RebindMask(di, hn::Ge(disc, hn::Zero(d))),
                                                   tested[r / 2] ? all_hit : hn::FirstN(di, 0))));
          // (facing: PixelNormalFacing; where disc < 0, NaN, masked at the store)
          V facing_r;
          t.Set(r, NearRoot(d, p, u, row[r], disc, facing_r));
          facing.Set(r, facing_r);
        }
        const auto hit_mask = [&](std::size_t r) HWY_ATTR {
          if constexpr (kMasked) return hn::MaskFromVec(hit.Get(r));
          return all_hit;
        };
        // The directions' row terms are read where they are used (Reread), as broadcasts
        // into the FMAs: left to the compiler, it hoists them out of this loop as whole
        // vectors kept on the stack. PERF: BM_CanonicalTiles/avx3/lit
        ShadeLitSole<kRefine, true, kRows, Lights>(
            d, f, sole, *Reread(&dirs), one, facing, t, red, green, blue);
        HWY_UNROLL(8)
        for (std::size_t r = 0; r < kRows; ++r)
          StoreLit<!kMasked, kU8Channels>(d, dst, row_offset[r] + (x - cx0) * kU8Channels,
                                          count, hit_mask(r), red.Get(r), green.Get(r),
                                          blue.Get(r));
        counts.tests += tested_rows * count;
        if constexpr (kMasked) {
          for (std::size_t r = 0; r < kRows; ++r)
            counts.hits += hn::CountTrue(di, hn::And(hit_mask(r), hn::FirstN(di, count)));
        } else {
          counts.hits += kRows * count;
        }
      }
      if (stage)
        for (std::size_t r = 0; r < kRows; ++r)
          StreamCopy(frame_row[r], staged + row_offset[r], std::size_t(cx1 - cx0) * kU8Channels);
    }
  }
  return y0;
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_COVERED_ROWS_INL_H_
