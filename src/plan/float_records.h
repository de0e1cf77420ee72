// The plan's float records for the SIMD kernels, the per-ellipsoid screen bounds, and the
// constants that say when a record's shortcut holds. The plan forms them; the kernels read
// them.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ell {

// Float records for the SIMD kernels, rounded once from products formed in double.
// Intersection broadcasts one 64-byte record per candidate; shading gathers fields of
// 64-byte records by the winning index (field k of ellipsoid i is float [16 i + k]).
//
// With d' = D / A (component-wise, inv = 1/A) the quadratic's terms factor into per-ray
// squares and per-ellipsoid products, so no per-candidate multiply forms d':
//   a = |d'|^2 = sum D_k^2 inv_k^2,   -b = -d'.o' = sum D_k (-inv_k o'_k),
//   d' x o' = (Dy (iy oz) - Dz (iz oy), Dz (iz ox) - Dx (ix oz), Dx (ix oy) - Dy (iy ox)).
struct alignas(64) QuadricF {
  float inv2[3];      // inv_k^2
  float neg_io[3];    // -inv_k o'_k
  float cross[6];     // iy oz, iz oy, iz ox, ix oz, ix oy, iy ox
  float c;            // |o'|^2 - 1
  float pad[3];
};
static_assert(sizeof(QuadricF) == 16 * sizeof(float));
struct alignas(64) ShadeF {
  float ox, oy, oz, ix, iy, iz;
  float ambient[3];  // Ka * (sum over lights of La): the ambient term, light-independent
  float diffuse[3];
  float specular[3];
  float n;
};
static_assert(sizeof(ShadeF) == 16 * sizeof(float));
enum ShadeField : int { kShadeOx = 0, kShadeIx = 3, kShadeAmbient = 6, kShadeDiffuse = 9,
                        kShadeSpecular = 12, kShadeN = 15 };
// kPixel's records. With D(x, y) the direction of pixel (x, y), u = x - xe, v = y - ye the
// offsets from the ellipsoid's expansion point (its centre's projection, clamped to the
// frame, rounded to float; the screen centre when the centre is not in front of the eye),
// d' = D / A and L = d' x o' (zero on the ray through the centre):
//   disc(u, v) = |d'|^2 - |L|^2 = q0 + u qu + v qv + u^2 quu + u v quv + v^2 qvv,
//   L(u, v) = le + u l1 + v l2.
// Every coefficient is formed in double from the scene's values and rounded once, and each
// term is of the size of the discriminant near the ellipsoid, so the float evaluation has a
// relative error of a few ulps wherever the ellipsoid is, however small, far or flat.
//   -b(u, v) = -d'.o' = nb0 + u nbu + v nbv (no cancellation between the direction's
//   components, unlike sum D_k (-inv_k o'_k), and consistent with the discriminant).
struct alignas(64) PixelQuadricF {
  float xe, ye;
  float q0, qu, qv, quu, quv, qvv;
  float inv2[3];  // as QuadricF: a = sum D_k^2 inv2_k (a sum of squares: no cancellation)
  float nb0, nbu, nbv;
  float c;
  float near_only;  // 1: wholly beyond the window by a margin (kNearOnlyMargin), eye outside:
                    // every lane with disc >= 0 hits (at its near root), so an unlit packet
                    // covered by it alone needs no root; 0: hits need the t >= 1 test
};
static_assert(sizeof(PixelQuadricF) == 16 * sizeof(float));
struct alignas(64) ShadeGeomF {
  float ix, iy, iz;
  float xe, ye;
  float le[3], l1[3], l2[3];
  float kappa;  // max_k |o'_k|: how much o' + t d' cancels (shading's choice of normal)
  float far_root;  // 1: part of it lies before the window, so a hit may be the far root
                   // (contract: Visibility); 0: every hit is the near root
};
static_assert(sizeof(ShadeGeomF) == 16 * sizeof(float));
enum ShadeGeomField : int { kGeomIx = 0, kGeomXe = 3, kGeomYe = 4, kGeomLe = 5, kGeomL1 = 8,
                            kGeomL2 = 11, kGeomKappa = 14, kGeomFarRoot = 15 };
