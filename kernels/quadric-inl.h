// Per-target helper: the visible root of one ellipsoid for a packet of rays (SPEC.md
// "Visibility"), the SIMD twin of scalar::VisibleRoot. Included by trace_tile.cpp after
// hwy/highway.h, once per target; the include guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_QUADRIC_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_QUADRIC_INL_H_
#undef ELL_KERNELS_QUADRIC_INL_H_
#else
#define ELL_KERNELS_QUADRIC_INL_H_
#endif

#include "hwy/highway.h"
#include "kernels/frame_constants.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The candidate root of one ellipsoid per lane: the smallest root t >= 1 of
// |o' + t d'|^2 = 1 where one exists, and otherwise a value that fails t >= 1 (a root below
// 1, or NaN where the discriminant is negative). The caller keeps lanes with t >= 1.
// `dir_*` are the packet's directions D and `dir2_*` their squares; q holds the
// ellipsoid's factored constants (QuadricF). Per lane: a, -b: 2 mul + 4 FMA; d' x o':
// 3 mul + 3 FMA; disc: 1 mul + 2 FMA + 1 sub; then, unless every lane misses, sqrt, 1 add,
// 2 div, min, max and one select.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V CandidateRoot(D d, V dir_x, V dir_y, V dir_z, V dir2_x, V dir2_y, V dir2_z,
                           const QuadricF& q) {
  auto k = [d](float value) { return hn::Set(d, value); };
  const V a = hn::MulAdd(dir2_x, k(q.inv2[0]), hn::MulAdd(dir2_y, k(q.inv2[1]),
                                                           hn::Mul(dir2_z, k(q.inv2[2]))));
  const V neg_b = hn::MulAdd(dir_x, k(q.neg_io[0]), hn::MulAdd(dir_y, k(q.neg_io[1]),
                                                               hn::Mul(dir_z, k(q.neg_io[2]))));
  // Discriminant in Lagrange form (Ray Tracing Gems ch. 7): b^2 - a c = |d'|^2 - |d' x o'|^2,
  // which does not cancel two huge terms when |o'| >> 1 (a small or far ellipsoid).
  const V cx = hn::MulSub(dir_y, k(q.cross[0]), hn::Mul(dir_z, k(q.cross[1])));
  const V cy = hn::MulSub(dir_z, k(q.cross[2]), hn::Mul(dir_x, k(q.cross[3])));
  const V cz = hn::MulSub(dir_x, k(q.cross[4]), hn::Mul(dir_y, k(q.cross[5])));
  const V disc = hn::Sub(a, hn::MulAdd(cx, cx, hn::MulAdd(cy, cy, hn::Mul(cz, cz))));
  // No lane can hit (NaN-aware: a NaN discriminant is no hit): skip sqrt and division.
  if (hn::AllFalse(d, hn::Ge(disc, hn::Zero(d)))) return hn::Zero(d);
  // Stable roots: q = -(b + sign(b) sqrt(disc)) = -b + sign(-b) sqrt(disc); the roots are
  // q / a and c / q. A negative discriminant makes sqrt, q and both roots NaN, which fails
  // every comparison below and in the caller: a miss without a mask. q = 0 (b = disc = 0,
  // eye on the surface) gives roots 0 and +-inf or NaN: never a closer hit either.
  const V root = hn::Sqrt(disc);
  const V qq = hn::Add(neg_b, hn::CopySign(root, neg_b));
  const V r0 = hn::Div(qq, a);
  const V r1 = hn::Div(k(q.c), qq);
  const V t_near = hn::Min(r0, r1), t_far = hn::Max(r0, r1);
  // On or beyond the window; when the window cuts the ellipsoid the far root is seen.
  return hn::IfThenElse(hn::Ge(t_near, k(1.0f)), t_near, t_far);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_QUADRIC_INL_H_
