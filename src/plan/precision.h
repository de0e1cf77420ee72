// Which arithmetic each ellipsoid's pixels need (docs/accuracy.md, "Which path an ellipsoid
// takes"). The float kernels meet the stated precision only for ellipsoids whose shape,
// position and material keep their float errors small; the plan decides per ellipsoid, from
// the scene's values, whether the frame's float path may render it, and routes the others to
// the double-precision path (the renderer traces every pixel of their screen rectangles with
// it: RenderRows).
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

#include "src/plan/frame_constants.h"
#include "src/scene/scene.h"

namespace ell {

// The arithmetic of the kernel a plan is for: the float SIMD kernels (formula kPixel), the
// float scalar path, or the double scalar path (which takes every ellipsoid itself).
enum class KernelFamily : std::uint8_t { kSimd, kScalarFloat, kScalarDouble };

// The largest error, in units of the colour's [0, 1] scale, that a float normal may add to a
// lit colour: with the approximate 1/sqrt's kApproxRsqrtBudgetLevels (half a level) and the
// float path's own rounding (about 1e-3 levels) it keeps every colour within 1 level of the
// exact one.
inline constexpr double kNormalBudget = 0.45 / 255.0;

// Float's unit roundoff, 2^-24.
inline constexpr double kFloatEpsilon = 0x1p-24;

// The scalar float path (Lagrange discriminant from the float ray) moves a ray by about
// kappa ulps in the ellipsoid's unit space, where kappa = max |o'_k|: up to this kappa that
// stays two orders of magnitude inside the stated grazing precision (src/verify/tolerances.h:
// 1e-4 in |1 - r^2|), and depths within its 1e-5 depth-tie precision.
inline constexpr double kScalarFloatMaxKappa = 64.0;

// The float SIMD kernels' largest intermediate magnitude that stays clear of float overflow
// when squared and summed (|N|^2 of the offset normal, p' a / A, and of the cheap one), and
// the smallest one whose square stays clear of float's subnormals.
inline constexpr double kFloatNormalMax = 1e17, kFloatNormalMin = 1e-17;

// What the plan knows about one ellipsoid when it decides.
struct PrecisionInput {
  glm::dvec3 centre, axes;
  const Material* material;
  glm::dvec3 eye;
  // The lights' summed diffuse and specular intensities (per channel).
  glm::dvec3 diffuse_light, specular_light;
  // Bounds of |D|^2 over the rays that may hit it (its screen rectangle's corners) and of
  // |D| from below (the window distance: D's component along the look direction).
  double dir_len2_max, dir_len_min;
  ShadeMode mode;
  const PointLight* lights = nullptr;  // the scene's lights (for the scalar float path)
  std::size_t num_lights = 0;
};

// How a plan for `family` renders an ellipsoid's pixels: with the float path as it is; with
// the float path but never the cheap normal (the SIMD kernels, where only the offset normal
// is precise enough: FrameConstants::shade_geom_f's kappa marks it); or with the double
// path. kScalarDouble renders everything itself (kFloat: nothing to route).
enum class Route : std::uint8_t { kFloat, kFloatOffsetNormal, kDouble };
Route ChooseRoute(KernelFamily family, const PrecisionInput& in);

// A quick, conservative ChooseRoute for the SIMD kernels' lit frames, from an ellipsoid's o',
// 1/A and material as its float records hold them (in the plan's order: the scene is not
// read), and `lights`' light sums, |D| bounds and light count (its centre, axes and material
// unused): true only where ChooseRoute says Route::kFloat; false says nothing.
bool QuickFloat(const glm::dvec3& o_prime, const glm::dvec3& inv, const Material& material,
                const PrecisionInput& lights);

}  // namespace ell