// An unlit plan's float colour: the diffuse reflectance (docs/contract.md "Colour").
struct alignas(16) UnlitF {
  float rgb[3];
  float pad;
};
static_assert(sizeof(UnlitF) == 4 * sizeof(float));

// Below this kappa the normal o' + t d' loses at most kappa ulps (< 1e-5 relative, far
// below 1 LSB), so kPixel shading takes that cheaper form for a packet with one winner.
inline constexpr float kCheapNormalKappa = 128.0f;

// How far (relative to the window's depth) beyond the window an ellipsoid's nearest point
// must be for PixelQuadricF::near_only: float t errs by a few ulps (1e-5 at worst), so a
// near-only ellipsoid's float roots are >= 1 without a test.
inline constexpr double kNearOnlyMargin = 1e-4;

// Positions relative to the eye (a shifted origin: S - E = t D, no large coordinates).
// neg2_position = -2 P and position2 = |P|^2 (P the position), rounded from double, for
// |L|^2 = |P|^2 - 2 t P.D + t^2 |D|^2 (OneLightF).
struct LightF {
  float position[3], diffuse[3], specular[3];
  float neg2_position[3], position2;
};

// A frame with one light shades its single-winner packets from dot products instead of the
// vectors L = P - t D and H (kernels/shade-inl.h, AddOneLight): with the cheap normal
// N = t D / A^2 + o' / A (CheapNormal) and N.D = -+sqrt(disc) at the near or far root,
//   N.L = t D.(P / A^2) + (o' / A).P - t N.D,   L.D = P.D - t |D|^2,
//   |L|^2 = |P|^2 - 2 t P.D + t^2 |D|^2,
// so per packet only linear forms of D and polynomials in t remain, and neither L nor H is
// formed. The per-ellipsoid factors, formed in double:
struct alignas(16) OneLightF {
  float p_inv2[3];  // P_k / A_k^2
  float oi_p;       // (o' / A).P; NaN: the light is too near (kOneLightRatio), L and H formed
};
static_assert(sizeof(OneLightF) == 4 * sizeof(float));
// The terms of |L|^2 and N.L cancel as the light nears a surface: their sum is smaller
// than each by up to (|P| + |S - E|) / |P - S| (S the hit), squared for |L|^2. An
// ellipsoid takes the dot products only where that ratio is at most kOneLightRatio at every
// point of its bounding ball (OneLightRatio, src/plan/plan_vectors.h): then |L|^2 errs by
// at most ~4 kOneLightRatio^2 ulps more than the vector's own, so 1/|L| by
// kOneLightRsqrtError more (the plan takes it off rsqrt_tolerance_all), and N.L by about
// kOneLightRatio times the cheap normal's own kappa ulps.
inline constexpr double kOneLightRatio = 2.0;
// N.L's terms (o' / A).P and t D.(P / A^2) are each up to kappa (ShadeGeomF) times N.L's
// scale, as N's are (CheapNormal), but their sum errs 3-4 times more than the vectors' N.L
// (random scenes of small ellipsoids, kappa up to 128: 1e-4 against 3e-5 in float colour,
// TestOneLightDotsMatchVectors): only ellipsoids up to this kappa take the dot products.
inline constexpr double kOneLightKappa = 32.0;
inline constexpr double kOneLightRsqrtError = 2.0 * kOneLightRatio * kOneLightRatio * 0x1p-24;


// Largest magnitude of a float record value: kernels multiply coefficients by pixel offsets
// squared (up to 2^40) and still stay below float's 3.4e38.
inline constexpr float kFloatRecordLimit = 1e24f;

// Where each ellipsoid can be hit (src/plan/screen_bounds.h): the pixel rectangle its rays
// may hit and a lower bound of their t, rounded down to float; and which ellipsoid it is.
//
// The plan's per-ellipsoid arrays are in the plan's order, not the scene's: a culled plan
// numbers ellipsoids in tile order (by the tile holding the top-left corner of their
// rectangle), so a tile's candidates sit together in memory. Kernels index records by the
// plan's number; `index` is the scene's, which decides equal-t ties (contract: the lower scene
// index wins) and is what winner ids (AuxBuffer) report.
struct CandidateBounds {
  int x0, y0, x1, y1;  // [x0, x1) x [y0, y1)
  float t_min;
  std::uint32_t index;  // in the scene
};

}  // namespace ell
