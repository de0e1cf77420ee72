// The scalar reference path: one ray at a time, templated on the arithmetic type T (float or
// double), written to be obviously correct. Every SIMD result is tested against it.
// Header-only so tests and benchmarks can instantiate it for any T.
#pragma once

#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "kernels/trace_tile.h"
#include "src/base/quantize.h"

namespace ell::scalar {

template <class T>
using Vec3 = glm::vec<3, T, glm::defaultp>;

template <class T>
inline constexpr T kInf = std::numeric_limits<T>::infinity();

template <class T>
struct RayHit {
  T t = kInf<T>;
  std::int32_t id = -1;  // the plan's number of the winner; -1: the ray hits nothing
  bool hit() const { return id >= 0; }
};

// [doc:scalar-root]
// Visible root of one ray and one ellipsoid (docs/contract.md "Visibility"), in the ellipsoid's unit
// space: |o' + t d'|^2 = 1, i.e. a t^2 + 2 b t + c = 0 with a = d'.d', b = d'.o',
// c = |o'|^2 - 1. Returns the smallest root t >= 1, or +inf when there is none.
template <class T>
inline T VisibleRoot(const Vec3<T>& d_prime, const Vec3<T>& o_prime, T c) {
  const T a = glm::dot(d_prime, d_prime);
  const T b = glm::dot(d_prime, o_prime);
  // Discriminant in Lagrange form (Ray Tracing Gems ch. 7): b^2 - a c = |d'|^2 - |d' x o'|^2.
  // The textbook form subtracts two nearly equal huge numbers when |o'| >> 1 (a small or far
  // ellipsoid); this one does not.
  const Vec3<T> d_cross_o = glm::cross(d_prime, o_prime);
  const T disc = a - glm::dot(d_cross_o, d_cross_o);
  if (!(disc >= T(0))) return kInf<T>;  // NaN-aware: NaN misses. Tangent (disc = 0) hits.
  // Stable roots: q = -(b + sign(b) sqrt(disc)); the roots are q / a and c / q.
  const T q = -(b + std::copysign(std::sqrt(disc), b));
  if (q == T(0)) return kInf<T>;  // b = disc = 0: eye on the surface, double root t = 0 < 1
  const T r0 = q / a, r1 = c / q;
  const T t_near = std::fmin(r0, r1), t_far = std::fmax(r0, r1);
  // On or beyond the window (t >= 1); when the window cuts the ellipsoid the far root is seen.
  if (t_near >= T(1)) return t_near;
  if (t_far >= T(1)) return t_far;
  return kInf<T>;
}
// [/doc:scalar-root]

template <class T>
inline Vec3<T> OPrime(const FrameConstants& f, std::uint32_t id) {
  return Vec3<T>(T(f.ox[id]), T(f.oy[id]), T(f.oz[id]));
}
template <class T>
inline Vec3<T> InvAxes(const FrameConstants& f, std::uint32_t id) {
  return Vec3<T>(T(f.ix[id]), T(f.iy[id]), T(f.iz[id]));
}

// [doc:scalar-closest]
// Closest visible hit over the candidates; equal t goes to the lower scene index (docs/contract.md;
// the plan's numbers are in tile order, CandidateBounds::index is the scene's).
// Tests every candidate (the reference does not cull); `tests`, if given, counts them.
// kDepthOrdered: the candidates are in ascending bounds.t_min order, and the ray stops at the
// first whose t_min is beyond its hit (strictly: a tie is still tested), as the SIMD kernels
// do; the double path's rectangles use it.
template <class T, bool kDepthOrdered = false>
inline RayHit<T> TraceRay(const FrameConstants& f, const Vec3<T>& dir,
                          const std::uint32_t* candidates, std::size_t num_candidates,
                          std::uint64_t* tests = nullptr) {
  RayHit<T> best;
  std::size_t k = 0;
  for (; k < num_candidates; ++k) {
    const std::uint32_t id = candidates[k];
    if constexpr (kDepthOrdered) {
      if (best.t < T(f.bounds[id].t_min)) break;
    }
    const T t = VisibleRoot(dir * InvAxes<T>(f, id), OPrime<T>(f, id), T(f.c[id]));
    if (t < best.t ||
        (t == best.t && t < kInf<T> && f.bounds[id].index < f.bounds[best.id].index))
      best = {t, static_cast<std::int32_t>(id)};
  }
  if (tests) *tests += k;
  return best;
}
// [/doc:scalar-closest]

// Direction through the centre of pixel (x, y), computed in double and rounded once to T.
template <class T>
inline Vec3<T> PixelDirection(const FrameConstants& f, int x, int y) {
  return Vec3<T>(f.dir00 + double(x) * f.dir_dx + double(y) * f.dir_dy);
}

// [doc:scalar-shade]
// Blinn-Phong at the hit (docs/contract.md "Colour"), clamped to [0,1].
template <class T>
inline Vec3<T> ShadeLit(const FrameConstants& f, const Vec3<T>& dir, const RayHit<T>& hit) {
  const auto id = static_cast<std::uint32_t>(hit.id);
  const ShadeRecord& m = f.material[id];
  const Vec3<T> eye(f.eye);
  const Vec3<T> s = eye + hit.t * dir;
  // Normal: (S - C) / A^2 = (o' + t d') / A, with d' = D / A, so no S - C cancellation.
  const Vec3<T> inv_axes = InvAxes<T>(f, id);
  Vec3<T> normal = glm::normalize((OPrime<T>(f, id) + hit.t * (dir * inv_axes)) * inv_axes);
  // V = normalize(E - S) = normalize(-t D) with t > 0.
  const Vec3<T> view = glm::normalize(-dir);
  if (glm::dot(normal, view) < T(0)) normal = -normal;  // the inside surface faces the eye
  const T n = T(m.n);
  Vec3<T> colour(T(0));
  for (const LightRecord& light : f.lights) {
    const Vec3<T> to_light = glm::normalize(Vec3<T>(light.position) - s);
    const T n_dot_l = std::fmax(T(0), glm::dot(normal, to_light));
    const Vec3<T> half_sum = to_light + view;
    T specular = T(0);  // contract: L + V = 0 gives no specular term
    if (half_sum != Vec3<T>(T(0))) {
      const T n_dot_h = std::fmax(T(0), glm::dot(normal, glm::normalize(half_sum)));
      specular = std::pow(n_dot_h, n);  // pow(0, 0) = 1, as the contract asks
    }
    colour += Vec3<T>(m.ambient) * Vec3<T>(light.ambient) +
              Vec3<T>(m.diffuse) * Vec3<T>(light.diffuse) * n_dot_l +
              Vec3<T>(m.specular) * Vec3<T>(light.specular) * specular;
  }
  return {Clamp01(colour.x), Clamp01(colour.y), Clamp01(colour.z)};
}
// [/doc:scalar-shade]

// Writes one pixel. 8-bit unlit pixels use the plan's double-precision quantized diffuse.
template <class T>
inline void StorePixel(const FrameConstants& f, const PixelBuffer& out, int x, int y,
                       const Vec3<T>& dir, const RayHit<T>& hit) {
  const std::ptrdiff_t offset = (y - out.y_origin) * out.row_stride + x * out.channels;
  if (out.type == PixelType::kU8) {
    std::uint8_t* p = static_cast<std::uint8_t*>(out.data) + offset;
    if (!hit.hit()) {
      p[0] = p[1] = p[2] = 0;
    } else if (f.mode == ShadeMode::kUnlit) {
      const auto& u = f.material[hit.id].unlit8;
      p[0] = u[0], p[1] = u[1], p[2] = u[2];
    } else {
      const Vec3<T> rgb = ShadeLit(f, dir, hit);
      p[0] = QuantizeUnorm8(rgb.x), p[1] = QuantizeUnorm8(rgb.y), p[2] = QuantizeUnorm8(rgb.z);
    }
    if (out.channels == 4) p[3] = hit.hit() ? 255 : 0;
  } else {
    float* p = static_cast<float*>(out.data) + offset;
    Vec3<T> rgb(T(0));
    if (hit.hit())
      rgb = f.mode == ShadeMode::kUnlit ? Vec3<T>(f.material[hit.id].diffuse)
                                        : ShadeLit(f, dir, hit);
    p[0] = float(rgb.x), p[1] = float(rgb.y), p[2] = float(rgb.z);
    if (out.channels == 4) p[3] = hit.hit() ? 1.0f : 0.0f;
  }
}

// The reference tile kernel (kDepthOrdered: TraceRay's).
template <class T, bool kDepthOrdered = false>
TileCounts TraceTile(const FrameConstants& f, const TileJob& job) {
  // The double constants exist only in plans built with PlanOptions::double_records.
  assert(f.c.size() == f.count() && f.material.size() == f.count());
  TileCounts counts;
  for (int y = job.y0; y < job.y1; ++y) {
    for (int x = job.x0; x < job.x1; ++x) {
      const Vec3<T> dir = PixelDirection<T>(f, x, y);
      const RayHit<T> hit =
          TraceRay<T, kDepthOrdered>(f, dir, job.candidates, job.num_candidates, &counts.tests);
      counts.hits += hit.hit();
      StorePixel(f, job.out, x, y, dir, hit);
      if (job.aux.id) {
        const std::ptrdiff_t at = (y - job.aux.y_origin) * job.aux.row_stride + x;
        job.aux.id[at] = hit.hit() ? std::int32_t(f.bounds[hit.id].index) : -1;
        if (job.aux.t) job.aux.t[at] = float(hit.t);
      }
    }
  }
  return counts;
}

}  // namespace ell::scalar
