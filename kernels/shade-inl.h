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
// tests/tolerances.h's 1 LSB. kRefine = false keeps the bare approximation (relative error
// up to 2^-14 on AVX-512, 1.5 * 2^-12 on SSE/AVX2): a variant for the error-vs-time
// report. x > 0. PERF: BM_Frame/*/canonical/16384
template <bool kRefine, class D, class V = hn::Vec<D>>
HWY_INLINE V Rsqrt(D d, V x) {
  const V r = hn::ApproximateReciprocalSqrt(x);
  if constexpr (!kRefine) return r;
  const V half_x_r2 = hn::Mul(hn::Mul(hn::Set(d, 0.5f), x), hn::Mul(r, r));
  return hn::Mul(r, hn::Sub(hn::Set(d, 1.5f), half_x_r2));
}

template <class D, class V = hn::Vec<D>>
HWY_INLINE V Dot(V ax, V ay, V az, V bx, V by, V bz) {
  return hn::MulAdd(ax, bx, hn::MulAdd(ay, by, hn::Mul(az, bz)));
}

// 1 / |v| per lane.
template <bool kRefine, class D, class V = hn::Vec<D>>
HWY_INLINE V InvLength(D d, V x, V y, V z) {
  return Rsqrt<kRefine>(d, Dot<D>(x, y, z, x, y, z));
}

// Where a packet's lanes are: pixel column of each lane (exact small integers in float)
// and the row, for kPixel's offsets from an ellipsoid's expansion point.
template <class D, class V = hn::Vec<D>>
struct PacketPixels {
  V x;
  float y;
};

// Lit colour of the lanes in `hit` (other lanes: garbage, masked by the caller). `index16`
// is 16 * winning index; missing lanes hold a hit lane's winner (FinishPacket). `uniform`
// >= 0: every hit lane has that winner, so its records are broadcast instead of gathered
// and an integer exponent is raised by repeated squaring.
//
// The normal is the gradient (S - C) / A^2 = p' / A with p' = o' + t d' the hit in the
// ellipsoid's unit space. kLagrange and kTextbook form p' so, which cancels when |o'_k| is
// large (a flat or far ellipsoid: o'_k and t d'_k nearly opposite). kPixel splits p' into
// the ray's offset from the centre and its depth: with L = d' x o' and a = |d'|^2,
// p' a = L x d' + s d', s = -+sqrt(disc) (entering or leaving: the near root unless the
// window cuts the ellipsoid, then the sign of t a + b), and
// takes L from the pixel polynomial (ShadeGeomF), so no term is larger than the result;
// a packet whose winners all have a small kappa (ShadeGeomF) keeps the cheaper o' + t d'.
template <Formula kFormula, bool kRefine, class D, class V = hn::Vec<D>,
          class VI = hn::Vec<hn::RebindToSigned<D>>>
