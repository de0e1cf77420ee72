// The plan's per-ellipsoid loops, a vector of ellipsoids at a time (plan_vectors.h).
// Compiled once per SIMD target by hwy/foreach_target.h (as kernels/trace_tile.cpp is);
// the HWY_ONCE part at the end is the plain interface, which dispatches once per call.
#include "src/plan/plan_vectors.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include <glm/geometric.hpp>

#include "src/plan/frame_plan.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "src/plan/plan_vectors.cpp"  // relative to the include path
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h, which re-includes this file once per target.
#include "hwy/cache_control.h"
#include "hwy/highway.h"
#include "src/base/quantize.h"

#ifndef ELL_PLAN_VECTORS_ONCE
#define ELL_PLAN_VECTORS_ONCE
namespace ell {

float LowerBoundF(double t) {
  const double lowered = t * (1.0 - 1e-6);
  float f = float(lowered);
  if (double(f) > lowered) f = std::nextafter(f, 0.0f);
  return f;
}

}  // namespace ell
#endif

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<double>;
using VD = hn::Vec<D>;
constexpr std::size_t kMaxLanes = hn::MaxLanes(D());

// A 3-vector of lanes with glm's operations in glm's order of evaluation (glm::dot sums
// x + y, then z), so each lane forms the bits the scalar expression would.
struct V3 {
  VD x, y, z;
};
HWY_INLINE V3 Splat(const glm::dvec3& v) {
  const D d;
  return {hn::Set(d, v.x), hn::Set(d, v.y), hn::Set(d, v.z)};
}
HWY_INLINE V3 operator+(const V3& a, const V3& b) {
  return {hn::Add(a.x, b.x), hn::Add(a.y, b.y), hn::Add(a.z, b.z)};
}
HWY_INLINE V3 operator-(const V3& a, const V3& b) {
  return {hn::Sub(a.x, b.x), hn::Sub(a.y, b.y), hn::Sub(a.z, b.z)};
}
HWY_INLINE V3 operator*(const V3& a, const V3& b) {
  return {hn::Mul(a.x, b.x), hn::Mul(a.y, b.y), hn::Mul(a.z, b.z)};
}
HWY_INLINE V3 operator*(const V3& a, VD s) {
  return {hn::Mul(a.x, s), hn::Mul(a.y, s), hn::Mul(a.z, s)};
}
HWY_INLINE VD Dot(const V3& a, const V3& b) {
  return hn::Add(hn::Add(hn::Mul(a.x, b.x), hn::Mul(a.y, b.y)), hn::Mul(a.z, b.z));
}
HWY_INLINE V3 Cross(const V3& a, const V3& b) {
  return {hn::Sub(hn::Mul(a.y, b.z), hn::Mul(b.y, a.z)),
          hn::Sub(hn::Mul(a.z, b.x), hn::Mul(b.z, a.x)),
          hn::Sub(hn::Mul(a.x, b.y), hn::Mul(b.x, a.y))};
}
// std::clamp's comparisons, lane by lane.
HWY_INLINE VD Clamp(VD v, VD lo, VD hi) {
  return hn::IfThenElse(hn::Lt(v, lo), lo, hn::IfThenElse(hn::Lt(hi, v), hi, v));
}

// Scene values of the ellipsoids at `index`, gathered.
struct Gathered {
  V3 centre, axes;
};
HWY_INLINE Gathered Gather(const Ellipsoids& e, const std::int32_t* index) {
  const D d;
  const hn::Rebind<std::int32_t, D> d32;
  const hn::Rebind<std::int64_t, D> d64;
  const auto vi = hn::PromoteTo(d64, hn::Load(d32, index));
  const auto at = hn::Add(hn::ShiftLeft<2>(vi), hn::ShiftLeft<1>(vi));  // 6 doubles a record
  const double* base = &e.geometry[0].centre.x;
  const auto field = [&](int k) { return hn::GatherIndex(d, base + k, at); };
  return {{field(0), field(1), field(2)}, {field(3), field(4), field(5)}};
}

