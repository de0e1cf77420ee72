// The SIMD tile kernel: the switch on the plan's TilePath and the pair loop (TraceTileT),
// with the other paths in their own -inl.h (store-inl.h: the fills and stores;
// covered_rows-inl.h; lone_rows-inl.h). The only dispatching source (Highway's skeleton.cc
// order): this file is compiled once per SIMD target by hwy/foreach_target.h; the HWY_ONCE
// part at the end holds the plain C++ interface of kernels/trace_tile.h, which picks a
// target by value (SelectKernel, SimdKernel).
#include "kernels/trace_tile.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/trace_tile.cpp"  // relative to the include path
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h, which re-includes this file once per target.
#include "hwy/cache_control.h"
#include "hwy/highway.h"
#include "kernels/covered_rows-inl.h"
#include "kernels/lone_rows-inl.h"
#include "kernels/quadric-inl.h"
#include "kernels/shade-inl.h"
#include "kernels/store-inl.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

#if HWY_ARCH_X86
static_assert(HWY_MAX_BYTES / sizeof(float) <= kMaxPacketLanes, "packets within kMaxPacketLanes");
#endif

double ApproxRsqrtErrorImpl() { return ApproxRsqrtError(); }

// The scene index of each lane's winner (CandidateBounds::index), -1 where there is none.
template <class DI, class VI = hn::Vec<DI>>
HWY_INLINE VI SceneIndex(DI di, const CandidateBounds* bounds, VI id) {
  static_assert(sizeof(CandidateBounds) == 6 * sizeof(std::int32_t));
  const auto* base = reinterpret_cast<const std::int32_t*>(&bounds[0].index);
  const VI valid = hn::Max(id, hn::Zero(di));
  const VI offset = hn::Add(hn::ShiftLeft<2>(valid), hn::ShiftLeft<1>(valid));  // 6 id
  return hn::IfThenElse(hn::Gt(id, hn::Set(di, -1)), hn::GatherIndex(di, base, offset),
                        hn::Set(di, -1));
}

// The winner other than `first` when the hit lanes have exactly two, else -1.
template <class D, class VI, class M>
HWY_INLINE int SecondWinner(D d, VI id_best, M hit, int first) {
  const hn::RebindToSigned<D> di;
  const auto other = hn::And(hit, hn::RebindMask(d, hn::Ne(id_best, hn::Set(di, first))));
  const int second =
      int(hn::ExtractLane(id_best, std::size_t(hn::FindFirstTrue(d, other))));
  const auto rest = hn::And(other, hn::RebindMask(d, hn::Ne(id_best, hn::Set(di, second))));
  return hn::AllFalse(d, rest) ? second : -1;
}

// Shades and stores one packet of `count` pixels starting at (x, y), given its closest hits.
// `sole` >= 0: the only candidate that covered a lane, so every hit lane's winner (known
// without reading a lane back). Returns how many of its pixels hit.
template <Formula kFormula, bool kRefine, class D, class V = hn::Vec<D>,
          class VI = hn::Vec<hn::RebindToSigned<D>>>
