#include "src/plan/precision.h"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

namespace ell {
namespace {

// The colour error (on [0, 1]) that a relative error `normal_error` in the normal's direction
// may cause: N.L and N.H move by at most that much, the diffuse term by kd Ld times it, and
// the specular power x^n by n times it where n >= 1 (its slope on [0, 1]), or by at most
// normal_error^n where 0 < n < 1 (x^n's largest rise over an interval of that length); x^0
// is 1 whatever x is. Per channel, the largest.
double ColourError(const Material& m, const glm::dvec3& diffuse_light,
                   const glm::dvec3& specular_light, double normal_error) {
  const double power = m.n == 0.0  ? 0.0
                       : m.n >= 1.0 ? m.n * normal_error
                                    : std::pow(normal_error, m.n);
  double worst = 0.0;
  for (int c = 0; c < 3; ++c)
    worst = std::max(worst, m.diffuse[c] * diffuse_light[c] * normal_error +
                                m.specular[c] * specular_light[c] * power);
  return worst;
}

double Kappa(const glm::dvec3& o_prime) {
  return std::max({std::abs(o_prime.x), std::abs(o_prime.y), std::abs(o_prime.z)});
}

// Whether the float path's magnitudes stay inside float's range for this ellipsoid: the
// offset normal is about a i with a = |d'|^2 between |D|^2 min i^2 and |D|^2 max i^2, the
// cheap one about |p'| i; |N|^2 must neither overflow nor underflow.
bool NormalInRange(double dir_len2_max, double dir_len_min, const glm::dvec3& inv,
                   const glm::dvec3& o_prime, double margin = 1.0) {
  const double inv_min = std::min({inv.x, inv.y, inv.z});
  const double inv_max = std::max({inv.x, inv.y, inv.z});
  const double a_max = dir_len2_max * inv_max * inv_max;
  const double a_min = dir_len_min * dir_len_min * inv_min * inv_min;
  const double cheap_max = 2.0 * glm::length(inv * (glm::abs(o_prime) + 1.0));
  return margin * 2.0 * a_max * inv_max <= kFloatNormalMax &&
         a_min * inv_min >= margin * kFloatNormalMin && margin * cheap_max <= kFloatNormalMax &&
         inv_min >= margin * kFloatNormalMin;
}


// [doc:normal-growth]

// Bounds of the float kernels' relative error in the normal's direction at any hit of an
// ellipsoid of 1/A `inv` and o' = (E - C) / A, divided by float's epsilon, for the two forms
// kernels/shade-inl.h takes: the offset normal (L x d' + s d') / A and the cheap one
// t D / A^2 + o' / A.
double OffsetNormalGrowth(const glm::dvec3& inv) {
  // The offset normal (L x d' + s d') i: each component of L x d' + s d' errs by a few ulps
  // of a = |d'|^2 (its terms are each at most a on a hit), and s = sqrt(disc) by up to 200
  // ulps of sqrt(a) at rays the stated grazing precision does not excuse (disc >= 1e-4 a):
  // the component k errs by up to 216 ulps of a i_k, while |N| >= a min_k i_k.
  return 216.0 * glm::length(inv) / std::min({inv.x, inv.y, inv.z});
}

// The ulps of rounding CheapNormalGrowth takes: 32 where one light's dot products may form
// N.L from the cheap normal (kappa up to kOneLightKappa), else 8.
double CheapRounding(std::size_t num_lights, double kappa, double margin) {
  return num_lights == 1 && kappa <= margin * kOneLightKappa ? 32.0 : 8.0;
}

double CheapNormalGrowth(const glm::dvec3& inv, const glm::dvec3& o_prime, double rounding) {
  // The cheap normal t D / A^2 + o' / A: component k is i_k (t d'_k + o'_k), whose terms are
  // each about |o'_k| + 1 (on the surface |p'| = 1), each rounded a few times and t itself
  // a few ulps off (8 ulps of them together), and t errs by up to 200 ulps of |b| / a near
  // grazing, which is 200 ulps of i_k more; |N| >= min_k i_k. With one light and kappa up to
  // kOneLightKappa, N.L is formed from the cheap normal's dot products, whose sum errs up to
  // 4 times more (src/plan/float_records.h, kOneLightKappa): `rounding` is 32 ulps there, 8
  // elsewhere.
  const glm::dvec3 term = inv * (rounding * (glm::abs(o_prime) + 1.0) + 200.0);
  return glm::length(term) / std::min({inv.x, inv.y, inv.z});
}

// [/doc:normal-growth]

// Whether a normal whose direction errs by up to `growth` ulps keeps `material`'s colour
// within kNormalBudget under `in`'s lights, with the error and the colour taken `margin`
// times larger (1: exact inputs).
bool WithinBudget(const Material& material, const PrecisionInput& in, double growth,
                  double margin) {
  return margin * ColourError(material, in.diffuse_light, in.specular_light,
                              margin * growth * kFloatEpsilon) <= kNormalBudget;
}

// The SIMD kernels' route for an ellipsoid of 1/A `inv`, o' and `material` under `in`'s
// lights and |D| bounds. The SIMD kernels take the offset normal for a packet whose winners
// are not all cheap (kappa < kCheapNormalKappa), so a cheap ellipsoid may be shaded either
// way; where the cheap normal alone falls short the plan marks the ellipsoid so that it
// never takes it. `margin` (and `range_margin`, for the magnitudes) takes every bound that
// much more strictly, for inputs rounded to float; 1 for exact ones.
Route SimdRoute(const glm::dvec3& inv, const glm::dvec3& o_prime, const Material& material,
                const PrecisionInput& in, double margin, double range_margin) {
  if (!NormalInRange(in.dir_len2_max, in.dir_len_min, inv, o_prime, range_margin))
    return Route::kDouble;
  if (!WithinBudget(material, in, OffsetNormalGrowth(inv), margin)) return Route::kDouble;
  const double kappa = Kappa(o_prime);
  if (kappa >= margin * double(kCheapNormalKappa) ||
      WithinBudget(material, in,
                   CheapNormalGrowth(inv, o_prime, CheapRounding(in.num_lights, kappa, margin)),
                   margin))
    return Route::kFloat;
  return Route::kFloatOffsetNormal;
}

}  // namespace

// [doc:choose-route]
Route ChooseRoute(KernelFamily family, const PrecisionInput& in) {
  if (family == KernelFamily::kScalarDouble) return Route::kFloat;  // (its own arithmetic)
  const glm::dvec3 inv = 1.0 / in.axes;
  const glm::dvec3 o_prime = (in.eye - in.centre) * inv;
  const double kappa = Kappa(o_prime);
  if (family == KernelFamily::kScalarFloat && !(kappa <= kScalarFloatMaxKappa))
    return Route::kDouble;
  if (in.mode == ShadeMode::kUnlit) return Route::kFloat;  // no normal: the hit decides
  if (family == KernelFamily::kSimd) return SimdRoute(inv, o_prime, *in.material, in, 1.0, 1.0);
  if (!NormalInRange(in.dir_len2_max, in.dir_len_min, inv, o_prime)) return Route::kDouble;
  // The scalar float path forms the normal as o' + t d' (the cheap form), and the hit
  // S = E + t D and L = P - S in the scene's own coordinates: L errs by a few ulps of
  // |P| + |E| + |S - E| against its length, which is at least the light's distance from
  // the ellipsoid's bounding sphere. A direction error of L moves N.L and N.H as one of N.
  double growth = CheapNormalGrowth(inv, o_prime, CheapRounding(in.num_lights, kappa, 1.0));
  const double r_max = std::max({in.axes.x, in.axes.y, in.axes.z});
  const double reach = glm::length(in.centre - in.eye) + r_max;
  for (std::size_t l = 0; l < in.num_lights; ++l) {
    const glm::dvec3 p = in.lights[l].position;
    const double gap = glm::length(p - in.centre) - r_max;
    if (!(gap > 0.0)) return Route::kDouble;
    const double scale = glm::length(p) + glm::length(in.eye) + reach;
    growth = std::max(growth, 8.0 * scale / gap);
  }
  return WithinBudget(*in.material, in, growth, 1.0) ? Route::kFloat : Route::kDouble;
}
// [/doc:choose-route]

bool QuickFloat(const glm::dvec3& o_prime, const glm::dvec3& inv, const Material& material,
                const PrecisionInput& lights) {
  // o', 1/A and the material rounded to float err by 2^-24 relative, which moves every bound
  // by less than kMargin, and the magnitudes by less than half.
  constexpr double kMargin = 1.0 + 1e-4;
  return SimdRoute(inv, o_prime, material, lights, kMargin, 2.0) == Route::kFloat;
}

}  // namespace ell