// screen_bounds.cpp's SlopeRange, lane by lane: the extreme slopes m along `axis` of the
// planes through the eye that touch the ellipsoid; `ok` where they exist and are finite.
struct Slopes {
  VD lo, hi;
  hn::Mask<D> ok;
};
HWY_INLINE Slopes SlopeRange(const glm::dvec3& axis, const glm::dvec3& look, const V3& delta,
                             const V3& a2, VD q) {
  const D d;
  const VD p = Dot(Splat(axis), delta);
  const VD R = Dot(a2, Splat(axis * axis)), S = Dot(a2, Splat(axis * look)),
           T = Dot(a2, Splat(look * look));
  const VD qa = hn::Sub(hn::Mul(q, q), T), qb = hn::Sub(hn::Mul(p, q), S),
           qc = hn::Sub(hn::Mul(p, p), R);
  const VD disc = hn::Sub(hn::Mul(qb, qb), hn::Mul(qa, qc));
  const VD root = hn::Sqrt(disc);
  const VD lo = hn::Div(hn::Sub(qb, root), qa), hi = hn::Div(hn::Add(qb, root), qa);
  const auto ok = hn::And(hn::And(hn::Gt(qa, hn::Zero(d)), hn::Ge(disc, hn::Zero(d))),
                          hn::And(hn::IsFinite(lo), hn::IsFinite(hi)));
  return {lo, hi, ok};
}

// screen_bounds.cpp's PixelRange: pixel index range [lo, hi) whose centres can fall inside
// window coordinates [s_lo, s_hi], grown by `margin` pixels.
HWY_INLINE void PixelRange(VD s_lo, VD s_hi, double extent, int pixels, double margin,
                           VD& lo, VD& hi) {
  const D d;
  const VD half = hn::Set(d, 0.5), e = hn::Set(d, extent), n = hn::Set(d, double(pixels));
  const VD k_lo = hn::Sub(hn::Sub(hn::Mul(hn::Add(hn::Div(s_lo, e), half), n), half),
                          hn::Set(d, margin));
  const VD k_hi = hn::Add(hn::Sub(hn::Mul(hn::Add(hn::Div(s_hi, e), half), n), half),
                          hn::Set(d, margin));
  lo = Clamp(hn::Floor(k_lo), hn::Zero(d), n);
  hi = Clamp(hn::Add(hn::Ceil(k_hi), hn::Set(d, 1.0)), hn::Zero(d), n);
}

void FillBoundsImpl(const Ellipsoids& e, const glm::dvec3& eye_pos, const ViewBasis& view,
                    double window_distance, int width, int height, std::size_t begin,
                    std::size_t end, CandidateBounds* bounds) {
  const D d;
  const hn::Rebind<std::int32_t, D> d32;
  const std::size_t lanes = hn::Lanes(d);
  constexpr double kMargin = 1.0;  // ComputeScreenBounds' default margin_px
  alignas(64) std::int32_t index[kMaxLanes], rect[4][kMaxLanes];
  alignas(64) double t_min[kMaxLanes];
  const VD zero = hn::Zero(d), one = hn::Set(d, 1.0), wd = hn::Set(d, window_distance);
  const V3 eye = Splat(eye_pos), look = Splat(view.look);
  for (std::size_t i0 = begin; i0 < end; i0 += lanes) {
    const std::size_t count = std::min(lanes, end - i0);
    for (std::size_t j = 0; j < lanes; ++j)  // a short batch repeats its last ellipsoid
      index[j] = std::int32_t(i0 + std::min(j, count - 1));
    const Gathered g = Gather(e, index);
    const V3 delta = g.centre - eye;
    const VD q = Dot(look, delta);
    const V3 na = look * g.axes;
    const VD depth_half = hn::Sqrt(Dot(na, na));
    const VD far_depth = hn::Add(q, depth_half), near_depth = hn::Sub(q, depth_half);
    // Wholly behind the eye plane (t_min stays 1), or wholly nearer than the window.
    const auto behind = hn::Le(far_depth, zero);
    const auto hidden = hn::Or(behind, hn::Lt(far_depth, wd));
    const VD t = hn::Div(near_depth, wd);
    hn::Store(hn::IfThenElse(hn::Or(behind, hn::Not(hn::Lt(one, t))), one, t), d, t_min);
    const V3 a2 = g.axes * g.axes;
    const Slopes xs = SlopeRange(view.right, view.look, delta, a2, q);
    const Slopes ys = SlopeRange(view.down, view.look, delta, a2, q);
    // Contains the eye or crosses the eye plane: the whole frame.
    const auto full = hn::Or(hn::Le(near_depth, zero), hn::Not(hn::And(xs.ok, ys.ok)));
    VD x0, x1, y0, y1;
    PixelRange(hn::Mul(wd, xs.lo), hn::Mul(wd, xs.hi), view.window_width, width, kMargin, x0,
               x1);
    PixelRange(hn::Mul(wd, ys.lo), hn::Mul(wd, ys.hi), view.window_height, height, kMargin, y0,
               y1);
    const VD w = hn::Set(d, double(width)), h = hn::Set(d, double(height));
    x0 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, zero, x0));
    y0 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, zero, y0));
    x1 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, w, x1));
    y1 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, h, y1));
    const VD sides[4] = {x0, y0, x1, y1};
    for (int r = 0; r < 4; ++r) hn::Store(hn::DemoteTo(d32, sides[r]), d32, rect[r]);
    for (std::size_t j = 0; j < count; ++j)
      bounds[i0 + j] = {rect[0][j], rect[1][j], rect[2][j], rect[3][j], LowerBoundF(t_min[j]),
                        std::uint32_t(i0 + j)};
  }
}

