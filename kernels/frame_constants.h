// What the kernels read: everything derived once per frame by the plan (src/plan), in plain
// arrays. Kernels never allocate, lock, print or throw; they read this and write pixels.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "kernels/huge_pages.h"

namespace ell {

enum class ShadeMode : std::uint8_t { kLit, kUnlit };
enum class PixelType : std::uint8_t { kU8, kF32 };

// How the SIMD kernels solve the ray-ellipsoid quadratic (the error-vs-run-time report,
// tools/error_vs_time, measures each; docs/accuracy.md says what they cost and where they
// fail). kPixel is the default: it is the fastest and the only one whose float decisions
// do not degrade with |o'| (small, far or flat ellipsoids).
enum class Formula : std::uint8_t {
  kPixel,     // discriminant as a quadratic polynomial in pixel offsets from a per-ellipsoid
              // expansion point, coefficients formed in double by the plan; stable roots;
              // normal from the ray's offset, no o' + t d' cancellation
  kLagrange,  // |d'|^2 - |d' x o'|^2 from the float direction; stable roots (Ray Tracing
              // Gems ch. 7); normal o' + t d'
  kTextbook,  // b^2 - a c from the float direction; roots (-b -+ sqrt(disc)) / a
};
inline const char* FormulaName(Formula f) {
  return f == Formula::kPixel ? "pixel" : f == Formula::kLagrange ? "lagrange" : "textbook";
}

// Lit shading's 1 / |N| and 1 / |H| in the SIMD kernels: the hardware's approximate
// reciprocal square root with or without one Newton step. Each only scales a dot product
// (N.L and N.H), so its relative error e moves a colour by at most
// e kd Id + ((1 + e)^(2n) - 1) ks Is per light and channel (the exponent n raises N.H's
// error with it); the plan turns the scene's materials and lights into the largest e that
// keeps this within kApproxRsqrtBudgetLevels of 8-bit output (FrameConstants::
// rsqrt_tolerance), and each target knows its own e (ApproxRsqrtError, kernels/
// trace_tile.h). L's and V's 1/sqrt (1 / |L|, 1 / |D|) move H itself, by up to 2e, and its
// direction by up to 4e / |H|, without bound where L is nearly -V; the plan bounds |H| from
// below where it can (every hit point outside the ball whose diameter is the eye-to-light
// segment, for every light: there the two are seen less than 90 degrees apart, and
// |H| > sqrt(2)), and then a second tolerance covers all four (rsqrt_tolerance_all).
// kAuto leaves the steps out wherever the target's e is within the scene's tolerance, first
// those of 1 / |N| and 1 / |H|, then those of 1 / |L| and 1 / |D| too; kNewton always
// refines; kApprox never does (a variant for the error-vs-time report).
enum class RsqrtMode : std::uint8_t { kAuto, kNewton, kApprox };
inline const char* RsqrtModeName(RsqrtMode m) {
  return m == RsqrtMode::kAuto ? "auto" : m == RsqrtMode::kNewton ? "newton" : "approx";
}
// Half a level of 8-bit output: with the float path's own error (about 1e-3 levels,
// docs/accuracy.md) a colour stays within the contract's 1 level of the exact one.
inline constexpr double kApproxRsqrtBudgetLevels = 0.5;

// Per-ellipsoid material as shading reads it.
struct ShadeRecord {
  glm::dvec3 ambient, diffuse, specular;
  double n;
  std::array<std::uint8_t, 3> unlit8;  // contract: unlit 8-bit = quantized diffuse, in double
};

struct LightRecord {
  glm::dvec3 position, ambient, diffuse, specular;
};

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

// The one light's factors for plan number `id`, or null (no one_light_f, or NaN-marked).
struct FrameConstants;
inline const OneLightF* OneLightFor(const FrameConstants& f, std::size_t id);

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

// What a tile kernel reports: ray-ellipsoid tests made (lanes x packet tests for SIMD) and
// pixels that hit something.
struct TileCounts {
  std::uint64_t tests = 0;
  std::uint64_t hits = 0;
  TileCounts& operator+=(const TileCounts& o) {
    tests += o.tests, hits += o.hits;
    return *this;
  }
};

struct FrameConstants {
  int width = 0, height = 0;
  ShadeMode mode = ShadeMode::kLit;

