// Per-target helpers: the visible root of one ellipsoid for a packet of rays (docs/contract.md
// "Visibility"), the SIMD twins of scalar::VisibleRoot, in the three forms of
// ell::Formula; the packets' rays (PixelDirection, PacketDirections) and the rectangle test
// that decides which candidates a packet pair tests (Overlaps). Included by trace_tile.cpp
// after hwy/highway.h, once per target; the include guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_QUADRIC_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_QUADRIC_INL_H_
#undef ELL_KERNELS_QUADRIC_INL_H_
#else
#define ELL_KERNELS_QUADRIC_INL_H_
#endif

#include <glm/vec3.hpp>

#include "hwy/highway.h"
#include "kernels/trace_tile.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// a = |d'|^2 per lane from the packet's squared directions: 1 mul + 2 FMA.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V QuadraticA(D d, V dir2_x, V dir2_y, V dir2_z, const float* inv2) {
  return hn::MulAdd(dir2_x, hn::Set(d, inv2[0]),
                    hn::MulAdd(dir2_y, hn::Set(d, inv2[1]), hn::Mul(dir2_z, hn::Set(d, inv2[2]))));
}

// a = |d'|^2 and -b = -d'.o' per lane from the packet's directions D and their squares,
// with the ellipsoid's factored constants (QuadricF): 2 mul + 4 FMA.
template <class D, class V = hn::Vec<D>>
HWY_INLINE void QuadraticAB(D d, V dir_x, V dir_y, V dir_z, V dir2_x, V dir2_y, V dir2_z,
                            const float* inv2, const float* neg_io, V& a, V& neg_b) {
  a = QuadraticA(d, dir2_x, dir2_y, dir2_z, inv2);
  neg_b = hn::MulAdd(dir_x, hn::Set(d, neg_io[0]),
                     hn::MulAdd(dir_y, hn::Set(d, neg_io[1]), hn::Mul(dir_z, hn::Set(d, neg_io[2]))));
}

// The discriminant b^2 - a c from the float direction. kLagrange: |d'|^2 - |d' x o'|^2
// (Ray Tracing Gems ch. 7), no cancellation of two huge terms when |o'| >> 1, but the
// float direction's own rounding still moves the ray by ulp * |o'| radii. kTextbook:
// b^2 - a c as written, which cancels as |o'|^2. 3 mul + 3 FMA + 1 mul + 2 FMA + 1 sub
// (Lagrange) or 1 mul + 1 FMA (textbook).
template <Formula kFormula, class D, class V = hn::Vec<D>>
HWY_INLINE V DirectionDisc(D d, V dir_x, V dir_y, V dir_z, V a, V neg_b, const QuadricF& q) {
  auto k = [d](float value) { return hn::Set(d, value); };
  if constexpr (kFormula == Formula::kTextbook) {
    return hn::MulSub(neg_b, neg_b, hn::Mul(a, k(q.c)));
  } else {
    const V cx = hn::MulSub(dir_y, k(q.cross[0]), hn::Mul(dir_z, k(q.cross[1])));
    const V cy = hn::MulSub(dir_z, k(q.cross[2]), hn::Mul(dir_x, k(q.cross[3])));
    const V cz = hn::MulSub(dir_x, k(q.cross[4]), hn::Mul(dir_y, k(q.cross[5])));
    return hn::Sub(a, hn::MulAdd(cx, cx, hn::MulAdd(cy, cy, hn::Mul(cz, cz))));
  }
}

// [doc:simd-pixel-disc]
// kPixel's discriminant for one row of the packet: u per lane, the row's terms folded
// into s0 = q0 + v qv + v^2 qvv and s1 = qu + v quv by the caller: 2 FMA.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelDisc(D d, V u, float quu, float s1, float s0) {
  return hn::MulAdd(u, hn::MulAdd(u, hn::Set(d, quu), hn::Set(d, s1)), hn::Set(d, s0));
}
// [/doc:simd-pixel-disc]

// [doc:simd-root]
// The candidate root per lane from a, -b and the discriminant: the smallest root t >= 1
// where one exists, and otherwise a value that fails t >= 1 (a root below 1, or NaN where
// the discriminant is negative: sqrt, q and both roots are NaN and fail every comparison
// here and in the caller, a miss without a mask). The caller keeps lanes with t >= 1.
// Stable roots (all formulas but kTextbook): q = -(b + sign(b) sqrt(disc)), roots q / a
// and c / q; q = 0 (b = disc = 0, eye on the surface) gives 0 and +-inf or NaN, never a
// closer hit. Textbook roots: (-b -+ sqrt(disc)) / a, which cancel when one root is near 0.
// 1 sqrt, 1 add, 2 div, min, max, 1 select.
template <Formula kFormula, class D, class V = hn::Vec<D>>
HWY_INLINE V CandidateRoot(D d, V a, V neg_b, V disc, float c) {
  const V root = hn::Sqrt(disc);
  V t_near, t_far;
  if constexpr (kFormula == Formula::kTextbook) {
    t_near = hn::Div(hn::Sub(neg_b, root), a);
    t_far = hn::Div(hn::Add(neg_b, root), a);
  } else {
    const V qq = hn::Add(neg_b, hn::CopySign(root, neg_b));
    const V r0 = hn::Div(qq, a);
    const V r1 = hn::Div(hn::Set(d, c), qq);
    t_near = hn::Min(r0, r1), t_far = hn::Max(r0, r1);
  }
  // On or beyond the window; when the window cuts the ellipsoid the far root is seen.
  return hn::IfThenElse(hn::Ge(t_near, hn::Set(d, 1.0f)), t_near, t_far);
}
// [/doc:simd-root]