// A batch's float fields, field-major (field k of lane j at [k][j]), streamed lane by lane
// into the 64-byte records (StreamLane).
struct alignas(64) Staged {
  float pixel[16][kMaxLanes];
  float geom[16][kMaxLanes];
  float shade[16][kMaxLanes];  // ShadeF: o' and 1/A here, the material per lane
  float direction[16][kMaxLanes];
  float one_light[4][kMaxLanes];  // OneLightF
  double doubles[7][kMaxLanes];  // o'_x, o'_y, o'_z, 1/A_x, 1/A_y, 1/A_z, c
};

// PixelQuadricF's fields by position (its 16 floats in declaration order).
enum PixelField : int { kXe, kYe, kQ0, kQu, kQv, kQuu, kQuv, kQvv, kInv2, kNb0 = kInv2 + 3,
                        kNbu, kNbv, kC, kNearOnly };
static_assert(offsetof(PixelQuadricF, nb0) == kNb0 * sizeof(float) &&
              offsetof(PixelQuadricF, near_only) == kNearOnly * sizeof(float));

HWY_INLINE void Put(float (*rows)[kMaxLanes], int field, VD v) {
  const hn::Rebind<float, D> df;
  hn::Store(hn::DemoteTo(df, v), df, rows[field]);
}

// Lanes' records: scene values gathered by index, the quadric's coefficients formed in
// double. The arithmetic is PixelQuadricF's and ShadeGeomF's documentation
// (src/plan/float_records.h): with d'(u, v) = de + u h + v k (de the expansion point's d',
// h = dx / A, k = dy / A) and L = d' x o' = le + u (h x o') + v (k x o'),
// disc = |d'|^2 - |L|^2 expands into six coefficients and -b = -d'.o' into three.
// `to_lights` (lit plans, job.num_balls runs of Lanes(d) doubles): per light, each lane's
// smallest |C - M| - max(axes) so far (ShadeExtremes::AddNearest's q), in SIMD: a scalar
// pass was a visible part of the plan. PERF: BM_Plan/random1000000
HWY_INLINE void FormBatch(const RecordJob& job, const FrameConstants& f,
                          const std::int32_t* index, Staged& s, double* to_lights) {
  const D d;
  const Gathered g = Gather(*job.scene, index);
  const V3 &centre = g.centre, &axes = g.axes;
  const VD reach = hn::Max(axes.x, hn::Max(axes.y, axes.z));  // the bounding ball's radius
  if (to_lights) {
    for (std::size_t k = 0; k < job.num_balls; ++k) {
      const V3 to = centre - Splat(job.balls[k].centre);
      double* run = to_lights + k * hn::Lanes(d);
      hn::StoreU(hn::Min(hn::LoadU(d, run), hn::Sub(hn::Sqrt(Dot(to, to)), reach)), d, run);
    }
  }
  const VD one = hn::Set(d, 1.0), zero = hn::Zero(d);
  const V3 eye = Splat(f.eye), look = Splat(job.look);
  const V3 inv{hn::Div(one, axes.x), hn::Div(one, axes.y), hn::Div(one, axes.z)};
  const V3 o = (eye - centre) * inv;
  const VD c = hn::Sub(Dot(o, o), one);
  const VD kappa = hn::Max(hn::Abs(o.x), hn::Max(hn::Abs(o.y), hn::Abs(o.z)));  // max |o'_k|

  // Expansion point: the centre's projection in pixel coordinates (D = dir00 + x dx + y dy
  // scaled onto the window), clamped to the frame; the frame's middle when the centre is
  // not in front of the eye.
  const double window = glm::dot(f.dir00, job.look);  // every D has this depth
  const V3 to_centre = centre - eye;
  const VD depth = Dot(to_centre, look);
  const auto in_front =
      hn::Gt(depth, hn::Mul(hn::Set(d, 1e-9), hn::Sqrt(Dot(to_centre, to_centre))));
  const V3 off = to_centre * hn::Div(hn::Set(d, window), depth) - Splat(f.dir00);
  const VD x = hn::Div(Dot(off, Splat(f.dir_dx)), hn::Set(d, glm::dot(f.dir_dx, f.dir_dx)));
  const VD y = hn::Div(Dot(off, Splat(f.dir_dy)), hn::Set(d, glm::dot(f.dir_dy, f.dir_dy)));
  const auto use = hn::And(in_front, hn::And(hn::IsFinite(x), hn::IsFinite(y)));
  const VD ex = hn::IfThenElse(use, Clamp(x, zero, hn::Set(d, double(f.width - 1))),
                               hn::Set(d, 0.5 * (f.width - 1)));
  const VD ey = hn::IfThenElse(use, Clamp(y, zero, hn::Set(d, double(f.height - 1))),
                               hn::Set(d, 0.5 * (f.height - 1)));
  const hn::Rebind<float, D> df;
  const VD xe = hn::PromoteTo(d, hn::DemoteTo(df, ex));
  const VD ye = hn::PromoteTo(d, hn::DemoteTo(df, ey));

  // [doc:pixel-polynomial]
  const V3 dx = Splat(f.dir_dx), dy = Splat(f.dir_dy);
  const V3 de = (Splat(f.dir00) + dx * xe + dy * ye) * inv;
  const V3 h = dx * inv, k = dy * inv;
  const V3 le = Cross(de, o), l1 = Cross(h, o), l2 = Cross(k, o);
  const VD two = hn::Set(d, 2.0);
  Put(s.pixel, kXe, xe), Put(s.pixel, kYe, ye);
  Put(s.pixel, kQ0, hn::Sub(Dot(de, de), Dot(le, le)));
  Put(s.pixel, kQu, hn::Mul(two, hn::Sub(Dot(de, h), Dot(le, l1))));
  Put(s.pixel, kQv, hn::Mul(two, hn::Sub(Dot(de, k), Dot(le, l2))));
  Put(s.pixel, kQuu, hn::Sub(Dot(h, h), Dot(l1, l1)));
  Put(s.pixel, kQuv, hn::Mul(two, hn::Sub(Dot(h, k), Dot(l1, l2))));
  Put(s.pixel, kQvv, hn::Sub(Dot(k, k), Dot(l2, l2)));
  // [/doc:pixel-polynomial]
  const V3 inv2 = inv * inv;
  Put(s.pixel, kInv2, inv2.x), Put(s.pixel, kInv2 + 1, inv2.y);
  Put(s.pixel, kInv2 + 2, inv2.z);
  Put(s.pixel, kNb0, hn::Neg(Dot(de, o)));
  Put(s.pixel, kNbu, hn::Neg(Dot(h, o)));
  Put(s.pixel, kNbv, hn::Neg(Dot(k, o)));
  Put(s.pixel, kC, c);
  // Nearest depth along the look direction (support function of an axis-aligned ellipsoid,
  // sqrt(sum (look_k a_k)^2) before the centre) against the window's: wholly beyond the
  // window, every visible hit is the near root; beyond it by a margin, every ray that meets
  // it hits with t >= 1 in float too.
  const V3 look_axes = look * axes;
  const VD nearest = hn::Sub(depth, hn::Sqrt(Dot(look_axes, look_axes)));
  const VD near_only_depth = hn::Set(d, (1.0 + kNearOnlyMargin) * window);
  Put(s.pixel, kNearOnly, hn::IfThenElseZero(hn::Gt(nearest, near_only_depth), one));

  if (f.mode == ShadeMode::kLit) {
    Put(s.shade, kShadeOx, o.x), Put(s.shade, kShadeOx + 1, o.y);
    Put(s.shade, kShadeOx + 2, o.z);
    Put(s.shade, kShadeIx, inv.x), Put(s.shade, kShadeIx + 1, inv.y);
    Put(s.shade, kShadeIx + 2, inv.z);
    Put(s.geom, kGeomIx, inv.x), Put(s.geom, kGeomIx + 1, inv.y);
    Put(s.geom, kGeomIx + 2, inv.z);
    Put(s.geom, kGeomXe, xe), Put(s.geom, kGeomYe, ye);
    for (int a = 0; a < 3; ++a) {
      const auto at = [a](const V3& v) { return a == 0 ? v.x : a == 1 ? v.y : v.z; };
      Put(s.geom, kGeomLe + a, at(le)), Put(s.geom, kGeomL1 + a, at(l1));
      Put(s.geom, kGeomL2 + a, at(l2));
    }
    Put(s.geom, kGeomKappa, kappa);
    Put(s.geom, kGeomFarRoot, hn::IfThenZeroElse(hn::Gt(nearest, hn::Set(d, window)), one));
  }
  if (job.direction_records) {  // QuadricF
    Put(s.direction, 0, inv2.x), Put(s.direction, 1, inv2.y), Put(s.direction, 2, inv2.z);
    Put(s.direction, 3, hn::Mul(hn::Neg(inv.x), o.x));
    Put(s.direction, 4, hn::Mul(hn::Neg(inv.y), o.y));
    Put(s.direction, 5, hn::Mul(hn::Neg(inv.z), o.z));
    Put(s.direction, 6, hn::Mul(inv.y, o.z)), Put(s.direction, 7, hn::Mul(inv.z, o.y));
    Put(s.direction, 8, hn::Mul(inv.z, o.x)), Put(s.direction, 9, hn::Mul(inv.x, o.z));
    Put(s.direction, 10, hn::Mul(inv.x, o.y)), Put(s.direction, 11, hn::Mul(inv.y, o.x));
    Put(s.direction, 12, c);
    for (int p = 13; p < 16; ++p) Put(s.direction, p, zero);
  }
  if (job.one_light) {  // OneLightF, NaN-marked where its dot products may cancel too much
    const V3 p = Splat(job.light);
    const V3 p_inv2 = p * inv2;
    const VD oi_p = Dot(o * inv, p);
    const VD limit = hn::Set(d, kFloatRecordLimit);
    auto usable = hn::Le(hn::Max(hn::Abs(p_inv2.x), hn::Max(hn::Abs(p_inv2.y), hn::Abs(p_inv2.z))),
                         limit);
    usable = hn::And(usable, hn::Le(hn::Abs(oi_p), limit));
    // OneLightRatio <= kOneLightRatio, as (|P| + |C - E| + r) <= kOneLightRatio (|P - C| - r)
    const V3 from_light = to_centre - p;
    const VD spread =
        hn::Add(hn::Add(hn::Sqrt(Dot(p, p)), hn::Sqrt(Dot(to_centre, to_centre))), reach);
    const VD near = hn::Sub(hn::Sqrt(Dot(from_light, from_light)), reach);
    usable = hn::And(usable, hn::And(hn::Gt(near, zero),
                                     hn::Le(spread, hn::Mul(hn::Set(d, kOneLightRatio), near))));
    usable = hn::And(usable, hn::Le(kappa, hn::Set(d, kOneLightKappa)));
    const VD fields[4] = {p_inv2.x, p_inv2.y, p_inv2.z,
                          hn::IfThenElse(usable, oi_p, hn::Set(d, std::nan("")))};
    for (int q = 0; q < 4; ++q) Put(s.one_light, q, fields[q]);
  }
  if (job.double_records) {  // the scalar paths' doubles
    const VD doubles[7] = {o.x, o.y, o.z, inv.x, inv.y, inv.z, c};
    for (int q = 0; q < 7; ++q) hn::Store(doubles[q], d, s.doubles[q]);
  }
}