  // Rays (docs/contract.md "Visibility"): R(t) = eye + t D with D(i, j) = dir00 + i dir_dx + j dir_dy,
  // the direction through the centre of pixel column i, row j. The window is at t = 1.
  glm::dvec3 eye{0.0};
  glm::dvec3 dir00{0.0}, dir_dx{0.0}, dir_dy{0.0};

  // Per ellipsoid, SoA (docs/rendering.md, "The intersection"): o' = (E - C) / A, inv_axes = 1 / A,
  // c = |o'|^2 - 1. Per ray only d' = D / A and the quadratic remain. For the scalar paths
  // only: empty in a plan without PlanOptions::double_records.
  BigVector<double> ox, oy, oz;
  BigVector<double> ix, iy, iz;
  BigVector<double> c;
  BigVector<ShadeRecord> material;
  std::vector<LightRecord> lights;

  // The same in float for the SIMD kernels.
  Formula formula = Formula::kPixel;
  RsqrtMode rsqrt = RsqrtMode::kAuto;
  // The largest relative error of 1 / |N| and 1 / |H| that keeps every colour of the frame
  // within kApproxRsqrtBudgetLevels (RsqrtMode); 0 for unlit frames (no shading).
  double rsqrt_tolerance = 0.0;
  // The same for all four of 1 / |N|, 1 / |H|, 1 / |L| and 1 / |D| (RsqrtToleranceAll): 0
  // where the plan cannot bound |H| from below. Never above rsqrt_tolerance.
  double rsqrt_tolerance_all = 0.0;
  // Lit plans: every point of every ellipsoid sees each light within 90 degrees of the eye
  // (ShadeExtremes::cos_min > 0, src/plan/plan_vectors.h), so |H|^2 = 2 + 2 L.V >= 2 at
  // every hit, and the computed |H|^2, which errs by well under 1 (a few approximate
  // 1/sqrt's relative errors), is never 0: shading leaves out its guards for L + V = 0
  // (HLen2ForRsqrt, AddTerms). False: they are made.
  bool h_bounded = false;
  BigVector<QuadricF> quadric_f;  // empty unless formula is kLagrange or kTextbook
  BigVector<PixelQuadricF> pixel_quadric_f;
  BigVector<ShadeGeomF> shade_geom_f;  // lit plans only
  BigVector<ShadeF> shade_f;  // lit plans only
  // Unlit plans only: the colour of 8-bit output, r | g << 8 | b << 16 (ShadeRecord::unlit8,
  // quantized in double), and of float output, the diffuse rounded to float.
  BigVector<std::int32_t> unlit_rgb8;
  BigVector<UnlitF> unlit_f;
  std::vector<LightF> lights_f;
  // Lit kPixel frames with exactly one light: per ellipsoid, the light's factors (OneLightF,
  // OneLightFor); else empty, and shading forms L and H.
  BigVector<OneLightF> one_light_f;
  BigVector<CandidateBounds> bounds;  // per ellipsoid, for the early exits and ties

  std::size_t count() const { return pixel_quadric_f.size(); }  // every plan has these
};

inline const OneLightF* OneLightFor(const FrameConstants& f, std::size_t id) {
  if (f.one_light_f.empty()) return nullptr;
  const OneLightF* r = &f.one_light_f[id];
  return r->oi_p == r->oi_p ? r : nullptr;  // (NaN: not usable)
}

// How many ellipsoids OneLightFor serves (--stats, tests).
inline std::size_t OneLightCount(const FrameConstants& f) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < f.one_light_f.size(); ++k) n += OneLightFor(f, k) != nullptr;
  return n;
}

// Whether lit shading leaves out the Newton step of 1 / |N| and 1 / |H| on a target whose
// approximate 1/sqrt has relative error at most `target_error` (0: not known, always
// refined). One rule for the kernels and for what --stats reports.
inline bool UseApproxRsqrt(const FrameConstants& f, double target_error) {
  switch (f.rsqrt) {
    case RsqrtMode::kNewton:
      return false;
    case RsqrtMode::kApprox:
      return true;
    case RsqrtMode::kAuto:
      break;
  }
  return target_error > 0.0 && target_error <= f.rsqrt_tolerance;
}