HWY_INLINE std::size_t FinishPacket(D d, const FrameConstants& f, const TileJob& job, int x,
                                    int y, V lane_x, std::size_t count, V dir_x, V dir_y,
                                    V dir_z, V t_best, VI id_best, int sole) {
  const hn::RebindToSigned<D> di;
  const PixelBuffer& out = job.out;
  // Lanes past `count` (a packet cut by the tile's edge) are not this tile's pixels: they
  // count as misses, so only the tile's own pixels decide how the packet is shaded (its
  // winners broadcast or gathered, which normal). Else a culled frame, whose extra lanes see
  // only the tile's candidates, and brute force, whose see every ellipsoid, could shade a
  // pixel by different paths, a rounding apart. 1.0.3 has no integer Ge.
  const auto hit_i = hn::And(hn::Gt(id_best, hn::Set(di, -1)), hn::FirstN(di, count));
  const auto hit = hn::RebindMask(d, hit_i);

  if (job.aux.id) {  // winners by scene index (CandidateBounds::index)
    const std::ptrdiff_t at = (y - job.aux.y_origin) * job.aux.row_stride + x;
    HWY_ALIGN std::int32_t ids[hn::MaxLanes(di)];
    HWY_ALIGN float ts[hn::MaxLanes(d)];
    hn::Store(SceneIndex(di, f.bounds.data(), id_best), di, ids);
    hn::Store(t_best, d, ts);
    std::memcpy(job.aux.id + at, ids, count * sizeof(std::int32_t));
    if (job.aux.t) std::memcpy(job.aux.t + at, ts, count * sizeof(float));
  }

  // No lane hit: background (all zero bits, in 8-bit and float alike) costs a store.
  const std::ptrdiff_t offset = (y - out.y_origin) * out.row_stride + x * out.channels;
  if (hn::AllFalse(d, hit)) {
    ClearPixels(out, offset, count);
    return 0;
  }

  // Colour of the lanes that hit; black elsewhere.
  V red = hn::Zero(d), green = hn::Zero(d), blue = hn::Zero(d);
  // One winner for every hit lane (the common case inside an ellipsoid's disc)? Then its
  // record is broadcast instead of gathered. Reading a lane back costs a store-forwarding
  // stall: only when the candidate loop does not know. PERF: BM_Formula/*/canonical*/16384
  const int first =
      sole >= 0 ? sole : int(hn::ExtractLane(id_best, std::size_t(hn::FindFirstTrue(d, hit))));
  // Gathers read a winner in every lane: a lane that missed reads the first hit lane's, so
  // it fetches no other record and its values (masked out of the colour) cannot sway
  // a decision made across the packet (ShadeLit's choice of normal formula).
  const VI index = hn::IfThenElse(hit_i, id_best, hn::Set(di, first));
  const bool uniform =
      sole >= 0 || hn::AllTrue(d, hn::Or(hn::Not(hit),
                                         hn::RebindMask(d, hn::Eq(id_best, hn::Set(di, first)))));
  if (f.mode == ShadeMode::kLit) {
    // Two winners (a silhouette between two ellipsoids): shading each with broadcast records
    // and blending is cheaper than gathering every field for both. PERF: BM_Ours/random100000
    const int second = uniform ? -1 : SecondWinner(d, id_best, hit, first);
    if (second >= 0) {
      V r2, g2, b2;
      ShadeLit<kFormula, kRefine>(d, f, lane_x, float(y), dir_x, dir_y, dir_z, t_best, index,
                                  first, red, green, blue);
      ShadeLit<kFormula, kRefine>(d, f, lane_x, float(y), dir_x, dir_y, dir_z, t_best, index,
                                  second, r2, g2, b2);
      const auto is_second = hn::RebindMask(d, hn::Eq(id_best, hn::Set(di, second)));
      red = hn::IfThenElse(is_second, r2, red);
      green = hn::IfThenElse(is_second, g2, green);
      blue = hn::IfThenElse(is_second, b2, blue);
    } else {
      ShadeLit<kFormula, kRefine>(d, f, lane_x, float(y), dir_x, dir_y, dir_z, t_best,
                                  hn::ShiftLeft<4>(index), uniform ? first : -1, red, green,
                                  blue);
    }
    StoreLit(d, out, offset, count, hit_i, red, green, blue);
    return hn::CountTrue(d, hn::And(hit, hn::FirstN(d, count)));
  } else if (out.type == PixelType::kU8) {
    // Unlit 8-bit: the plan's double-precision quantized diffuse (docs/contract.md "Colour").
    StorePacked8(di, out, static_cast<std::uint8_t*>(out.data) + offset, out.channels, count,
                 hit_i,
                 uniform ? hn::Set(di, f.unlit_rgb8[std::size_t(first)])
                         : hn::GatherIndex(di, f.unlit_rgb8.data(), index));
    return hn::CountTrue(d, hn::And(hit, hn::FirstN(d, count)));
  } else {
    // Unlit float: the plan's float diffuse.
    const float* base = &f.unlit_f[0].rgb[0];
    const VI index4 = hn::ShiftLeft<2>(index);
    red = hn::IfThenElseZero(hit, hn::GatherIndex(d, base, index4));
    green = hn::IfThenElseZero(hit, hn::GatherIndex(d, base + 1, index4));
    blue = hn::IfThenElseZero(hit, hn::GatherIndex(d, base + 2, index4));
  }

  // Float: interleaved stores, alpha = coverage.
  StorePixels(d, out.channels, count, red, green, blue, hn::IfThenElseZero(hit, hn::Set(d, 1.0f)),
              static_cast<float*>(out.data) + offset);
  return hn::CountTrue(d, hn::And(hit, hn::FirstN(d, count)));
}