// Lane j's field-major floats as its 16-float record, streamed: a whole cache line written
// without being read first (the plan's fresh arrays are far bigger than the caches). Returns
// whether every field is within kFloatRecordLimit (NaN is not). PERF: BM_Plan/random1000000
template <class Record>
HWY_INLINE bool StreamLane(const float (*rows)[kMaxLanes], std::size_t j, Record& record) {
  static_assert(sizeof(Record) == 16 * sizeof(float) && alignof(Record) == 64);
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const std::size_t n = hn::Lanes(df);
  float* out = reinterpret_cast<float*>(&record);
  const auto column = hn::Add(hn::Mul(hn::Iota(di, 0), hn::Set(di, int(kMaxLanes))),
                              hn::Set(di, int(j)));
  const auto limit = hn::Set(df, kFloatRecordLimit);
  bool in_range = true;
  for (std::size_t c = 0; c < 16; c += n) {
    const auto v = hn::GatherIndex(df, rows[c], column);
    in_range &= hn::AllTrue(df, hn::Le(hn::Abs(v), limit));
    hn::Stream(v, df, out + c);
  }
  return in_range;
}

std::size_t FillRecordsImpl(const RecordJob& job, FrameConstants& f, std::size_t begin,
                            std::size_t end, ShadeExtremes& extremes) {
  const D d;
  const std::size_t lanes = hn::Lanes(d);
  const Ellipsoids& e = *job.scene;
  const bool lit = f.mode == ShadeMode::kLit;
  const auto scene_index = [&](std::size_t k) {
    return job.order ? job.order[k] : std::uint32_t(k);
  };
  std::size_t out_of_range = 0;
  Staged s{};  // zeroed once: GCC cannot see that the fields a plan reads are the ones formed
  alignas(64) std::int32_t index[kMaxLanes];
  std::vector<double> to_lights(lit ? job.num_balls * lanes : 0, HUGE_VAL);
  for (std::size_t k0 = begin; k0 < end; k0 += lanes) {
    const std::size_t count = std::min(lanes, end - k0);
    if (job.only) {  // the double records of the marked ellipsoids alone
      bool any = false;
      for (std::size_t j = 0; j < count; ++j) any |= job.only[k0 + j] != 0;
      if (!any) continue;
    }
    // In tile order the scene's arrays are read at random, and the gathers of one batch
    // wait on memory: fetch the values kPrefetchAhead ellipsoids on.
    // PERF: BM_Plan/random1000000
    constexpr std::size_t kPrefetchAhead = 16;
    const std::size_t ahead_end = std::min(end, k0 + kPrefetchAhead + lanes);
    if (job.order)
      for (std::size_t k = k0 + kPrefetchAhead; k < ahead_end; ++k) {
        const std::size_t ahead = job.order[k];
        const char* geometry = reinterpret_cast<const char*>(&e.geometry[ahead]);
        hwy::Prefetch(geometry);
        hwy::Prefetch(geometry + sizeof(EllipsoidGeometry) - 1);  // 48 bytes: one or two lines
        const char* material = reinterpret_cast<const char*>(&e.material[ahead]);
        hwy::Prefetch(material);
        hwy::Prefetch(material + sizeof(Material) - 1);  // 80 bytes: two lines
      }
    for (std::size_t j = 0; j < lanes; ++j)  // a short batch repeats its last ellipsoid
      index[j] = std::int32_t(scene_index(k0 + std::min(j, count - 1)));
    FormBatch(job, f, index, s, to_lights.empty() ? nullptr : to_lights.data());

    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t k = k0 + j, i = std::size_t(index[j]);
      const Material& m = e.material[i];
      const std::array<std::uint8_t, 3> unlit8{QuantizeUnorm8(m.diffuse.x),
                                               QuantizeUnorm8(m.diffuse.y),
                                               QuantizeUnorm8(m.diffuse.z)};
      if (job.double_records && (!job.only || job.only[k])) {
        f.ox[k] = s.doubles[0][j], f.oy[k] = s.doubles[1][j], f.oz[k] = s.doubles[2][j];
        f.ix[k] = s.doubles[3][j], f.iy[k] = s.doubles[4][j], f.iz[k] = s.doubles[5][j];
        f.c[k] = s.doubles[6][j];
        f.material[k] = {m.ambient, m.diffuse, m.specular, m.n, unlit8};
      }
      if (job.only) continue;
      bool in_range = StreamLane(s.pixel, j, f.pixel_quadric_f[k]);
      if (job.direction_records) in_range &= StreamLane(s.direction, j, f.quadric_f[k]);
      const float diffuse[3] = {float(m.diffuse.x), float(m.diffuse.y), float(m.diffuse.z)};
      if (lit) {
        const glm::dvec3 ambient = m.ambient * job.ambient_light;
        for (int c = 0; c < 3; ++c) {
          s.shade[kShadeAmbient + c][j] = float(ambient[c]);
          s.shade[kShadeDiffuse + c][j] = diffuse[c];
          s.shade[kShadeSpecular + c][j] = float(m.specular[c]);
        }
        s.shade[kShadeN][j] = float(m.n);
        extremes.Add(m, job.diffuse_light, job.specular_light);
        in_range &= StreamLane(s.shade, j, f.shade_f[k]);
        in_range &= StreamLane(s.geom, j, f.shade_geom_f[k]);
        if (job.one_light)
          f.one_light_f[k] = {{s.one_light[0][j], s.one_light[1][j], s.one_light[2][j]},
                              s.one_light[3][j]};
      } else {
        f.unlit_rgb8[k] = unlit8[0] | (unlit8[1] << 8) | (unlit8[2] << 16);
        f.unlit_f[k] = {{diffuse[0], diffuse[1], diffuse[2]}, 0.0f};
      }
      out_of_range += !in_range;
      if (job.out_of_range) job.out_of_range[k] = !in_range;
    }
  }
  for (std::size_t k = 0; k < to_lights.size(); ++k)
    extremes.AddNearest(to_lights[k], job.balls[k / lanes]);
  hwy::FlushStream();  // the streamed records visible to every thread
  return out_of_range;
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "src/base/simd_targets.h"

namespace ell {

void FillBounds(const Ellipsoids& scene, const glm::dvec3& eye, const ViewBasis& view,
                double window_distance, int width, int height, std::size_t begin,
                std::size_t end, CandidateBounds* bounds, std::int64_t target) {
  static const TargetFn<decltype(&HWY_STATIC_DISPATCH(FillBoundsImpl))> kTable[] =
      ELL_TARGET_TABLE(FillBoundsImpl);
  ForTarget(kTable, target)(scene, eye, view, window_distance, width, height, begin, end,
                            bounds);
}

std::size_t FillRecords(const RecordJob& job, FrameConstants& f, std::size_t begin,
                        std::size_t end, ShadeExtremes& extremes) {
  static const TargetFn<decltype(&HWY_STATIC_DISPATCH(FillRecordsImpl))> kTable[] =
      ELL_TARGET_TABLE(FillRecordsImpl);
  return ForTarget(kTable, job.target)(job, f, begin, end, extremes);
}

}  // namespace ell
#endif  // HWY_ONCE
