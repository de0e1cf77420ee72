// What the kernels read: everything derived once per frame by the plan, in plain arrays.
// Kernels never allocate, lock, print or throw; they read this and write pixels.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "src/base/big_vector.h"
#include "src/plan/float_records.h"

namespace ell {

enum class ShadeMode : std::uint8_t { kLit, kUnlit };

// How the SIMD kernel renders a tile, as the plan names it (FramePlan::Path); the kernel
// dispatches on it in one switch (kernels/trace_tile.cpp), and may take the general path
// where the output has no shortcut of its own.
enum class TilePath : std::uint8_t {
  kBackground,  // no candidate: cleared, no ray test
  kCovered,     // one near-only candidate covers every pixel (FramePlan::tile_cover):
                // unlit, filled with its colour; lit, solved and shaded with no scan or test
  kLone,        // one near-only candidate of a kPixel plan that need not cover the tile: its
                // discriminant decides each pixel, no scan, no merge
  kGeneral,     // the pair loop: the candidate scan, roots, merge and early exit
};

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



struct FrameConstants {
  int width = 0, height = 0;
  ShadeMode mode = ShadeMode::kLit;

  // Rays (docs/contract.md "Visibility"): R(t) = eye + t D with
  // D(i, j) = dir00 + i dir_dx + j dir_dy, the direction through the centre of pixel column i,
  // row j. The window is at t = 1.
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

// The most float lanes a kernel's packet holds on any target built here (AVX-512: 16). A
// packet's lanes step from its first direction, formed in double at its first pixel
// (PixelDirection), so two jobs give a pixel the same bits only where their packets begin
// at the same columns: the plan makes every tile edge a multiple of this (BuildFramePlan), as
// every target's packet width divides it, so a pixel's packet holds the same pixels in any
// tile and in a run of tiles (KernelJobEnd).
inline constexpr int kMaxPacketLanes = 16;

}  // namespace ell