// One tile, by the path the plan names for it (TilePath): cleared, filled, the lone rows,
// the rows in step, or (TilePath::kGeneral, and every row those leave) the pair loop: the
// tile in packets of Lanes(d) consecutive pixels of a row (SoA: one vector per
// direction component), two rows at a time: each candidate's constants are broadcast once
// for both packets, and the two independent quadratics keep the FP pipes busy.
// Per packet pair: closest visible hit over the candidates whose rectangle overlaps it,
// stopping once every lane's hit is nearer than the next candidate can be; then shading
// of the lanes that hit and interleaved stores.
template <Formula kFormula, bool kRefine>
TileCounts TraceTileT(const FrameConstants& f, const TileJob& job) {
  const hn::ScalableTag<float> d;
  using V = hn::Vec<decltype(d)>;
  const hn::RebindToSigned<decltype(d)> di;
  using VI = hn::Vec<decltype(di)>;
  const std::size_t lanes = hn::Lanes(d);
  const V lane_index = hn::Iota(d, 0.0f);
  const V inf = hn::Set(d, std::numeric_limits<float>::infinity());
  const QuadricF* quadrics = f.quadric_f.data();
  const PixelQuadricF* pixel_quadrics = f.pixel_quadric_f.data();
  const CandidateBounds* bounds = f.bounds.data();
  const V one = hn::Set(d, 1.0f);
  const bool lit = f.mode == ShadeMode::kLit;
  TileCounts counts;
  // The plan's path for the tile (TilePath), the general one in the reference mode.
  const TilePath path = job.reference ? TilePath::kGeneral : job.path;
  switch (path) {
    case TilePath::kBackground:  // nothing can cover the tile: no ray test
      ClearRectImpl(job.out, job.x0, job.x1, job.y0, job.y1, true);
      return counts;
    case TilePath::kCovered:
      if (lit) break;  // below: solved and shaded with no scan
      // Unlit: its colour (one candidate hits every pixel).
      FillUnlitRectImpl(f, job.out, job.x0, job.x1, job.y0, job.y1, job.candidates[0], true);
      counts.hits = std::uint64_t(job.x1 - job.x0) * std::uint64_t(job.y1 - job.y0);
      return counts;
    case TilePath::kLone:
      if constexpr (kFormula == Formula::kPixel) {
        // Lit: the rows in step below; float: the pair loop.
        if (lit || job.out.type != PixelType::kU8) break;
        if (job.out.channels == 4)
          UnlitLoneRows<4>(f, job, job.candidates[0], counts);
        else
          UnlitLoneRows<3>(f, job, job.candidates[0], counts);
        if (job.out.non_temporal) hwy::FlushStream();  // lines streamed by StorePackedRgba8
        return counts;
      }
      break;
    case TilePath::kGeneral:
      break;
  }
  // The tile's candidate rectangles in SoA, a block of kScanBlock list entries at a time:
  // every packet pair scans its tile's list for rectangles that overlap it, and one vector
  // compare tests Lanes(di) of them where a scalar scan branched on each (a crowded list's
  // hottest loop: BM_Ours/random1000000). A list within one block is loaded once per tile,
  // its records prefetched then; longer lists are reloaded block by block for every pair.
  // Padding lanes hold an empty rectangle.
  constexpr std::size_t kScanBlock = 512;
  constexpr std::size_t kScanWords = kScanBlock / 64;
  constexpr std::size_t kScanSize = kScanBlock + hn::MaxLanes(di);
  HWY_ALIGN std::int32_t scan_x0[kScanSize], scan_x1[kScanSize], scan_y0[kScanSize],
      scan_y1[kScanSize];
  const std::size_t lanes_i = hn::Lanes(di);
  std::size_t loaded = ~std::size_t(0);  // list index where the loaded block begins
  // Entries of the block that begins at list index `begin`.
  const auto block_size = [&](std::size_t begin) {
    return std::min(kScanBlock, job.num_candidates - begin);
  };
  const auto load_block = [&](std::size_t begin) HWY_ATTR {
    const std::size_t n = block_size(begin);
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t id = job.candidates[begin + k];
      const CandidateBounds& b = bounds[id];
      scan_x0[k] = b.x0, scan_x1[k] = b.x1, scan_y0[k] = b.y0, scan_y1[k] = b.y1;
      hwy::Prefetch(&pixel_quadrics[id]);
    }
    for (std::size_t k = n; k < (n + lanes_i - 1) / lanes_i * lanes_i; ++k)
      scan_x0[k] = scan_y0[k] = std::numeric_limits<std::int32_t>::max(),
      scan_x1[k] = scan_y1[k] = std::numeric_limits<std::int32_t>::min();
    loaded = begin;
  };
  // Words of the block's bits (64 entries a word).
  const auto block_words = [&](std::size_t begin) { return (block_size(begin) + 63) / 64; };
  // Bit k of words: entry begin + k's rectangle overlaps columns [x, x_end), rows
  // [y, y_end). Returns whether any does.
  const auto scan = [&](std::size_t begin, int x, int x_end, int y, int y_end,
                        std::uint64_t* words) HWY_ATTR {
    if (loaded != begin) load_block(begin);
    const std::size_t n = block_size(begin);
    const VI vx = hn::Set(di, x), vx_end = hn::Set(di, x_end), vy = hn::Set(di, y),
             vy_end = hn::Set(di, y_end);
    std::uint64_t any = 0;
    for (std::size_t w = 0; w * 64 < n; ++w) {
      std::uint64_t word = 0;  // in a register: no store to reload per chunk
      for (std::size_t c = 64 * w; c < std::min(n, 64 * w + 64); c += lanes_i) {
        const auto overlaps =
            hn::And(hn::And(hn::Lt(hn::Load(di, scan_x0 + c), vx_end),
                            hn::Gt(hn::Load(di, scan_x1 + c), vx)),
                    hn::And(hn::Lt(hn::Load(di, scan_y0 + c), vy_end),
                            hn::Gt(hn::Load(di, scan_y1 + c), vy)));
        std::uint8_t bytes[8] = {};
        hn::StoreMaskBits(di, overlaps, bytes);
        std::uint64_t bits;
        std::memcpy(&bits, bytes, sizeof bits);
        word |= bits << (c % 64);
      }
      words[w] = word;
      any |= word;
    }
    return any != 0;
  };

  // A lit covered tile whose cover is well conditioned: eight rows at a time in an RGB8
  // frame under an axis camera (ShadeCoveredRows); the rows left over, and the other
  // frames, go to the pair loop (whose scan finds the cover alone).
  int y_pairs = job.y0;  // where the pair loop begins
  const bool covered = kFormula == Formula::kPixel && path == TilePath::kCovered;
  // An edge tile of a lone ellipsoid (its only candidate, near-only, well conditioned, not
  // covering the tile) goes the same way with the misses masked (kMasked).
  const bool lone = kFormula == Formula::kPixel && lit && path == TilePath::kLone;
  const std::uint32_t sole_id = covered || lone ? job.candidates[0] : 0;
  if constexpr (kFormula == Formula::kPixel) {  // (covered and lone are kPixel's)
    if ((covered || lone) && lit && job.out.type == PixelType::kU8 && job.out.channels == 3 &&
        AxisCamera(f) && f.shade_geom_f[sole_id].kappa < kCheapNormalKappa) {
      const bool one_bounded = f.lights_f.size() == 1 && f.h_bounded;
      const auto rows = [&](auto lights) HWY_ATTR {
        using Lights = decltype(lights);
        return lone ? ShadeCoveredRows<kRefine, Lights, true>(f, job, sole_id, counts)
                    : ShadeCoveredRows<kRefine, Lights, false>(f, job, sole_id, counts);
      };
      y_pairs = one_bounded ? rows(OneBoundedLight()) : rows(AnyLights());
    }
  }

  if (y_pairs < job.y1)
    PrefetchRows(job.out, job.x0, job.x1, y_pairs, std::min(y_pairs + 2, job.y1));
  for (int y = y_pairs; y < job.y1; y += 2) {
    if (y + 2 < job.y1) PrefetchRows(job.out, job.x0, job.x1, y + 2, std::min(y + 4, job.y1));
    const bool two_rows = y + 1 < job.y1;  // else packet B repeats A and is not stored
    const int y_last = two_rows ? y + 1 : y;
    for (int x = job.x0; x < job.x1; x += int(lanes)) {
      const std::size_t count = std::min<std::size_t>(lanes, std::size_t(job.x1 - x));
      const int x_end = x + int(count);
      // The candidates whose rectangle overlaps this packet pair; none: background.
      std::uint64_t words[kScanWords];
      const bool any = scan(0, x, x_end, y, y_last + 1, words);
      if (!any && job.num_candidates <= kScanBlock && !job.reference) {
        for (int row = y; row <= y_last; ++row)
          ClearPixels(job.out, (row - job.out.y_origin) * job.out.row_stride + x * job.out.channels,
                      count);
        continue;
      }
      const glm::dvec3 first_a = PixelDirection(f, x, y);
      const glm::dvec3 first_b = two_rows ? first_a + f.dir_dy : first_a;
      V ax, ay, az, bx, by, bz;
      PacketDirections(d, f, first_a, ax, ay, az);
      PacketDirections(d, f, first_b, bx, by, bz);
      const V ax2 = hn::Mul(ax, ax), ay2 = hn::Mul(ay, ay), az2 = hn::Mul(az, az);
      const V bx2 = hn::Mul(bx, bx), by2 = hn::Mul(by, by), bz2 = hn::Mul(bz, bz);
      const V lane_x = hn::Add(lane_index, hn::Set(d, float(x)));  // exact: x < 2^24
      const float row_a = float(y), row_b = float(y_last);

      // [doc:simd-candidates]
      // Closest hit over the candidates, in ascending t_min order.
      V t_a = inf, t_b = inf;
      VI id_a = hn::Set(di, -1), id_b = id_a;
      std::size_t tested = 0;
      std::uint32_t max_index_so_far = 0;
      int sole = -1;  // the one candidate merged so far, -1 before any, -2 after two
      // Keeps the nearer of (t_a, id_a) and candidate id's roots, per lane. Visible (t >= 1)
      // and closer; NaN lanes fail every comparison. Equal t goes to the lower scene index:
      // a candidate with a higher one than every candidate before it loses every tie by
      // keeping the strict comparison; only one that comes after a higher index (depth order
      // is not index order) needs the tie test, and only a lane that ties reads its winner's
      // scene index (a gather: ties are rare).
      const auto merge = [&](std::uint32_t id, V ta, V tb) HWY_ATTR {
        sole = sole == -1 ? int(id) : -2;
        const VI vid = hn::Set(di, int(id));
        auto closer_a = hn::Lt(ta, t_a), closer_b = hn::Lt(tb, t_b);
        const std::uint32_t index = bounds[id].index;
        if (index < max_index_so_far) {
          const auto tie_a = hn::Eq(ta, t_a), tie_b = hn::Eq(tb, t_b);
          if (!hn::AllFalse(d, hn::Or(tie_a, tie_b))) {
            const VI vindex = hn::Set(di, int(index));
            const auto lower_a = hn::Lt(vindex, SceneIndex(di, bounds, id_a));
            const auto lower_b = hn::Lt(vindex, SceneIndex(di, bounds, id_b));
            closer_a = hn::Or(closer_a, hn::And(tie_a, hn::RebindMask(d, lower_a)));
            closer_b = hn::Or(closer_b, hn::And(tie_b, hn::RebindMask(d, lower_b)));
          }
        }
        max_index_so_far = std::max(max_index_so_far, index);
        closer_a = hn::And(closer_a, hn::Ge(ta, one));
        closer_b = hn::And(closer_b, hn::Ge(tb, one));
        t_a = hn::IfThenElse(closer_a, ta, t_a);
        t_b = hn::IfThenElse(closer_b, tb, t_b);
        id_a = hn::IfThenElse(hn::RebindMask(di, closer_a), vid, id_a);
        id_b = hn::IfThenElse(hn::RebindMask(di, closer_b), vid, id_b);
      };
      // kPixel's discriminants of candidate id for both rows: 1 sub + 2 x 2 FMA for the pair.
      const auto pixel_discs = [&](std::uint32_t id, V& disc_a, V& disc_b) HWY_ATTR {
        const PixelQuadricF& p = pixel_quadrics[id];
        const V u = hn::Sub(lane_x, hn::Set(d, p.xe));
        disc_a = PixelRowDisc(d, p, u, row_a - p.ye);
        disc_b = PixelRowDisc(d, p, u, row_b - p.ye);
      };
      // kPixel's candidate roots of candidate id for both rows from their discriminants,
      // merged.
      const auto pixel_roots = [&](std::uint32_t id, V disc_a, V disc_b) HWY_ATTR {
        const PixelQuadricF& p = pixel_quadrics[id];
        // A lane may hit it: its shading records, cold in a big scene, on their way while
        // the packet's other candidates are tested (unlit's 4-byte colours gain nothing).
        // PERF: BM_Ours/random1000000/lit
        if (lit) {
          hwy::Prefetch(&f.shade_f[id]);
          hwy::Prefetch(&f.shade_geom_f[id]);
        }
        const V u = hn::Sub(lane_x, hn::Set(d, p.xe));
        merge(id, PixelRowRoot<kFormula>(d, p, u, row_a - p.ye, ax2, ay2, az2, disc_a),
              PixelRowRoot<kFormula>(d, p, u, row_b - p.ye, bx2, by2, bz2, disc_b));
      };
      // Unlit kPixel defers the roots of the first candidate that covers a lane when it is
      // near-only (every covered lane a hit): if no other candidate covers a lane of the
      // pair, its coverage is its disc >= 0 mask and the colour needs no root. While one is
      // deferred no early exit can fire, so only tiles with at most kDeferList candidates
      // defer. PERF: BM_Ours/random100000/unlit (a crowded list loses more early exits than
      // it saves roots) and BM_Formula/*/canonical-unlit/16384.
      constexpr std::size_t kDeferList = 4;
      const bool may_defer =
          f.mode == ShadeMode::kUnlit && !job.reference && job.num_candidates <= kDeferList;
      constexpr std::uint32_t kNone = ~0u;
      std::uint32_t deferred = kNone;
      V deferred_a = hn::Zero(d), deferred_b = hn::Zero(d);
      const auto solve_deferred = [&]() HWY_ATTR {
        pixel_roots(deferred, deferred_a, deferred_b);
        deferred = kNone;
      };
      // Tests list entry k, whose rectangle overlaps the pair. False: the pair is done.
      const auto visit = [&](std::size_t k) HWY_ATTR {
        const std::uint32_t id = job.candidates[k];
        // Every lane already holds a hit nearer than this candidate (and all after it) can
        // be: done. Strict, so a tie at t_min is still tested. Hits have t >= 1, so a
        // candidate with t_min <= 1 can never end the loop: no vector test for it.
        const float t_min = bounds[id].t_min;
        if (deferred == kNone && t_min > 1.0f &&
            hn::AllTrue(d, hn::Lt(hn::Max(t_a, t_b), hn::Set(d, t_min))))
          return false;
        ++tested;
        const V zero = hn::Zero(d);
        if constexpr (kFormula == Formula::kPixel) {
          // Discriminant from the pixel polynomial; a pair whose every lane misses costs no
          // more (the common case in a tile list).
          V disc_a, disc_b;
          pixel_discs(id, disc_a, disc_b);
          if (hn::AllFalse(d, hn::Or(hn::Ge(disc_a, zero), hn::Ge(disc_b, zero)))) return true;
          if (deferred != kNone) solve_deferred();
          if (may_defer && pixel_quadrics[id].near_only != 0.0f &&
              hn::AllFalse(d, hn::Lt(hn::Min(t_a, t_b), inf))) {
            deferred = id, deferred_a = disc_a, deferred_b = disc_b;
            return true;
          }
          pixel_roots(id, disc_a, disc_b);
        } else {
          const QuadricF& q = quadrics[id];
          V a_a, nb_a, a_b, nb_b;
          QuadraticAB(d, ax, ay, az, ax2, ay2, az2, q.inv2, q.neg_io, a_a, nb_a);
          QuadraticAB(d, bx, by, bz, bx2, by2, bz2, q.inv2, q.neg_io, a_b, nb_b);
          const V disc_a = DirectionDisc<kFormula>(d, ax, ay, az, a_a, nb_a, q);
          const V disc_b = DirectionDisc<kFormula>(d, bx, by, bz, a_b, nb_b, q);
          // No lane can hit (NaN-aware): skip sqrt and division.
          if (hn::AllFalse(d, hn::Or(hn::Ge(disc_a, zero), hn::Ge(disc_b, zero)))) return true;
          merge(id, CandidateRoot<kFormula>(d, a_a, nb_a, disc_a, q.c),
                CandidateRoot<kFormula>(d, a_b, nb_b, disc_b, q.c));
        }
        return true;
      };
      // The overlapping entries in list order, block by block (block 0 is scanned above).
      bool more = true;
      for (std::size_t begin = 0; more && begin < job.num_candidates; begin += kScanBlock) {
        if (begin > 0) scan(begin, x, x_end, y, y_last + 1, words);
        for (std::size_t w = 0, used = block_words(begin); more && w < used; ++w)
          for (std::uint64_t bits = words[w]; more && bits != 0; bits &= bits - 1)
            more = visit(begin + 64 * w + hwy::Num0BitsBelowLS1Bit_Nonzero64(bits));
      }
      if (deferred != kNone) {
        // The only candidate covering the pair, every covered lane a hit: no root.
        const VI vid = hn::Set(di, int(deferred));
        id_a = hn::IfThenElse(hn::RebindMask(di, hn::Ge(deferred_a, hn::Zero(d))), vid, id_a);
        id_b = hn::IfThenElse(hn::RebindMask(di, hn::Ge(deferred_b, hn::Zero(d))), vid, id_b);
        sole = int(deferred);
      }
      // [/doc:simd-candidates]
      counts.tests += tested * count * (two_rows ? 2 : 1);
      // A lit pair whose every hit lane has the one, well-conditioned winner `sole`, both
      // rows with hits (inside an ellipsoid's disc): its two packets shaded in step.
      if (lit && two_rows && sole >= 0 && !job.reference &&
          (kFormula != Formula::kPixel ||
           f.shade_geom_f[std::size_t(sole)].kappa < kCheapNormalKappa)) {
        const auto hit_a = hn::Gt(id_a, hn::Set(di, -1)), hit_b = hn::Gt(id_b, hn::Set(di, -1));
        if (!hn::AllFalse(di, hit_a) && !hn::AllFalse(di, hit_b)) {
          using Packets = PacketArray<hn::ScalableTag<float>, 2>;
          LaneDirs<hn::ScalableTag<float>, 2> dirs;
          dirs.Set(0, ax, ay, az), dirs.Set(1, bx, by, bz);
          Packets t, facing;
          t.Set(0, t_a), t.Set(1, t_b);
          OneLightTerms<2> one;  // a frame with one light: its dot products
          if constexpr (kFormula == Formula::kPixel) {
            const std::size_t id = std::size_t(sole);
            one.record = OneLightFor(f, id);
            if (one.record) {
              const PixelQuadricF& p = pixel_quadrics[id];
              const bool far_root = f.shade_geom_f[id].far_root > 0;
              const V u = hn::Sub(lane_x, hn::Set(d, p.xe));
              facing.Set(0, PixelNormalFacing(d, p, far_root, u, row_a - p.ye, t_a, ax2, ay2, az2));
              facing.Set(1, PixelNormalFacing(d, p, far_root, u, row_b - p.ye, t_b, bx2, by2, bz2));
            }
          }
          Packets red, green, blue;
          ShadeLitSole<kRefine, false, 2>(d, f, SoleShade(f, std::uint32_t(sole)), dirs, one,
                                          facing, t, red, green, blue);
          const PixelBuffer& out = job.out;
          const std::ptrdiff_t offset = (y - out.y_origin) * out.row_stride + x * out.channels;
          StoreLit(d, out, offset, count, hit_a, red.Get(0), green.Get(0), blue.Get(0));
          StoreLit(d, out, offset + out.row_stride, count, hit_b, red.Get(1), green.Get(1),
                   blue.Get(1));
          const auto first_n = hn::FirstN(di, count);
          counts.hits += hn::CountTrue(di, hn::And(hit_a, first_n)) +
                         hn::CountTrue(di, hn::And(hit_b, first_n));
          continue;
        }
      }
      counts.hits +=
          FinishPacket<kFormula, kRefine>(d, f, job, x, y, lane_x, count, ax, ay, az, t_a, id_a,
                                          sole);
      if (two_rows)
        counts.hits += FinishPacket<kFormula, kRefine>(d, f, job, x, y + 1, lane_x, count, bx,
                                                       by, bz, t_b, id_b, sole);
    }
  }
  if (job.out.non_temporal) hwy::FlushStream();  // lines streamed by StorePackedRgba8, ClearPixels
  return counts;
}

