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

}  // namespace

namespace {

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

}  // namespace

// [doc:normal-growth]
namespace {

// The two growths from 1/A and o' = (E - C) / A (OffsetNormalGrowth, CheapNormalGrowth).
double OffsetGrowth(const glm::dvec3& inv) {
  // The offset normal (L x d' + s d') i: each component of L x d' + s d' errs by a few ulps
  // of a = |d'|^2 (its terms are each at most a on a hit), and s = sqrt(disc) by up to 200
  // ulps of sqrt(a) at rays the stated grazing precision does not excuse (disc >= 1e-4 a):
  // the component k errs by up to 216 ulps of a i_k, while |N| >= a min_k i_k.
  return 216.0 * glm::length(inv) / std::min({inv.x, inv.y, inv.z});
}

double CheapGrowth(const glm::dvec3& inv, const glm::dvec3& o_prime, double rounding) {
  // The cheap normal t D / A^2 + o' / A: component k is i_k (t d'_k + o'_k), whose terms are
  // each about |o'_k| + 1 (on the surface |p'| = 1), each rounded a few times and t itself
  // a few ulps off (8 ulps of them together), and t errs by up to 200 ulps of |b| / a near
  // grazing, which is 200 ulps of i_k more; |N| >= min_k i_k. With one light and kappa up to
  // kOneLightKappa, N.L is formed from the cheap normal's dot products, whose sum errs up to
  // 4 times more (kernels/frame_constants.h, kOneLightKappa): `rounding` is 32 ulps there, 8
  // elsewhere.
  const glm::dvec3 term = inv * (rounding * (glm::abs(o_prime) + 1.0) + 200.0);
  return glm::length(term) / std::min({inv.x, inv.y, inv.z});
}

}  // namespace

double OffsetNormalGrowth(const PrecisionInput& in) { return OffsetGrowth(1.0 / in.axes); }

double CheapNormalGrowth(const PrecisionInput& in) {
  const glm::dvec3 inv = 1.0 / in.axes;
  const glm::dvec3 o_prime = (in.eye - in.centre) * inv;
  return CheapGrowth(inv, o_prime,
                     in.num_lights == 1 && Kappa(o_prime) <= kOneLightKappa ? 32.0 : 8.0);
}
// [/doc:normal-growth]

// [doc:choose-route]
Route ChooseRoute(KernelFamily family, const PrecisionInput& in) {
  if (family == KernelFamily::kScalarDouble) return Route::kFloat;  // (its own arithmetic)
  const glm::dvec3 inv = 1.0 / in.axes;
  const glm::dvec3 o_prime = (in.eye - in.centre) * inv;
  const double kappa = Kappa(o_prime);
  if (family == KernelFamily::kScalarFloat && !(kappa <= kScalarFloatMaxKappa))
    return Route::kDouble;
  if (in.mode == ShadeMode::kUnlit) return Route::kFloat;  // no normal: the hit decides
  if (!NormalInRange(in.dir_len2_max, in.dir_len_min, inv, o_prime)) return Route::kDouble;
  const auto within = [&](double growth) {
    return ColourError(*in.material, in.diffuse_light, in.specular_light,
                       growth * kFloatEpsilon) <= kNormalBudget;
  };
  if (family == KernelFamily::kScalarFloat) {
    // The scalar float path forms the normal as o' + t d' (the cheap form), and the hit
    // S = E + t D and L = P - S in the scene's own coordinates: L errs by a few ulps of
    // |P| + |E| + |S - E| against its length, which is at least the light's distance from
    // the ellipsoid's bounding sphere. A direction error of L moves N.L and N.H as one of N.
    double growth = CheapNormalGrowth(in);
    const double r_max = std::max({in.axes.x, in.axes.y, in.axes.z});
    const double reach = glm::length(in.centre - in.eye) + r_max;
    for (std::size_t l = 0; l < in.num_lights; ++l) {
      const glm::dvec3 p = in.lights[l].position;
      const double gap = glm::length(p - in.centre) - r_max;
      if (!(gap > 0.0)) return Route::kDouble;
      const double scale = glm::length(p) + glm::length(in.eye) + reach;
      growth = std::max(growth, 8.0 * scale / gap);
    }
    return within(growth) ? Route::kFloat : Route::kDouble;
  }
  // The SIMD kernels take the offset normal for a packet whose winners are not all cheap
  // (kappa < kCheapNormalKappa), so a cheap ellipsoid may be shaded either way; where the
  // cheap normal alone falls short the plan marks the ellipsoid so that it never takes it.
  if (!within(OffsetNormalGrowth(in))) return Route::kDouble;
  if (kappa >= double(kCheapNormalKappa) || within(CheapNormalGrowth(in))) return Route::kFloat;
  return Route::kFloatOffsetNormal;
}
// [/doc:choose-route]

bool QuickFloat(const glm::dvec3& o_prime, const glm::dvec3& inv, const Material& material,
                const PrecisionInput& lights) {
  // o', 1/A and the material rounded to float err by 2^-24 relative, which moves every bound
  // below by less than kMargin.
  constexpr double kMargin = 1.0 + 1e-4;
  if (!NormalInRange(lights.dir_len2_max, lights.dir_len_min, inv, o_prime, 2.0)) return false;
  const auto within = [&](double growth) {
    return kMargin * ColourError(material, lights.diffuse_light, lights.specular_light,
                                 kMargin * growth * kFloatEpsilon) <= kNormalBudget;
  };
  if (!within(OffsetGrowth(inv))) return false;
  return Kappa(o_prime) >= kMargin * double(kCheapNormalKappa) ||
         within(CheapGrowth(inv, o_prime,
                            lights.num_lights == 1 && Kappa(o_prime) <= kMargin * kOneLightKappa
                                ? 32.0
                                : 8.0));
}

}  // namespace ell
