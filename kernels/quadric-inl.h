// Per-target helper: the visible root of one ellipsoid for a packet of rays (SPEC.md
// "Visibility"), the SIMD twin of scalar::VisibleRoot. Included by trace_tile.cpp after
// hwy/highway.h, once per target; the include guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_QUADRIC_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_QUADRIC_INL_H_
#undef ELL_KERNELS_QUADRIC_INL_H_
#else
#define ELL_KERNELS_QUADRIC_INL_H_
#endif

#include <limits>

#include "hwy/highway.h"
#include "kernels/frame_constants.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Smallest root t >= 1 of |o' + t d'|^2 = 1 per lane, +inf where there is none. `dir_*` are
// the packet's world directions D; q holds the ellipsoid's eye-space constants.
// Per lane: 3 mul (d'), 3 mul + 6 FMA (a, b), 3 mul + 3 FMA (d' x o'), 1 mul + 2 FMA and
// 1 sub (disc), then, unless every lane misses, sqrt, 2 div, and a handful of compares.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V VisibleRoot(D d, V dir_x, V dir_y, V dir_z, const QuadricF& q) {
  const V ox = hn::Set(d, q.ox), oy = hn::Set(d, q.oy), oz = hn::Set(d, q.oz);
  // d' = D / A.
  const V dx = hn::Mul(dir_x, hn::Set(d, q.ix));
  const V dy = hn::Mul(dir_y, hn::Set(d, q.iy));
  const V dz = hn::Mul(dir_z, hn::Set(d, q.iz));
  const V a = hn::MulAdd(dx, dx, hn::MulAdd(dy, dy, hn::Mul(dz, dz)));
  const V b = hn::MulAdd(dx, ox, hn::MulAdd(dy, oy, hn::Mul(dz, oz)));
  // Discriminant in Lagrange form (Ray Tracing Gems ch. 7): b^2 - a c = |d'|^2 - |d' x o'|^2,
  // which does not cancel two huge terms when |o'| >> 1.
  const V cx = hn::MulSub(dy, oz, hn::Mul(dz, oy));
  const V cy = hn::MulSub(dz, ox, hn::Mul(dx, oz));
  const V cz = hn::MulSub(dx, oy, hn::Mul(dy, ox));
  const V disc = hn::Sub(a, hn::MulAdd(cx, cx, hn::MulAdd(cy, cy, hn::Mul(cz, cz))));
  const V inf = hn::Set(d, std::numeric_limits<float>::infinity());
  const auto real = hn::Ge(disc, hn::Zero(d));  // NaN-aware: NaN lanes miss; tangent hits
  if (hn::AllFalse(d, real)) return inf;        // no lane can hit: skip sqrt and division
  // Stable roots: q = -(b + sign(b) sqrt(disc)); the roots are q / a and c / q.
  const V root = hn::Sqrt(hn::ZeroIfNegative(disc));
  const V qq = hn::Neg(hn::Add(b, hn::CopySign(root, b)));
  const V r0 = hn::Div(qq, a);
  const V r1 = hn::Div(hn::Set(d, q.c), qq);
  const V t_near = hn::Min(r0, r1), t_far = hn::Max(r0, r1);
  const V one = hn::Set(d, 1.0f);
  // On or beyond the window; when the window cuts the ellipsoid the far root is seen.
  const V t = hn::IfThenElse(hn::Ge(t_near, one), t_near,
                             hn::IfThenElse(hn::Ge(t_far, one), t_far, inf));
  // q = 0 only for b = disc = 0 (eye on the surface, double root t = 0): a miss.
  return hn::IfThenElse(hn::And(real, hn::Ne(qq, hn::Zero(d))), t, inf);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_QUADRIC_INL_H_