// One instantiation per formula and shading variant, picked once per tile.
TileCounts TraceTileImpl(const FrameConstants& f, const TileJob& job) {
  switch (f.formula) {
    case Formula::kLagrange:
      return TraceTileT<Formula::kLagrange, true>(f, job);
    case Formula::kTextbook:
      return TraceTileT<Formula::kTextbook, true>(f, job);
    case Formula::kPixel:
      break;
  }
  return UseApproxRsqrt(f, ApproxRsqrtError()) ? TraceTileT<Formula::kPixel, false>(f, job)
                                               : TraceTileT<Formula::kPixel, true>(f, job);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "kernels/scalar.h"
#include "src/base/simd_targets.h"

namespace ell {
namespace {

// Every compiled target's entry points, best first.
const TargetFn<TileKernel> kTraceTile[] = ELL_TARGET_TABLE(TraceTileImpl);
const TargetFn<ClearRectFn> kClearRect[] = ELL_TARGET_TABLE(ClearRectImpl);
const TargetFn<FillUnlitRectFn> kFillUnlitRect[] = ELL_TARGET_TABLE(FillUnlitRectImpl);
const TargetFn<double (*)()> kApproxRsqrtError[] = ELL_TARGET_TABLE(ApproxRsqrtErrorImpl);

// Lower-case target name; Highway's SCALAR target becomes "hwy-scalar", apart from our
// "scalar" reference path.
std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Label(std::int64_t target) {
  const std::string s = Lower(hwy::TargetName(target));
  return s == "scalar" ? "hwy-scalar" : s;
}

// Compiled targets (HWY_TARGETS), best first: Highway numbers better x86 targets lower.
std::vector<std::int64_t> CompiledTargets() {
  std::vector<std::int64_t> targets;
  for (std::int64_t bits = HWY_TARGETS; bits != 0; bits &= bits - 1)
    targets.push_back(bits & ~(bits - 1));
  return targets;
}

// The fills of `target` (0: the best supported) into k.
void SetFills(Kernel& k, std::int64_t target) {
  k.clear = ForTarget(kClearRect, target);
  k.fill_unlit = ForTarget(kFillUnlitRect, target);
}

}  // namespace

Kernel SimdKernel(std::int64_t target) {
  if (target == 0) target = BestTarget();
  Kernel k;
  k.trace = ForTarget(kTraceTile, target);
  if (!k.trace)
    throw std::invalid_argument(std::string("the SIMD target ") + hwy::TargetName(target) +
                                " is not compiled into this program");
  SetFills(k, target);
  k.family = KernelFamily::kSimd;
  k.target = target;
  k.approx_rsqrt_error = ForTarget(kApproxRsqrtError, target)();
  k.name = Label(target);
  return k;
}

std::vector<std::string> CompiledTargetNames() {
  std::vector<std::string> names;
  for (std::int64_t t : CompiledTargets()) names.push_back(Label(t));
  return names;
}

std::vector<std::string> SupportedTargetNames() {
  std::vector<std::string> names;
  const std::int64_t supported = SupportedCompiledTargets();
  for (std::int64_t t : CompiledTargets())
    if (supported & t) names.push_back(Label(t));
  return names;
}

Kernel SelectKernel(const std::string& simd) {
  const std::string name = Lower(simd);
  if (name == "scalar" || name == "scalar-double" || name == "scalar-float") {
    Kernel k;
    const bool dbl = name != "scalar-float";
    k.trace = dbl ? &scalar::TraceTile<double> : &scalar::TraceTile<float>;
    k.family = dbl ? KernelFamily::kScalarDouble : KernelFamily::kScalarFloat;
    k.target = BestTarget();
    SetFills(k, k.target);
    k.name = dbl ? "scalar-double" : "scalar-float";
    return k;
  }
  if (name == "auto") return SimdKernel(0);
  const std::string wanted = name == "avx512" ? "avx3" : name;
  for (std::int64_t t : CompiledTargets()) {
    if (Label(t) != wanted) continue;
    if (!(SupportedCompiledTargets() & t))
      throw std::invalid_argument("--simd " + simd + ": this CPU does not support " +
                                  hwy::TargetName(t));
    return SimdKernel(t);
  }
  throw std::invalid_argument("unknown --simd path '" + simd + "' (known: " + [] {
    std::string s;
    for (const std::string& n : KernelNames()) s += (s.empty() ? "" : ", ") + n;
    return s;
  }() + ")");
}

std::vector<std::string> KernelNames() {
  std::vector<std::string> names{"auto", "scalar", "scalar-float"};
  for (const std::string& n : CompiledTargetNames()) names.push_back(n);
  return names;
}

}  // namespace ell
#endif  // HWY_ONCE
