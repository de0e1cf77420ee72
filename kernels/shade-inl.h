// Per-target helpers: Blinn-Phong across a packet (SPEC.md "Colour") and the pixel stores,
// the SIMD twins of scalar::ShadeLit and scalar::StorePixel. Included by trace_tile.cpp
// after hwy/highway.h, once per target; the include guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_SHADE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_SHADE_INL_H_
#undef ELL_KERNELS_SHADE_INL_H_
#else
#define ELL_KERNELS_SHADE_INL_H_
#endif

#include <cstdint>
#include <cstring>

#include "hwy/contrib/math/math-inl.h"
#include "hwy/highway.h"
#include "kernels/frame_constants.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

template <class D, class V = hn::Vec<D>>
HWY_INLINE V Clamp01(D d, V c) {
  // Max/Min order makes NaN (never produced by valid scenes) come out as a number in [0,1].
  return hn::Min(hn::Max(c, hn::Zero(d)), hn::Set(d, 1.0f));
}

// x^n per lane for x in [0, 1], n >= 0, with x^0 = 1 (0^0 included, as SPEC asks).
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PowUnit(D d, V x, V n) {
  const V one = hn::Set(d, 1.0f);
  const V positive = hn::Exp(d, hn::Mul(n, hn::Log(d, hn::Max(x, hn::Set(d, 1e-30f)))));
  return hn::IfThenElse(hn::Eq(n, hn::Zero(d)), one,
                        hn::IfThenElseZero(hn::Gt(x, hn::Zero(d)), positive));
}

// x^n per lane for a scalar integer n >= 0, by repeated squaring: a few multiplies instead
// of exp and log (DESIGN.md's measured notes). PERF: BM_Frame/*/canonical/16384
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PowInteger(D d, V x, std::uint32_t n) {
  V result = hn::Set(d, 1.0f);
  for (V base = x; n != 0; n >>= 1) {
    if (n & 1) result = hn::Mul(result, base);
    if (n > 1) base = hn::Mul(base, base);
  }
  return result;
}

// 1 / sqrt(x) per lane: the approximate reciprocal square root refined by one Newton step,
// r' = r (1.5 - 0.5 x r^2), which leaves a relative error near 1e-7 (float's own), inside
// tests/tolerances.h's 1 LSB. x > 0. PERF: BM_Frame/*/canonical/16384
template <class D, class V = hn::Vec<D>>
HWY_INLINE V RsqrtRefined(D d, V x) {
  const V r = hn::ApproximateReciprocalSqrt(x);
  const V half_x_r2 = hn::Mul(hn::Mul(hn::Set(d, 0.5f), x), hn::Mul(r, r));
  return hn::Mul(r, hn::Sub(hn::Set(d, 1.5f), half_x_r2));
}

// 1 / |v| per lane.
template <class D, class V = hn::Vec<D>>
HWY_INLINE V InvLength(D d, V x, V y, V z) {
  return RsqrtRefined(d, hn::MulAdd(x, x, hn::MulAdd(y, y, hn::Mul(z, z))));
}

template <class D, class V = hn::Vec<D>>
HWY_INLINE V Dot(V ax, V ay, V az, V bx, V by, V bz) {
  return hn::MulAdd(ax, bx, hn::MulAdd(ay, by, hn::Mul(az, bz)));
}

