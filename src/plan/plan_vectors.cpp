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

// The 3-vector maths below is written per component, a vector of lanes for each of x, y and z
// (Highway's vectors are never members of structs or arrays), in glm's order of evaluation:
// glm::dot sums x + y, then z, so each lane forms the bits the scalar expression would.
HWY_INLINE VD Dot3(VD ax, VD ay, VD az, VD bx, VD by, VD bz) {
  return hn::Add(hn::Add(hn::Mul(ax, bx), hn::Mul(ay, by)), hn::Mul(az, bz));
}
// glm::dot of a vector of lanes and a broadcast one.
HWY_INLINE VD Dot3(VD x, VD y, VD z, const glm::dvec3& b) {
  const D d;
  return Dot3(x, y, z, hn::Set(d, b.x), hn::Set(d, b.y), hn::Set(d, b.z));
}
// glm::cross(a, b) into (cx, cy, cz).
HWY_INLINE void Cross3(VD ax, VD ay, VD az, VD bx, VD by, VD bz, VD& cx, VD& cy, VD& cz) {
  cx = hn::Sub(hn::Mul(ay, bz), hn::Mul(by, az));
  cy = hn::Sub(hn::Mul(az, bx), hn::Mul(bz, ax));
  cz = hn::Sub(hn::Mul(ax, by), hn::Mul(bx, ay));
}
// std::clamp's comparisons, lane by lane.
HWY_INLINE VD Clamp(VD v, VD lo, VD hi) {
  return hn::IfThenElse(hn::Lt(v, lo), lo, hn::IfThenElse(hn::Lt(hi, v), hi, v));
}

// Field k (0-2: the centre's x, y, z; 3-5: the semi-axes') of the ellipsoids at `index`,
// gathered.
HWY_INLINE VD GatherGeometry(const Ellipsoids& e, const std::int32_t* index, int k) {
  const D d;
  const hn::Rebind<std::int32_t, D> d32;
  const hn::Rebind<std::int64_t, D> d64;
  const auto vi = hn::PromoteTo(d64, hn::Load(d32, index));
  const auto at = hn::Add(hn::ShiftLeft<2>(vi), hn::ShiftLeft<1>(vi));  // 6 doubles a record
  return hn::GatherIndex(d, &e.geometry[0].centre.x + k, at);
}

