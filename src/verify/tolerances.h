// How far the float SIMD kernels may stray from the double-precision scalar path: relative
// plus absolute bounds, as floats are compared (docs/contract.md "Exactness and the stated
// precision"). A pixel whose hit or winning index differs is
// excused only when the long-double oracle (src/verify/oracle.h) puts its ray within these
// relative distances of a decision; everywhere else colours agree within kMaxLsb.
#pragma once

namespace ell::tolerance {

// |disc| / (b^2 + |4ac|): the ray grazes an ellipsoid's silhouette.
inline constexpr long double kTangency = 1e-4L;
// |t_best - t_second| / t_best: two surfaces at (nearly) the same depth.
inline constexpr long double kTie = 1e-5L;
// |t - 1| for some root: a surface on the window plane.
inline constexpr long double kWindow = 1e-5L;
// 8-bit levels between a SIMD and the scalar pixel with the same winner. The SIMD shading
// may use the approximate reciprocal square root refined by one Newton step (relative
// error about 1e-7) and exponents by repeated squaring: both stay inside this bound.
inline constexpr int kMaxLsb = 1;

}  // namespace ell::tolerance