// Whether, besides (UseApproxRsqrt), lit shading leaves out the Newton steps of 1 / |L| and
// 1 / |D| too.
inline bool UseApproxRsqrtAll(const FrameConstants& f, double target_error) {
  if (!UseApproxRsqrt(f, target_error)) return false;
  return f.rsqrt == RsqrtMode::kApprox || target_error <= f.rsqrt_tolerance_all;
}

// Where a tile's pixels go: row y of the frame starts at data + (y - y_origin) * row_stride
// elements (a whole frame has y_origin = 0; a streamed band has its first row).
struct PixelBuffer {
  void* data = nullptr;
  PixelType type = PixelType::kU8;
  int channels = 3;  // 3 = RGB, 4 = RGB + coverage alpha
  std::ptrdiff_t row_stride = 0;  // elements (not bytes) from one row to the next
  int y_origin = 0;
  // Clear runs of background with non-temporal stores: the buffer is far bigger than the
  // caches, so ordinary stores would read every line from memory before writing it
  // (kNonTemporalBytes; ClearRect in kernels/trace_tile.h).
  bool non_temporal = false;
  // Bytes of one element (a channel of a pixel).
  std::size_t ElementBytes() const { return type == PixelType::kU8 ? 1 : sizeof(float); }
};
// The most float lanes a kernel's packet holds on any target built here (AVX-512: 16). A
// packet's lanes step from its first direction, formed in double at its first pixel
// (PixelDirection), so two jobs give a pixel the same bits only where their packets begin
// at the same columns: the plan makes every tile edge a multiple of this (BuildFramePlan), as
// every target's packet width divides it, so a pixel's packet holds the same pixels in any
// tile and in a run of tiles (KernelJobEnd).
inline constexpr int kMaxPacketLanes = 16;
// A lit covered tile's rows in a non-temporal RGB8 frame are staged in the caches up to this
// many pixels of a row at a time, then streamed into the frame (ShadeCoveredRows).
inline constexpr int kStagedRowPixels = 512;
// Frames of at least this many bytes are cleared with non-temporal stores (L3 caches hold
// up to about 32 MiB). PERF: BM_Formula/*/canonical*/16384 (805 MB frames).
inline constexpr std::size_t kNonTemporalBytes = std::size_t(32) << 20;
// In such a frame, a fill's rows of at least this many bytes are long runs: streamed, or
// written with ordinary vector stores where the renderer finds those faster (FillPolicy,
// src/render/fill_policy.h); shorter ones share cache lines with the tiles beside them,
// and streaming part of a line costs more than reading it (FillRectImpl, trace_tile.cpp).
inline constexpr std::size_t kStreamRunBytes = 1024;
// Whether columns [x0, x1) of a row of `out` are such a long run.
inline bool LongRun(const PixelBuffer& out, int x0, int x1) {
  return out.non_temporal &&
         std::size_t(x1 - x0) * std::size_t(out.channels) * out.ElementBytes() >= kStreamRunBytes;
}

// Optional per-pixel outputs for tests and tools: the winner's scene index (-1 = miss) and
// its t.
// Same row layout as the frame (row y at (y - y_origin) * row_stride); null = not wanted.
struct AuxBuffer {
  std::int32_t* id = nullptr;
  float* t = nullptr;
  std::ptrdiff_t row_stride = 0;
  int y_origin = 0;
};

// One tile: pixels [x0, x1) x [y0, y1), the ellipsoids that may cover it sorted by
// ascending bounds.t_min (kernels stop a packet once every lane's hit is nearer than the
// next candidate's t_min and skip candidates whose rectangle misses the packet; equal t
// goes to the lower scene index whatever the order), and where the pixels go.
//
// `cover` >= 0: the tile's only candidate, near-only, whose silhouette covers every pixel of
// the tile (FramePlan::tile_cover): an unlit kernel fills the tile with its colour, a lit
// one solves and shades every pixel without a scan, an early-exit test or a miss test.
struct TileJob {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  const std::uint32_t* candidates = nullptr;
  std::size_t num_candidates = 0;
  std::int32_t cover = -1;
  PixelBuffer out;
  AuxBuffer aux;
};

}  // namespace ell