// screen_bounds.cpp's SlopeRange, lane by lane: the extreme slopes [lo, hi] along `axis` of
// the planes through the eye that touch the ellipsoid (`delta` = C - E, `a2` its squared
// semi-axes, q = look.delta); `ok` where they exist and are finite.
HWY_INLINE void SlopeRange(const glm::dvec3& axis, const glm::dvec3& look, VD delta_x, VD delta_y,
                           VD delta_z, VD a2x, VD a2y, VD a2z, VD q, VD& lo, VD& hi,
                           hn::Mask<D>& ok) {
  const D d;
  const VD p =
      Dot3(hn::Set(d, axis.x), hn::Set(d, axis.y), hn::Set(d, axis.z), delta_x, delta_y, delta_z);
  const VD R = Dot3(a2x, a2y, a2z, axis * axis), S = Dot3(a2x, a2y, a2z, axis * look),
           T = Dot3(a2x, a2y, a2z, look * look);
  const VD qa = hn::Sub(hn::Mul(q, q), T), qb = hn::Sub(hn::Mul(p, q), S),
           qc = hn::Sub(hn::Mul(p, p), R);
  const VD disc = hn::Sub(hn::Mul(qb, qb), hn::Mul(qa, qc));
  const VD root = hn::Sqrt(disc);
  lo = hn::Div(hn::Sub(qb, root), qa), hi = hn::Div(hn::Add(qb, root), qa);
  ok = hn::And(hn::And(hn::Gt(qa, hn::Zero(d)), hn::Ge(disc, hn::Zero(d))),
               hn::And(hn::IsFinite(lo), hn::IsFinite(hi)));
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
  for (std::size_t i0 = begin; i0 < end; i0 += lanes) {
    const std::size_t count = std::min(lanes, end - i0);
    for (std::size_t j = 0; j < lanes; ++j)  // a short batch repeats its last ellipsoid
      index[j] = std::int32_t(i0 + std::min(j, count - 1));
    const VD ax = GatherGeometry(e, index, 3), ay = GatherGeometry(e, index, 4),
             az = GatherGeometry(e, index, 5);
    const VD delta_x = hn::Sub(GatherGeometry(e, index, 0), hn::Set(d, eye_pos.x)),
             delta_y = hn::Sub(GatherGeometry(e, index, 1), hn::Set(d, eye_pos.y)),
             delta_z = hn::Sub(GatherGeometry(e, index, 2), hn::Set(d, eye_pos.z));
    const VD q = Dot3(hn::Set(d, view.look.x), hn::Set(d, view.look.y), hn::Set(d, view.look.z),
                      delta_x, delta_y, delta_z);
    const VD na_x = hn::Mul(hn::Set(d, view.look.x), ax),
             na_y = hn::Mul(hn::Set(d, view.look.y), ay),
             na_z = hn::Mul(hn::Set(d, view.look.z), az);
    const VD depth_half = hn::Sqrt(Dot3(na_x, na_y, na_z, na_x, na_y, na_z));
    const VD far_depth = hn::Add(q, depth_half), near_depth = hn::Sub(q, depth_half);
    // Wholly behind the eye plane (t_min stays 1), or wholly nearer than the window.
    const auto behind = hn::Le(far_depth, zero);
    const auto hidden = hn::Or(behind, hn::Lt(far_depth, wd));
    const VD t = hn::Div(near_depth, wd);
    hn::Store(hn::IfThenElse(hn::Or(behind, hn::Not(hn::Lt(one, t))), one, t), d, t_min);
    const VD a2x = hn::Mul(ax, ax), a2y = hn::Mul(ay, ay), a2z = hn::Mul(az, az);
    VD x_lo, x_hi, y_lo, y_hi;
    hn::Mask<D> x_ok, y_ok;
    SlopeRange(view.right, view.look, delta_x, delta_y, delta_z, a2x, a2y, a2z, q, x_lo, x_hi,
               x_ok);
    SlopeRange(view.down, view.look, delta_x, delta_y, delta_z, a2x, a2y, a2z, q, y_lo, y_hi, y_ok);
    // Contains the eye or crosses the eye plane: the whole frame.
    const auto full = hn::Or(hn::Le(near_depth, zero), hn::Not(hn::And(x_ok, y_ok)));
    VD x0, x1, y0, y1;
    PixelRange(hn::Mul(wd, x_lo), hn::Mul(wd, x_hi), view.window_width, width, kMargin, x0, x1);
    PixelRange(hn::Mul(wd, y_lo), hn::Mul(wd, y_hi), view.window_height, height, kMargin, y0, y1);
    const VD w = hn::Set(d, double(width)), h = hn::Set(d, double(height));
    x0 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, zero, x0));
    y0 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, zero, y0));
    x1 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, w, x1));
    y1 = hn::IfThenZeroElse(hidden, hn::IfThenElse(full, h, y1));
    hn::Store(hn::DemoteTo(d32, x0), d32, rect[0]);
    hn::Store(hn::DemoteTo(d32, y0), d32, rect[1]);
    hn::Store(hn::DemoteTo(d32, x1), d32, rect[2]);
    hn::Store(hn::DemoteTo(d32, y1), d32, rect[3]);
    for (std::size_t j = 0; j < count; ++j)
      bounds[i0 + j] = {
          rect[0][j],           rect[1][j], rect[2][j], rect[3][j], LowerBoundF(t_min[j]),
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
HWY_INLINE void FormBatch(const RecordJob& job, const FrameConstants& f, const std::int32_t* index,
                          Staged& s, double* to_lights) {
  const D d;
  const Ellipsoids& e = *job.scene;
  const VD cx = GatherGeometry(e, index, 0), cy = GatherGeometry(e, index, 1),
           cz = GatherGeometry(e, index, 2);
  const VD ax = GatherGeometry(e, index, 3), ay = GatherGeometry(e, index, 4),
           az = GatherGeometry(e, index, 5);
  const VD reach = hn::Max(ax, hn::Max(ay, az));  // the bounding ball's radius
  if (to_lights) {
    for (std::size_t k = 0; k < job.num_balls; ++k) {
      const glm::dvec3& m = job.balls[k].centre;
      const VD tx = hn::Sub(cx, hn::Set(d, m.x)), ty = hn::Sub(cy, hn::Set(d, m.y)),
               tz = hn::Sub(cz, hn::Set(d, m.z));
      double* run = to_lights + k * hn::Lanes(d);
      hn::StoreU(hn::Min(hn::LoadU(d, run), hn::Sub(hn::Sqrt(Dot3(tx, ty, tz, tx, ty, tz)), reach)),
                 d, run);
    }
  }
  const VD one = hn::Set(d, 1.0), zero = hn::Zero(d);
  const VD ix = hn::Div(one, ax), iy = hn::Div(one, ay), iz = hn::Div(one, az);  // 1 / A
  // o' = (E - C) / A: the eye in the ellipsoid's unit space.
  const VD ox = hn::Mul(hn::Sub(hn::Set(d, f.eye.x), cx), ix),
           oy = hn::Mul(hn::Sub(hn::Set(d, f.eye.y), cy), iy),
           oz = hn::Mul(hn::Sub(hn::Set(d, f.eye.z), cz), iz);
  const VD c = hn::Sub(Dot3(ox, oy, oz, ox, oy, oz), one);
  const VD kappa = hn::Max(hn::Abs(ox), hn::Max(hn::Abs(oy), hn::Abs(oz)));  // max |o'_k|

  // Expansion point: the centre's projection in pixel coordinates (D = dir00 + x dx + y dy
  // scaled onto the window), clamped to the frame; the frame's middle when the centre is
  // not in front of the eye.
  const double window = glm::dot(f.dir00, job.look);  // every D has this depth
  const VD to_x = hn::Sub(cx, hn::Set(d, f.eye.x)), to_y = hn::Sub(cy, hn::Set(d, f.eye.y)),
           to_z = hn::Sub(cz, hn::Set(d, f.eye.z));  // C - E
  const VD to_len2 = Dot3(to_x, to_y, to_z, to_x, to_y, to_z);
  const VD depth = Dot3(to_x, to_y, to_z, job.look);
  const auto in_front = hn::Gt(depth, hn::Mul(hn::Set(d, 1e-9), hn::Sqrt(to_len2)));
  const VD scale = hn::Div(hn::Set(d, window), depth);
  const VD off_x = hn::Sub(hn::Mul(to_x, scale), hn::Set(d, f.dir00.x)),
           off_y = hn::Sub(hn::Mul(to_y, scale), hn::Set(d, f.dir00.y)),
           off_z = hn::Sub(hn::Mul(to_z, scale), hn::Set(d, f.dir00.z));
  const VD x =
      hn::Div(Dot3(off_x, off_y, off_z, f.dir_dx), hn::Set(d, glm::dot(f.dir_dx, f.dir_dx)));
  const VD y =
      hn::Div(Dot3(off_x, off_y, off_z, f.dir_dy), hn::Set(d, glm::dot(f.dir_dy, f.dir_dy)));
  const auto use = hn::And(in_front, hn::And(hn::IsFinite(x), hn::IsFinite(y)));
  const VD ex = hn::IfThenElse(use, Clamp(x, zero, hn::Set(d, double(f.width - 1))),
                               hn::Set(d, 0.5 * (f.width - 1)));
  const VD ey = hn::IfThenElse(use, Clamp(y, zero, hn::Set(d, double(f.height - 1))),
                               hn::Set(d, 0.5 * (f.height - 1)));
  const hn::Rebind<float, D> df;
  const VD xe = hn::PromoteTo(d, hn::DemoteTo(df, ex));
  const VD ye = hn::PromoteTo(d, hn::DemoteTo(df, ey));

  // [doc:pixel-polynomial]
  // de = (dir00 + xe dx + ye dy) / A, h = dx / A, k = dy / A
  const auto along = [&](double d00, double dx, double dy) HWY_ATTR {
    return hn::Add(hn::Add(hn::Set(d, d00), hn::Mul(hn::Set(d, dx), xe)),
                   hn::Mul(hn::Set(d, dy), ye));
  };
  const VD de_x = hn::Mul(along(f.dir00.x, f.dir_dx.x, f.dir_dy.x), ix),
           de_y = hn::Mul(along(f.dir00.y, f.dir_dx.y, f.dir_dy.y), iy),
           de_z = hn::Mul(along(f.dir00.z, f.dir_dx.z, f.dir_dy.z), iz);
  const VD h_x = hn::Mul(hn::Set(d, f.dir_dx.x), ix), h_y = hn::Mul(hn::Set(d, f.dir_dx.y), iy),
           h_z = hn::Mul(hn::Set(d, f.dir_dx.z), iz);
  const VD k_x = hn::Mul(hn::Set(d, f.dir_dy.x), ix), k_y = hn::Mul(hn::Set(d, f.dir_dy.y), iy),
           k_z = hn::Mul(hn::Set(d, f.dir_dy.z), iz);
  VD le_x, le_y, le_z, l1_x, l1_y, l1_z, l2_x, l2_y,
      l2_z;  // le = de x o', l1 = h x o', l2 = k x o'
  Cross3(de_x, de_y, de_z, ox, oy, oz, le_x, le_y, le_z);
  Cross3(h_x, h_y, h_z, ox, oy, oz, l1_x, l1_y, l1_z);
  Cross3(k_x, k_y, k_z, ox, oy, oz, l2_x, l2_y, l2_z);
  const auto dot_de = [&](VD bx, VD by, VD bz)
                          HWY_ATTR { return Dot3(de_x, de_y, de_z, bx, by, bz); };
  const auto dot_h = [&](VD bx, VD by, VD bz) HWY_ATTR { return Dot3(h_x, h_y, h_z, bx, by, bz); };
  const auto dot_k = [&](VD bx, VD by, VD bz) HWY_ATTR { return Dot3(k_x, k_y, k_z, bx, by, bz); };
  const auto dot_le = [&](VD bx, VD by, VD bz)
                          HWY_ATTR { return Dot3(le_x, le_y, le_z, bx, by, bz); };
  const auto dot_l1 = [&](VD bx, VD by, VD bz)
                          HWY_ATTR { return Dot3(l1_x, l1_y, l1_z, bx, by, bz); };
  const auto dot_l2 = [&](VD bx, VD by, VD bz)
                          HWY_ATTR { return Dot3(l2_x, l2_y, l2_z, bx, by, bz); };
  const VD two = hn::Set(d, 2.0);
  Put(s.pixel, kXe, xe), Put(s.pixel, kYe, ye);
  Put(s.pixel, kQ0, hn::Sub(dot_de(de_x, de_y, de_z), dot_le(le_x, le_y, le_z)));
  Put(s.pixel, kQu, hn::Mul(two, hn::Sub(dot_de(h_x, h_y, h_z), dot_le(l1_x, l1_y, l1_z))));
  Put(s.pixel, kQv, hn::Mul(two, hn::Sub(dot_de(k_x, k_y, k_z), dot_le(l2_x, l2_y, l2_z))));
  Put(s.pixel, kQuu, hn::Sub(dot_h(h_x, h_y, h_z), dot_l1(l1_x, l1_y, l1_z)));
  Put(s.pixel, kQuv, hn::Mul(two, hn::Sub(dot_h(k_x, k_y, k_z), dot_l1(l2_x, l2_y, l2_z))));
  Put(s.pixel, kQvv, hn::Sub(dot_k(k_x, k_y, k_z), dot_l2(l2_x, l2_y, l2_z)));
  // [/doc:pixel-polynomial]
  const VD i2x = hn::Mul(ix, ix), i2y = hn::Mul(iy, iy), i2z = hn::Mul(iz, iz);  // 1 / A^2
  Put(s.pixel, kInv2, i2x), Put(s.pixel, kInv2 + 1, i2y), Put(s.pixel, kInv2 + 2, i2z);
  Put(s.pixel, kNb0, hn::Neg(dot_de(ox, oy, oz)));
  Put(s.pixel, kNbu, hn::Neg(dot_h(ox, oy, oz)));
  Put(s.pixel, kNbv, hn::Neg(dot_k(ox, oy, oz)));
  Put(s.pixel, kC, c);
  // Nearest depth along the look direction (support function of an axis-aligned ellipsoid,
  // sqrt(sum (look_k a_k)^2) before the centre) against the window's: wholly beyond the
  // window, every visible hit is the near root; beyond it by a margin, every ray that meets
  // it hits with t >= 1 in float too.
  const VD la_x = hn::Mul(hn::Set(d, job.look.x), ax), la_y = hn::Mul(hn::Set(d, job.look.y), ay),
           la_z = hn::Mul(hn::Set(d, job.look.z), az);
  const VD nearest = hn::Sub(depth, hn::Sqrt(Dot3(la_x, la_y, la_z, la_x, la_y, la_z)));
  const VD near_only_depth = hn::Set(d, (1.0 + kNearOnlyMargin) * window);
  Put(s.pixel, kNearOnly, hn::IfThenElseZero(hn::Gt(nearest, near_only_depth), one));

  if (f.mode == ShadeMode::kLit) {
    Put(s.shade, kShadeOx, ox), Put(s.shade, kShadeOx + 1, oy), Put(s.shade, kShadeOx + 2, oz);
    Put(s.shade, kShadeIx, ix), Put(s.shade, kShadeIx + 1, iy), Put(s.shade, kShadeIx + 2, iz);
    Put(s.geom, kGeomIx, ix), Put(s.geom, kGeomIx + 1, iy), Put(s.geom, kGeomIx + 2, iz);
    Put(s.geom, kGeomXe, xe), Put(s.geom, kGeomYe, ye);
    Put(s.geom, kGeomLe, le_x), Put(s.geom, kGeomL1, l1_x), Put(s.geom, kGeomL2, l2_x);
    Put(s.geom, kGeomLe + 1, le_y), Put(s.geom, kGeomL1 + 1, l1_y), Put(s.geom, kGeomL2 + 1, l2_y);
    Put(s.geom, kGeomLe + 2, le_z), Put(s.geom, kGeomL1 + 2, l1_z), Put(s.geom, kGeomL2 + 2, l2_z);
    Put(s.geom, kGeomKappa, kappa);
    Put(s.geom, kGeomFarRoot, hn::IfThenZeroElse(hn::Gt(nearest, hn::Set(d, window)), one));
  }
  if (job.direction_records) {  // QuadricF
    Put(s.direction, 0, i2x), Put(s.direction, 1, i2y), Put(s.direction, 2, i2z);
    Put(s.direction, 3, hn::Mul(hn::Neg(ix), ox));
    Put(s.direction, 4, hn::Mul(hn::Neg(iy), oy));
    Put(s.direction, 5, hn::Mul(hn::Neg(iz), oz));
    Put(s.direction, 6, hn::Mul(iy, oz)), Put(s.direction, 7, hn::Mul(iz, oy));
    Put(s.direction, 8, hn::Mul(iz, ox)), Put(s.direction, 9, hn::Mul(ix, oz));
    Put(s.direction, 10, hn::Mul(ix, oy)), Put(s.direction, 11, hn::Mul(iy, ox));
    Put(s.direction, 12, c);
    for (int p = 13; p < 16; ++p) Put(s.direction, p, zero);
  }
  if (job.one_light) {  // OneLightF, NaN-marked where its dot products may cancel too much
    const glm::dvec3& light = job.light;  // P
    const VD pi_x = hn::Mul(hn::Set(d, light.x), i2x), pi_y = hn::Mul(hn::Set(d, light.y), i2y),
             pi_z = hn::Mul(hn::Set(d, light.z), i2z);                               // P / A^2
    const VD oi_p = Dot3(hn::Mul(ox, ix), hn::Mul(oy, iy), hn::Mul(oz, iz), light);  // (o' / A).P
    const VD limit = hn::Set(d, kFloatRecordLimit);
    auto usable = hn::Le(hn::Max(hn::Abs(pi_x), hn::Max(hn::Abs(pi_y), hn::Abs(pi_z))), limit);
    usable = hn::And(usable, hn::Le(hn::Abs(oi_p), limit));
    // OneLightRatio <= kOneLightRatio, as (|P| + |C - E| + r) <= kOneLightRatio (|P - C| - r)
    const VD fl_x = hn::Sub(to_x, hn::Set(d, light.x)), fl_y = hn::Sub(to_y, hn::Set(d, light.y)),
             fl_z = hn::Sub(to_z, hn::Set(d, light.z));  // C - E - P
    const VD spread = hn::Add(hn::Add(hn::Sqrt(Dot3(hn::Set(d, light.x), hn::Set(d, light.y),
                                                    hn::Set(d, light.z), light)),
                                      hn::Sqrt(to_len2)),
                              reach);
    const VD near = hn::Sub(hn::Sqrt(Dot3(fl_x, fl_y, fl_z, fl_x, fl_y, fl_z)), reach);
    usable = hn::And(usable, hn::And(hn::Gt(near, zero),
                                     hn::Le(spread, hn::Mul(hn::Set(d, kOneLightRatio), near))));
    usable = hn::And(usable, hn::Le(kappa, hn::Set(d, kOneLightKappa)));
    Put(s.one_light, 0, pi_x), Put(s.one_light, 1, pi_y), Put(s.one_light, 2, pi_z);
    Put(s.one_light, 3, hn::IfThenElse(usable, oi_p, hn::Set(d, std::nan(""))));
  }
  if (job.double_records) {  // the scalar paths' doubles
    hn::Store(ox, d, s.doubles[0]), hn::Store(oy, d, s.doubles[1]), hn::Store(oz, d, s.doubles[2]);
    hn::Store(ix, d, s.doubles[3]), hn::Store(iy, d, s.doubles[4]), hn::Store(iz, d, s.doubles[5]);
    hn::Store(c, d, s.doubles[6]);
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