// kPixel's terms of candidate `p` for one row, v = row y - ye: PixelDisc's s1 = qu + v quv
// and s0 = q0 + v (qv + v qvv), and -b's constant nb = nb0 + v nbv (PixelRowNegB). Scalars,
// the same for every packet of the row; one expression for every caller, so a row's
// terms are the same bits whichever loop forms them.
struct PixelRow {
  float s1, s0, nb;
};
inline PixelRow PixelRowTerms(const PixelQuadricF& p, float v) {
  return {p.qu + v * p.quv, p.q0 + v * (p.qv + v * p.qvv), p.nb0 + v * p.nbv};
}

// kPixel's discriminant of candidate `p` for one row of a packet: u = lane x - xe per lane,
// the row's terms (or v = row y - ye).
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelRowDisc(D d, const PixelQuadricF& p, V u, const PixelRow& row) {
  return PixelDisc(d, u, p.quu, row.s1, row.s0);
}
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelRowDisc(D d, const PixelQuadricF& p, V u, float v) {
  return PixelRowDisc(d, p, u, PixelRowTerms(p, v));
}

// kPixel's -b of `p` for that row: 1 FMA.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelRowNegB(D d, const PixelQuadricF& p, V u, const PixelRow& row) {
  return hn::MulAdd(u, hn::Set(d, p.nbu), hn::Set(d, row.nb));
}
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelRowNegB(D d, const PixelQuadricF& p, V u, float v) {
  return PixelRowNegB(d, p, u, PixelRowTerms(p, v));
}

// kPixel's candidate root (CandidateRoot) of `p` for that row from its discriminant and the
// squared components of the packet's directions.
template <Formula kFormula, class D, class V = hn::Vec<D>>
HWY_INLINE V PixelRowRoot(D d, const PixelQuadricF& p, V u, float v, V dir2_x, V dir2_y,
                          V dir2_z, V disc) {
  const V a = QuadraticA(d, dir2_x, dir2_y, dir2_z, p.inv2);
  return CandidateRoot<kFormula>(d, a, PixelRowNegB(d, p, u, v), disc, p.c);
}

// The near root c / q, q = -b + sqrt(disc), of near-only candidate `p` (PixelQuadricF::
// near_only: eye outside, so c > 0, and both roots beyond the window, so -b > 0) at lanes
// where disc > 0: CandidateRoot without the far root, its comparisons or the t >= 1 test
// (the far root is never seen, and a near root is >= 1 by kNearOnlyMargin). 1 sqrt, 1 add,
// 1 div. `root`: sqrt(disc), for shading (PixelNormalFacing).
template <class D, class V = hn::Vec<D>>
HWY_INLINE V NearRoot(D d, const PixelQuadricF& p, V u, const PixelRow& row, V disc, V& root) {
  root = hn::Sqrt(disc);
  return hn::Div(hn::Set(d, p.c), hn::Add(PixelRowNegB(d, p, u, row), root));
}

// -N.D at a hit t on kPixel candidate `p`, for that row, N the cheap normal t D / A^2 +
// o' / A (N.D = t a + b in the quadratic's terms): sqrt(disc) at the near root and
// -sqrt(disc) at the far one, with the discriminant's accuracy where t a + b in float
// cancels. Every hit of a candidate the window cannot cut (`far_root` false) is its near
// root; otherwise the sign of -(t a + b) says which (as ShadeLit's offset normal asks). The
// packet's lanes that miss p hold garbage.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PixelNormalFacing(D d, const PixelQuadricF& p, bool far_root, V u, float v, V t,
                               V dir2_x, V dir2_y, V dir2_z) {
  const V root = hn::Sqrt(PixelRowDisc(d, p, u, v));
  if (!far_root) return root;
  const V a = QuadraticA(d, dir2_x, dir2_y, dir2_z, p.inv2);
  return hn::CopySign(root, hn::NegMulAdd(t, a, PixelRowNegB(d, p, u, v)));
}

// The direction through pixel (x, y), a packet's first lane: D = dir00 + x dx + y dy in
// double (FrameConstants); the row below's is this + dir_dy.
inline glm::dvec3 PixelDirection(const FrameConstants& f, int x, int y) {
  return f.dir00 + double(x) * f.dir_dx + double(y) * f.dir_dy;
}

// A packet's directions from its first one, `first`: one FMA a lane with the step dir_dx in
// float.
template <class D, class V = hn::Vec<D>>
HWY_INLINE void PacketDirections(D d, const FrameConstants& f, const glm::dvec3& first, V& x,
                                 V& y, V& z) {
  const V lane = hn::Iota(d, 0.0f);
  x = hn::MulAdd(lane, hn::Set(d, float(f.dir_dx.x)), hn::Set(d, float(first.x)));
  y = hn::MulAdd(lane, hn::Set(d, float(f.dir_dx.y)), hn::Set(d, float(first.y)));
  z = hn::MulAdd(lane, hn::Set(d, float(f.dir_dx.z)), hn::Set(d, float(first.z)));
}

// Whether candidate rectangle `b` overlaps columns [x, x_end) of rows [y, y_end): which
// candidates the pair loop tests for a packet pair (its scan); a packet whose pair meets no
// rectangle is background, untested. One rule for the loops that mirror it.
inline bool Overlaps(const CandidateBounds& b, int x, int x_end, int y, int y_end) {
  return b.x0 < x_end && b.x1 > x && b.y0 < y_end && b.y1 > y;
}

// Whether the camera's pixel grid follows the axes: D's x depends on the column alone, its
// y and z on the row alone (AxisDirs), as for the default camera.
inline bool AxisCamera(const FrameConstants& f) {
  return f.dir_dx.y == 0.0 && f.dir_dx.z == 0.0 && f.dir_dy.x == 0.0;
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_QUADRIC_INL_H_
