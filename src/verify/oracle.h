// An independent rendering of docs/contract.md for tests and tools/error_vs_time: long double, the
// formulas as docs/contract.md writes them (window point from the camera basis, roots (-b +- sqrt)/2a,
// S - C for the normal), sharing no code with kernels/. The discriminant is taken in
// Lagrange form, b^2 - 4ac = 4 (|d'|^2 - |d' x o'|^2), so that even
// at |o'| = 1e7 (a 1e-6 ellipsoid 10 units away) long double keeps 12 digits of it. It also
// says how close each ray is to a decision (tangency, t = 1, a depth tie), so tests can tell
// a real disagreement from a ray that sits within the stated precision of one.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "src/scene/scene.h"

namespace ell::oracle {

using Real = long double;

struct V3 {
  Real x, y, z;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, V3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline V3 operator*(Real s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline V3 operator/(V3 a, V3 b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
inline Real Dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 Cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V3 Normalize(V3 a) { return (1 / std::sqrt(Dot(a, a))) * a; }
inline V3 FromGlm(const glm::dvec3& v) { return {Real(v.x), Real(v.y), Real(v.z)}; }

struct Sample {
  int id = -1;  // winning ellipsoid, -1 = miss
  Real t = std::numeric_limits<Real>::infinity();
  V3 colour{0, 0, 0};  // lit, clamped
  // Distance to a decision, relative to the quantities involved (0 = exactly on it):
  // min over ellipsoids of |1 - r^2|, r the ray's closest distance to the centre in the
  // ellipsoid's unit space: how far (relative to the ellipsoid's size) it is from grazing.
  Real tangency = std::numeric_limits<Real>::infinity();
  Real window = std::numeric_limits<Real>::infinity();    // min |t - 1| over all roots
  Real tie = std::numeric_limits<Real>::infinity();       // |t_best - t_second| / t_best
};

// Window point P of pixel (i, j) per docs/contract.md "The view", computed from scratch.
inline V3 WindowPoint(const Scene& s, int width, int height, int i, int j) {
  const Camera& c = s.camera;
  const V3 look = Normalize(FromGlm(c.lookat));
  const V3 right = Normalize(Cross(look, FromGlm(c.up)));
  const V3 down = Cross(look, right);
  Real ww, wh;
  const Real aspect = Real(width) / Real(height);
  if (c.window_width && c.window_height) {
    ww = *c.window_width, wh = *c.window_height;
  } else if (c.window_width) {
    ww = *c.window_width, wh = ww / aspect;
  } else if (c.window_height) {
    wh = *c.window_height, ww = wh * aspect;
  } else if (width >= height) {
    wh = 1, ww = aspect;
  } else {
    ww = 1, wh = 1 / aspect;
  }
  const V3 centre = FromGlm(c.eye) + Real(c.window_distance) * look;
  const Real u = (Real(i) + Real(0.5)) / Real(width) - Real(0.5);
  const Real v = (Real(j) + Real(0.5)) / Real(height) - Real(0.5);
  return centre + (u * ww) * right + (v * wh) * down;
}

inline Sample Trace(const Scene& s, int width, int height, int i, int j) {
  Sample out;
  const V3 e = FromGlm(s.camera.eye);
  const V3 d = WindowPoint(s, width, height, i, j) - e;
  const Ellipsoids& el = s.ellipsoids;
  Real second = std::numeric_limits<Real>::infinity();
  for (std::size_t k = 0; k < el.size(); ++k) {
    const V3 cen = FromGlm(el.Centre(k)), axes = FromGlm(el.Axes(k));
    const V3 da = d / axes, oa = (e - cen) / axes;
    const Real a = Dot(da, da), b = 2 * Dot(da, oa);
    const V3 cross = Cross(da, oa);
    const Real disc = 4 * (a - Dot(cross, cross));  // = b^2 - 4ac, c = |o'|^2 - 1
    out.tangency = std::fmin(out.tangency, std::fabs(disc) / (4 * a));
    if (disc < 0) continue;
    const Real r0 = (-b - std::sqrt(disc)) / (2 * a), r1 = (-b + std::sqrt(disc)) / (2 * a);
    out.window = std::fmin(out.window, std::fmin(std::fabs(r0 - 1), std::fabs(r1 - 1)));
    const Real t = r0 >= 1 ? r0 : (r1 >= 1 ? r1 : std::numeric_limits<Real>::infinity());
    if (!std::isfinite(t)) continue;
    if (t < out.t) {
      second = out.t;
      out.t = t, out.id = int(k);
    } else if (t < second) {
      second = t;
    }
  }
  if (out.id < 0) return out;
  out.tie = std::fabs(second - out.t) / out.t;

  // Blinn-Phong per docs/contract.md "Colour".
  const std::size_t k = std::size_t(out.id);
  const Material& m = el.material[k];
  const V3 hit = e + out.t * d;
  const V3 axes = FromGlm(el.Axes(k));
  V3 n = Normalize((hit - FromGlm(el.Centre(k))) / (axes * axes));
  const V3 v = Normalize(e - hit);
  if (Dot(n, v) < 0) n = Real(-1) * n;
  V3 col{0, 0, 0};
  for (const PointLight& light : s.lights) {
    const V3 l = Normalize(FromGlm(light.position) - hit);
    const V3 lv = l + v;
    Real spec = 0;
    if (Dot(lv, lv) > 0) spec = std::pow(std::fmax(Real(0), Dot(n, Normalize(lv))), Real(m.n));
    const Real ndl = std::fmax(Real(0), Dot(n, l));
    col = col + FromGlm(m.ambient) * FromGlm(light.ambient) +
          ndl * (FromGlm(m.diffuse) * FromGlm(light.diffuse)) +
          spec * (FromGlm(m.specular) * FromGlm(light.specular));
  }
  auto clamp = [](Real x) { return x < 0 ? Real(0) : (x > 1 ? Real(1) : x); };
  out.colour = {clamp(col.x), clamp(col.y), clamp(col.z)};
  return out;
}

inline std::uint8_t Level(Real c) { return std::uint8_t(std::floor(255 * c + Real(0.5))); }

}  // namespace ell::oracle
