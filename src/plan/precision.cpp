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

// [doc:normal-growth]
double FloatNormalGrowth(const PrecisionInput& in) {
  const glm::dvec3 inv = 1.0 / in.axes;
  const glm::dvec3 o_prime = (in.eye - in.centre) * inv;
  const double inv_min = std::min({inv.x, inv.y, inv.z});
  // The offset normal (L x d' + s d') i: each component of L x d' + s d' errs by a few ulps
  // of a = |d'|^2 (its terms are each at most a on a hit), and s = sqrt(disc) by up to 200
  // ulps of sqrt(a) at rays the stated grazing precision does not excuse (disc >= 1e-4 a):
  // the component k errs by up to 216 ulps of a i_k, while |N| >= a min_k i_k.
  const double offset = 216.0 * glm::length(inv) / inv_min;
  // The cheap normal t D / A^2 + o' / A: component k is i_k (t d'_k + o'_k), whose terms are
  // each about |o'_k| + 1 (on the surface |p'| = 1), each rounded a few times and t itself
  // a few ulps off (8 ulps of them together), and t errs by up to 200 ulps of |b| / a near
  // grazing, which is 200 ulps of i_k more; |N| >= min_k i_k.
  const glm::dvec3 term = inv * (8.0 * (glm::abs(o_prime) + 1.0) + 200.0);
  const double kappa = std::max({std::abs(o_prime.x), std::abs(o_prime.y), std::abs(o_prime.z)});
  // A packet whose winners are not all cheap takes the offset normal for every lane, so a
  // cheap ellipsoid may be shaded either way.
  return kappa < double(kCheapNormalKappa) ? std::max(offset, glm::length(term) / inv_min)
                                           : offset;
}
// [/doc:normal-growth]

// [doc:float-path-holds]
bool FloatPathHolds(KernelFamily family, const PrecisionInput& in) {
  if (family == KernelFamily::kScalarDouble) return true;
  const glm::dvec3 inv = 1.0 / in.axes;
  const glm::dvec3 o_prime = (in.eye - in.centre) * inv;
  const double kappa = std::max({std::abs(o_prime.x), std::abs(o_prime.y), std::abs(o_prime.z)});
  if (family == KernelFamily::kScalarFloat && !(kappa <= kScalarFloatMaxKappa)) return false;
  if (in.mode == ShadeMode::kUnlit) return true;  // no normal: the hit decides the colour
  const double inv_min = std::min({inv.x, inv.y, inv.z});
  const double inv_max = std::max({inv.x, inv.y, inv.z});
  // The normal's magnitudes stay inside float's range: the offset normal is about a i with
  // a = |d'|^2 between |D|^2 min i^2 and |D|^2 max i^2, the cheap one about |p'| i.
  const double a_max = in.dir_len2_max * inv_max * inv_max;
  const double a_min = in.dir_len_min * in.dir_len_min * inv_min * inv_min;
  const double cheap_max = 2.0 * glm::length(inv * (glm::abs(o_prime) + 1.0));
  if (!(2.0 * a_max * inv_max <= kFloatNormalMax && a_min * inv_min >= kFloatNormalMin &&
        cheap_max <= kFloatNormalMax && inv_min >= kFloatNormalMin))
    return false;
  double normal_error = FloatNormalGrowth(in) * kFloatEpsilon;
  if (family == KernelFamily::kScalarFloat) {
    // The scalar float path forms the hit S = E + t D and L = P - S in the scene's own
    // coordinates: L errs by a few ulps of |P| + |E| + |S - E| against its length, which
    // is at least the light's distance from the ellipsoid's bounding sphere. A direction
    // error of L moves N.L and N.H as one of N does.
    const double r_max = std::max({in.axes.x, in.axes.y, in.axes.z});
    const double reach = glm::length(in.centre - in.eye) + r_max;
    for (std::size_t l = 0; l < in.num_lights; ++l) {
      const glm::dvec3 p = in.lights[l].position;
      const double gap = glm::length(p - in.centre) - r_max;
      if (!(gap > 0.0)) return false;
      const double scale = glm::length(p) + glm::length(in.eye) + reach;
      normal_error = std::max(normal_error, 8.0 * kFloatEpsilon * scale / gap);
    }
  }
  return ColourError(*in.material, in.diffuse_light, in.specular_light, normal_error) <=
         kNormalBudget;
}
// [/doc:float-path-holds]

}  // namespace ell