// Lit colour of the lanes in `hit` (other lanes: garbage, masked by the caller). `index16`
// is 16 * winning index, clamped to a valid ellipsoid for missing lanes. `uniform` >= 0:
// every hit lane has that winner, so its record is broadcast instead of gathered and an
// integer exponent is raised by repeated squaring.
template <class D, class V = hn::Vec<D>, class VI = hn::Vec<hn::RebindToSigned<D>>>
HWY_INLINE void ShadeLit(D d, const FrameConstants& f, V dir_x, V dir_y, V dir_z, V t,
                         VI index16, int uniform, V& red, V& green, V& blue) {
  const float* base = &f.shade_f[0].ox;
  const float* record = uniform >= 0 ? base + 16 * std::size_t(uniform) : nullptr;
  auto field = [&](int k) {
    return record ? hn::Set(d, record[k]) : hn::GatherIndex(d, base + k, index16);
  };
  const float n_uniform = record ? record[kShadeN] : -1.0f;
  const bool integer_n = n_uniform >= 0 && n_uniform <= 65535.0f &&
                         n_uniform == float(std::uint32_t(n_uniform));
  // Hit point and normal: (S - C) / A^2 = (o' + t d') / A, with d' = D / A.
  const V eye_x = hn::Set(d, float(f.eye.x)), eye_y = hn::Set(d, float(f.eye.y)),
          eye_z = hn::Set(d, float(f.eye.z));
  const V sx = hn::MulAdd(t, dir_x, eye_x), sy = hn::MulAdd(t, dir_y, eye_y),
          sz = hn::MulAdd(t, dir_z, eye_z);
  const V ix = field(kShadeIx), iy = field(kShadeIx + 1), iz = field(kShadeIx + 2);
  V nx = hn::Mul(hn::MulAdd(t, hn::Mul(dir_x, ix), field(kShadeOx)), ix);
  V ny = hn::Mul(hn::MulAdd(t, hn::Mul(dir_y, iy), field(kShadeOx + 1)), iy);
  V nz = hn::Mul(hn::MulAdd(t, hn::Mul(dir_z, iz), field(kShadeOx + 2)), iz);
  const V inv_n = InvLength(d, nx, ny, nz);
  // V = normalize(E - S) = normalize(-D).
  const V inv_d = hn::Neg(InvLength(d, dir_x, dir_y, dir_z));
  const V vx = hn::Mul(dir_x, inv_d), vy = hn::Mul(dir_y, inv_d), vz = hn::Mul(dir_z, inv_d);
  // Normalise N and flip it toward the viewer (the inside surface of a cut ellipsoid).
  const V n_dot_v_sign = Dot<D>(nx, ny, nz, vx, vy, vz);
  const V scale = hn::IfThenElse(hn::Lt(n_dot_v_sign, hn::Zero(d)), hn::Neg(inv_n), inv_n);
  nx = hn::Mul(nx, scale), ny = hn::Mul(ny, scale), nz = hn::Mul(nz, scale);

  // Ambient: Ka * sum of La, precomputed per ellipsoid by the plan.
  red = field(kShadeAmbient), green = field(kShadeAmbient + 1), blue = field(kShadeAmbient + 2);
  const V kd_r = field(kShadeDiffuse), kd_g = field(kShadeDiffuse + 1),
          kd_b = field(kShadeDiffuse + 2);
  const V ks_r = field(kShadeSpecular), ks_g = field(kShadeSpecular + 1),
          ks_b = field(kShadeSpecular + 2);
  const V exponent = field(kShadeN);
  for (const LightF& light : f.lights_f) {
    V lx = hn::Sub(hn::Set(d, light.position[0]), sx);
    V ly = hn::Sub(hn::Set(d, light.position[1]), sy);
    V lz = hn::Sub(hn::Set(d, light.position[2]), sz);
    const V inv_l = InvLength(d, lx, ly, lz);
    lx = hn::Mul(lx, inv_l), ly = hn::Mul(ly, inv_l), lz = hn::Mul(lz, inv_l);
    const V n_dot_l = hn::ZeroIfNegative(Dot<D>(nx, ny, nz, lx, ly, lz));
    // H = normalize(L + V); SPEC: L + V = 0 gives no specular term.
    const V hx = hn::Add(lx, vx), hy = hn::Add(ly, vy), hz = hn::Add(lz, vz);
    const V h_len2 = Dot<D>(hx, hy, hz, hx, hy, hz);
    const auto h_nonzero = hn::Gt(h_len2, hn::Zero(d));
    const V inv_h = RsqrtRefined(d, hn::IfThenElse(h_nonzero, h_len2, hn::Set(d, 1.0f)));
    const V n_dot_h = hn::ZeroIfNegative(hn::Mul(Dot<D>(nx, ny, nz, hx, hy, hz), inv_h));
    const V specular = hn::IfThenElseZero(
        h_nonzero, integer_n ? PowInteger(d, n_dot_h, std::uint32_t(n_uniform))
                             : PowUnit(d, n_dot_h, exponent));
    const V ld_r = hn::Set(d, light.diffuse[0]), ld_g = hn::Set(d, light.diffuse[1]),
            ld_b = hn::Set(d, light.diffuse[2]);
    const V ls_r = hn::Set(d, light.specular[0]), ls_g = hn::Set(d, light.specular[1]),
            ls_b = hn::Set(d, light.specular[2]);
    red = hn::MulAdd(hn::Mul(kd_r, ld_r), n_dot_l, hn::MulAdd(hn::Mul(ks_r, ls_r), specular, red));
    green = hn::MulAdd(hn::Mul(kd_g, ld_g), n_dot_l,
                       hn::MulAdd(hn::Mul(ks_g, ls_g), specular, green));
    blue = hn::MulAdd(hn::Mul(kd_b, ld_b), n_dot_l,
                      hn::MulAdd(hn::Mul(ks_b, ls_b), specular, blue));
  }
  red = Clamp01(d, red), green = Clamp01(d, green), blue = Clamp01(d, blue);
}

// floor(255 c + 0.5) per lane (SPEC.md "Colour"), c already in [0, 1].
template <class D, class V = hn::Vec<D>>
HWY_INLINE hn::Vec<hn::RebindToSigned<D>> Quantize(D d, V c) {
  const hn::RebindToSigned<D> di;
  return hn::ConvertTo(di, hn::Floor(hn::MulAdd(c, hn::Set(d, 255.0f), hn::Set(d, 0.5f))));
}

// Writes `count` pixels (count <= Lanes) from channel vectors, interleaved. A packet that
// ends past the tile's edge goes through a stack buffer so it never touches a neighbour.
template <class D, class T, class V>
HWY_INLINE void StorePixels(D d, int channels, std::size_t count, V c0, V c1, V c2, V c3,
                            T* HWY_RESTRICT out) {
  const std::size_t n = hn::Lanes(d);
  HWY_ALIGN T staging[hn::MaxLanes(d) * 4];
  T* dst = count == n ? out : staging;
  if (channels == 4)
    hn::StoreInterleaved4(c0, c1, c2, c3, d, dst);
  else
    hn::StoreInterleaved3(c0, c1, c2, d, dst);
  if (dst == staging) std::memcpy(out, staging, count * channels * sizeof(T));
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_SHADE_INL_H_