HWY_INLINE void ShadeLit(D d, const FrameConstants& f, const PacketPixels<D>& pixels, V dir_x,
                         V dir_y, V dir_z, V t, VI index16, int uniform, V& red, V& green,
                         V& blue) {
  const float* base = &f.shade_f[0].ox;
  const float* record = uniform >= 0 ? base + 16 * std::size_t(uniform) : nullptr;
  auto field = [&](int k) {
    return record ? hn::Set(d, record[k]) : hn::GatherIndex(d, base + k, index16);
  };
  const float n_uniform = record ? record[kShadeN] : -1.0f;
  const bool integer_n = n_uniform >= 0 && n_uniform <= 65535.0f &&
                         n_uniform == float(std::uint32_t(n_uniform));
  V nx, ny, nz;
  const float* gbase = &f.shade_geom_f[0].ix;
  const float* grecord = uniform >= 0 ? gbase + 16 * std::size_t(uniform) : nullptr;
  auto geom = [&](int k) {
    return grecord ? hn::Set(d, grecord[k]) : hn::GatherIndex(d, gbase + k, index16);
  };
  // Every lane's winner well conditioned (one scalar test when there is one winner)?
  const bool cheap_normal =
      kFormula != Formula::kPixel ||
      (grecord ? grecord[kGeomKappa] < kCheapNormalKappa
               : hn::AllTrue(d, hn::Lt(geom(kGeomKappa), hn::Set(d, kCheapNormalKappa))));
  if (!cheap_normal) {
    const V ix = geom(kGeomIx), iy = geom(kGeomIx + 1), iz = geom(kGeomIx + 2);
    const V px = hn::Mul(dir_x, ix), py = hn::Mul(dir_y, iy), pz = hn::Mul(dir_z, iz);  // d'
    const V u = hn::Sub(pixels.x, geom(kGeomXe));
    const V v = hn::Sub(hn::Set(d, pixels.y), geom(kGeomYe));
    auto offset = [&](int k) {
      return hn::MulAdd(u, geom(kGeomL1 + k), hn::MulAdd(v, geom(kGeomL2 + k), geom(kGeomLe + k)));
    };
    const V lx = offset(0), ly = offset(1), lz = offset(2);  // L = d' x o'
    const V a = Dot<D>(px, py, pz, px, py, pz);
    const V disc = hn::ZeroIfNegative(hn::Sub(a, Dot<D>(lx, ly, lz, lx, ly, lz)));
    const V b = Dot<D>(px, py, pz, field(kShadeOx), field(kShadeOx + 1), field(kShadeOx + 2));
    // t a + b = -+sqrt(disc) says which root t is, but t's rounding swamps it when the roots
    // are close (a small, far ellipsoid): only an ellipsoid the window may cut asks.
    const V root = hn::Sqrt(disc);
    const V s = hn::IfThenElse(hn::Gt(geom(kGeomFarRoot), hn::Zero(d)),
                               hn::CopySign(root, hn::MulAdd(t, a, b)), hn::Neg(root));
    nx = hn::Mul(hn::MulAdd(s, px, hn::MulSub(ly, pz, hn::Mul(lz, py))), ix);
    ny = hn::Mul(hn::MulAdd(s, py, hn::MulSub(lz, px, hn::Mul(lx, pz))), iy);
    nz = hn::Mul(hn::MulAdd(s, pz, hn::MulSub(lx, py, hn::Mul(ly, px))), iz);
  } else {
    const V ix = field(kShadeIx), iy = field(kShadeIx + 1), iz = field(kShadeIx + 2);
    nx = hn::Mul(hn::MulAdd(t, hn::Mul(dir_x, ix), field(kShadeOx)), ix);
    ny = hn::Mul(hn::MulAdd(t, hn::Mul(dir_y, iy), field(kShadeOx + 1)), iy);
    nz = hn::Mul(hn::MulAdd(t, hn::Mul(dir_z, iz), field(kShadeOx + 2)), iz);
  }
  const V inv_n = InvLength<kRefine>(d, nx, ny, nz);
  // V = normalize(E - S) = normalize(-D).
  const V inv_d = hn::Neg(InvLength<kRefine>(d, dir_x, dir_y, dir_z));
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
  // [doc:simd-light]
  for (const LightF& light : f.lights_f) {
    // Light position relative to the eye minus S - E = t D.
    V lx = hn::NegMulAdd(t, dir_x, hn::Set(d, light.position[0]));
    V ly = hn::NegMulAdd(t, dir_y, hn::Set(d, light.position[1]));
    V lz = hn::NegMulAdd(t, dir_z, hn::Set(d, light.position[2]));
    const V inv_l = InvLength<kRefine>(d, lx, ly, lz);
    lx = hn::Mul(lx, inv_l), ly = hn::Mul(ly, inv_l), lz = hn::Mul(lz, inv_l);
    const V n_dot_l = hn::ZeroIfNegative(Dot<D>(nx, ny, nz, lx, ly, lz));
    // H = normalize(L + V); SPEC: L + V = 0 gives no specular term.
    const V hx = hn::Add(lx, vx), hy = hn::Add(ly, vy), hz = hn::Add(lz, vz);
    const V h_len2 = Dot<D>(hx, hy, hz, hx, hy, hz);
    const auto h_nonzero = hn::Gt(h_len2, hn::Zero(d));
    const V inv_h = Rsqrt<kRefine>(d, hn::IfThenElse(h_nonzero, h_len2, hn::Set(d, 1.0f)));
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
  // [/doc:simd-light]
}

// floor(255 c + 0.5) per lane (SPEC.md "Colour"), c already in [0, 1]: 255 c + 0.5 is then
// positive, where ConvertTo's truncation toward zero is the floor.
template <class D, class V = hn::Vec<D>>
HWY_INLINE hn::Vec<hn::RebindToSigned<D>> Quantize(D d, V c) {
  const hn::RebindToSigned<D> di;
  return hn::ConvertTo(di, hn::MulAdd(c, hn::Set(d, 255.0f), hn::Set(d, 0.5f)));
}

// Writes `count` pixels (count <= Lanes) from channel vectors, interleaved. A packet that
// ends past the tile's edge goes through a stack buffer so it never touches a neighbour.
// Ordinary stores, even into a non-temporal frame: a packet writes part of a cache line,
// and streaming partial lines costs more than reading them. PERF: BM_Formula/*/16384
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
