// Per-target helpers: Blinn-Phong across a packet (docs/contract.md "Colour") and the pixel stores,
// the SIMD twins of scalar::ShadeLit and scalar::StorePixel. Included by trace_tile.cpp
// after hwy/highway.h, once per target; the include guard flips with HWY_TARGET_TOGGLE.
#if defined(ELL_KERNELS_SHADE_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef ELL_KERNELS_SHADE_INL_H_
#undef ELL_KERNELS_SHADE_INL_H_
#else
#define ELL_KERNELS_SHADE_INL_H_
#endif

#include <bit>
#include <cstdint>
#include <cstring>

#include "hwy/contrib/math/math-inl.h"
#include "hwy/highway.h"
#include "kernels/packets-inl.h"
#include "kernels/trace_tile.h"

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// A colour clamped to [0, 1] (docs/contract.md "Colour"). It is never negative: every term is a
// product of the scene's non-negative inputs (materials in [0, 1], lights >= 0) and of
// max(0, .) or a power of one, so only the upper bound is applied. (A NaN, never produced
// by valid scenes, comes out as 1 on x86: Min returns its second operand.)
template <class D, class V = hn::Vec<D>>
HWY_INLINE V Clamp01(D d, V c) {
  return hn::Min(c, hn::Set(d, 1.0f));
}

// x^n per lane for x in [0, 1], n >= 0, with x^0 = 1 (0^0 included, as the contract asks).
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PowUnit(D d, V x, V n) {
  const V one = hn::Set(d, 1.0f);
  const V positive = hn::Exp(d, hn::Mul(n, hn::Log(d, hn::Max(x, hn::Set(d, 1e-30f)))));
  return hn::IfThenElse(hn::Eq(n, hn::Zero(d)), one,
                        hn::IfThenElseZero(hn::Gt(x, hn::Zero(d)), positive));
}

// x^n per lane of K packets for a scalar integer n >= 0, by repeated squaring: a few
// multiplies instead of exp and log. Each squaring step for
// every packet before the next, as in ShadeFromNormals: one packet's powers are a chain of
// dependent multiplies. PERF: BM_CanonicalTiles/avx3/lit
template <std::size_t K, class D>
HWY_INLINE void PowInteger(D d, const PacketArray<D, K>& x, std::uint32_t n,
                           PacketArray<D, K>& result) {
  PacketArray<D, K> base;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) result.Set(p, hn::Set(d, 1.0f)), base.Set(p, x.Get(p));
  for (; n != 0; n >>= 1) {
    HWY_UNROLL(8)
    for (std::size_t p = 0; p < K; ++p) {
      if (n & 1) result.Set(p, hn::Mul(result.Get(p), base.Get(p)));
      if (n > 1) base.Set(p, hn::Mul(base.Get(p), base.Get(p)));
    }
  }
}

// `p`, after which the compiler must assume that what it points to may have changed: reads
// through the result are made again, where they are used, instead of being kept in
// registers from a read before. A loop that calls this each iteration keeps no per-tile
// broadcast in a register across iterations. That matters on AVX-512 with eight packets in
// step: the broadcasts took about 20 of the 32 vector registers, so the packets' own
// vectors were spilled, and on this project's machine (AMD Zen 5) a 64-byte store costs
// about as much as two FMAs (a loop of 32 FMAs and 16 stores takes as long as the two
// apart; BM_StoreOverlap/cached). A broadcast read from memory is a load, which does not
// compete with the FMAs. PERF: BM_CanonicalTiles/avx3/lit
template <class T>
HWY_INLINE const T* Reread(const T* p) {
#if defined(__GNUC__)  // (and Clang)
  asm volatile("" : "+r"(p));
#endif
  return p;
}

// The largest relative error of hn::ApproximateReciprocalSqrt on this target, for any
// normal x > 0: the x86 manuals' bounds (VRSQRT14PS 2^-14, RSQRTPS 1.5 * 2^-12) and, for
// Highway's scalar target, its bit-trick guess with one Newton step (1.7524e-3, rounded up).
// 0: not known here, so shading never uses it unrefined (UseApproxRsqrt).
// TraceTileTest.TestApproxRsqrtErrorBound checks it over every float in [1, 4) (the
// error repeats with each factor of 4).
HWY_INLINE double ApproxRsqrtError() {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  return 0x1p-14;
#elif HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3
  return 1.5 * 0x1p-12;
#elif HWY_TARGET == HWY_SCALAR
  return 1.76e-3;
#else
  return 0.0;
#endif
}

// 1 / sqrt(x) per lane: the approximate reciprocal square root refined by one Newton step,
// r' = r (1.5 - 0.5 x r^2), which leaves a relative error near 1e-7 (float's own), inside
// src/verify/tolerances.h's 1 LSB. kRefine = false keeps the bare approximation (relative error
// up to ApproxRsqrtError()): shading takes it where the scene tolerates it (RsqrtMode).
// x > 0. NewtonRsqrt is the step alone, from r ~ 1 / sqrt(x).
// PERF: BM_Frame/*/canonical/16384
template <class D, class V = hn::Vec<D>>
HWY_INLINE V NewtonRsqrt(D d, V x, V r) {
  return hn::Mul(r, hn::NegMulAdd(hn::Mul(hn::Set(d, 0.5f), x), hn::Mul(r, r), hn::Set(d, 1.5f)));
}
template <bool kRefine, class D, class V = hn::Vec<D>>
HWY_INLINE V Rsqrt(D d, V x) {
  const V r = hn::ApproximateReciprocalSqrt(x);
  if constexpr (!kRefine) return r;
  return NewtonRsqrt(d, x, r);
}
// out[p] = Rsqrt(x(p)) for K packets, with the Newton step chosen at run time (`refine`,
// the same for a whole frame): one branch around the loop, so the unrefined loop holds no
// step to select away.
template <std::size_t K, class D, class X>
HWY_INLINE void RsqrtEach(D d, bool refine, const X& x, PacketArray<D, K>& out) {
  if (refine) {
    HWY_UNROLL(8)
    for (std::size_t p = 0; p < K; ++p) out.Set(p, Rsqrt<true>(d, x(p)));
  } else {
    HWY_UNROLL(8)
    for (std::size_t p = 0; p < K; ++p) out.Set(p, Rsqrt<false>(d, x(p)));
  }
}

// max(0, x) per lane (the contract's max(0, N.L) and max(0, N.H)) in one operation: Highway's
// ZeroIfNegative is a compare into a mask and a masked move on x86, two operations of which
// the compare issues on this project's machine (AMD Zen 5) about once a cycle, where a max
// issues twice (a loop of six of each: 7.9 against 2.9 cycles). -0 stays -0 (ZeroIfNegative
// made it +0), which no sum, product or power below tells apart. PERF:
// BM_CanonicalTiles/avx3/lit
template <class D, class V = hn::Vec<D>>
HWY_INLINE V PositivePart(D d, V x) {
  return hn::Max(hn::Zero(d), x);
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

// The ray directions D of K packets, each component per lane: any camera.
template <class D, std::size_t K, class V = hn::Vec<D>>
struct LaneDirs {
  PacketArray<D, K> x, y, z;
  void Set(std::size_t p, V dx, V dy, V dz) { x.Set(p, dx), y.Set(p, dy), z.Set(p, dz); }
  V X(std::size_t p) const { return x.Get(p); }
  V Y(D, std::size_t p) const { return y.Get(p); }
  V Z(D, std::size_t p) const { return z.Get(p); }
  V Len2(D, std::size_t p) const {
    const V dx = x.Get(p), dy = y.Get(p), dz = z.Get(p);
    return Dot<D>(dx, dy, dz, dx, dy, dz);
  }
  // D's y (k = 1) or z (k = 2) times the winner's 1 / A_k^2, `s` (AxisDirs: formed for
  // the row group, SetScales).
  V Scaled(D, std::size_t p, int k, V s) const {
    return hn::Mul(k == 1 ? y.Get(p) : z.Get(p), s);
  }
  // The linear form c.D (AxisDirs: `row` is its y and z part, RowLin).
  V Lin(D d, std::size_t p, const float* c, float /*row*/) const {
    return hn::MulAdd(x.Get(p), hn::Set(d, c[0]),
                      hn::MulAdd(y.Get(p), hn::Set(d, c[1]), hn::Mul(z.Get(p), hn::Set(d, c[2]))));
  }
};

// The same for K packets of one column range in K rows under a camera whose pixel grid
// follows the axes (the default camera's: dir_dx = (dx, 0, 0), dir_dy = (0, dy, 0)): D's x depends
// on the column alone and its y and z on the row alone, so the packets share one x vector
// and each has one y and one z. What is made of y and z alone is scalar (|D|^2 = Dx^2 +
// (Dy^2 + Dz^2), the normal's Dy / Ay^2 and Dz / Az^2), and no vector is held for them:
// 8 vector operations a packet fewer than LaneDirs and 3 K - 1 vectors fewer live, the same
// bits (each scalar is the lanes' common value, formed by the target's own operations).
template <class D, std::size_t K, class V = hn::Vec<D>>
struct AxisDirs {
  PacketArray<D, 1> x;  // the one x vector (Set by the caller at each column)
  float y[K], z[K];
  float yz2[K];  // y^2 + z^2 as Dot forms it (MulAdd: fused or not, as the target's)
  float ys[K], zs[K];  // y and z times the sole winner's 1 / A_y^2 and 1 / A_z^2 (SetScales)
  V X(std::size_t) const { return x.Get(0); }
  V Y(D d, std::size_t p) const { return hn::Set(d, y[p]); }
  V Z(D d, std::size_t p) const { return hn::Set(d, z[p]); }
  V Len2(D d, std::size_t p) const {
    const V dx = x.Get(0);
    return hn::MulAdd(dx, dx, hn::Set(d, yz2[p]));
  }
  V Scaled(D d, std::size_t p, int k, V /*s*/) const {
    return hn::Set(d, k == 1 ? ys[p] : zs[p]);
  }
  void SetRow(std::size_t p, float row_y, float row_z) {
    const hn::CappedTag<float, 1> d1;
    const auto vy = hn::Set(d1, row_y), vz = hn::Set(d1, row_z);
    y[p] = row_y, z[p] = row_z;
    yz2[p] = hn::GetLane(hn::MulAdd(vy, vy, hn::Mul(vz, vz)));
  }
  // Scaled's products for the sole winner whose 1 / A^2 is `i2`, once for the row group
  // (the same bits: one float multiply each). Formed in each packet, they were two scalar
  // multiplies and two broadcasts on the FP pipes: the winner's factors are reread
  // (Reread), so nothing hoisted them. PERF: BM_CanonicalTiles/avx3/lit
  void SetScales(const float* i2) {
    for (std::size_t p = 0; p < K; ++p) ys[p] = y[p] * i2[1], zs[p] = z[p] * i2[2];
  }
  // c.D from the row's part c_y D_y + c_z D_z (RowLin), as LaneDirs::Lin forms it.
  V Lin(D d, std::size_t, const float* c, float row) const {
    return hn::MulAdd(x.Get(0), hn::Set(d, c[0]), hn::Set(d, row));
  }
  float RowLin(std::size_t p, const float* c) const {
    const hn::CappedTag<float, 1> d1;
    return hn::GetLane(hn::MulAdd(hn::Set(d1, y[p]), hn::Set(d1, c[1]),
                                  hn::Mul(hn::Set(d1, z[p]), hn::Set(d1, c[2]))));
  }
};

// A winner's material for shading: its records broadcast (one winner for every hit lane of
// the packets) or each lane's gathered (one packet). ShadeFromNormals reads it through
// Ambient() and the rest, as it does RecordMaterial.
template <class D, class V = hn::Vec<D>>
struct ShadeMaterial {
  // Ka * sum of La (3), Kd (3), Ks (3) and the exponent, in ShadeF's order.
  PacketArray<D, 10> fields;
  float n_uniform;  // the broadcast exponent, -1 when gathered
  float NUniform() const { return n_uniform; }
  V Ambient(D, int c) const { return fields.Get(std::size_t(c)); }
  V Diffuse(D, int c) const { return fields.Get(3 + std::size_t(c)); }
  V Specular(D, int c) const { return fields.Get(6 + std::size_t(c)); }
  V Exponent(D) const { return fields.Get(9); }
};

// One winner's material read from its ShadeF record where it is used (a broadcast from
// memory; see Reread).
template <class D, class V = hn::Vec<D>>
struct RecordMaterial {
  const float* record;
  float NUniform() const { return record[kShadeN]; }
  V Ambient(D d, int c) const { return hn::Set(d, record[kShadeAmbient + c]); }
  V Diffuse(D d, int c) const { return hn::Set(d, record[kShadeDiffuse + c]); }
  V Specular(D d, int c) const { return hn::Set(d, record[kShadeSpecular + c]); }
  V Exponent(D d) const { return hn::Set(d, record[kShadeN]); }
};

// Field k of the shading records (ShadeF): `record`'s broadcast, or with no record each
// lane's own, gathered by `index16` (16 * winning index).
template <class D, class VI = hn::Vec<hn::RebindToSigned<D>>>
HWY_INLINE hn::Vec<D> ShadeField(D d, const FrameConstants& f, const float* record, VI index16,
                                 int k) {
  return record ? hn::Set(d, record[k]) : hn::GatherIndex(d, &f.shade_f[0].ox + k, index16);
}

template <class D, class V = hn::Vec<D>, class VI = hn::Vec<hn::RebindToSigned<D>>>
HWY_INLINE ShadeMaterial<D> LoadMaterial(D d, const FrameConstants& f, const float* record,
                                         VI index16) {
  auto field = [&](int k) { return ShadeField(d, f, record, index16, k); };
  ShadeMaterial<D> m;
  for (int c = 0; c < 3; ++c) {
    m.fields.Set(std::size_t(c), field(kShadeAmbient + c));
    m.fields.Set(3 + std::size_t(c), field(kShadeDiffuse + c));
    m.fields.Set(6 + std::size_t(c), field(kShadeSpecular + c));
  }
  m.fields.Set(9, field(kShadeN));
  m.n_uniform = record ? record[kShadeN] : -1.0f;
  return m;
}

// The gradient (o' + t d') / A = t D / A^2 + o' / A (the unit-space hit scaled by 1 / A)
// of packet p of `dirs` for a well-conditioned winner, from its `i2` = 1 / A^2 (broadcast
// or gathered; AxisDirs holds its products with D's y and z, SetScales) and `oi` = o' / A:
// 1 mul + 1 FMA a component, into packet p of nx, ny and nz. PERF: BM_CanonicalTiles/avx3/lit
template <class D, class Dirs, std::size_t K, class V = hn::Vec<D>>
HWY_INLINE void CheapNormal(D d, const Dirs& dirs, std::size_t p, V t,
                            const PacketArray<D, 3>& i2, const PacketArray<D, 3>& oi,
                            PacketArray<D, K>& nx, PacketArray<D, K>& ny,
                            PacketArray<D, K>& nz) {
  nx.Set(p, hn::MulAdd(t, hn::Mul(dirs.X(p), i2.Get(0)), oi.Get(0)));
  ny.Set(p, hn::MulAdd(t, dirs.Scaled(d, p, 1, i2.Get(1)), oi.Get(1)));
  nz.Set(p, hn::MulAdd(t, dirs.Scaled(d, p, 2, i2.Get(2)), oi.Get(2)));
}

// CheapNormal's per-ellipsoid factors from a winner's ShadeF fields (`field(k)` its field k:
// broadcast, or gathered per lane).
template <class D, class V = hn::Vec<D>, class Field>
HWY_INLINE void CheapNormalFactors(const Field& field, PacketArray<D, 3>& i2,
                                   PacketArray<D, 3>& oi) {
  for (int k = 0; k < 3; ++k) {
    const V i = field(kShadeIx + k);
    i2.Set(std::size_t(k), hn::Mul(i, i)), oi.Set(std::size_t(k), hn::Mul(field(kShadeOx + k), i));
  }
}

// Where a frame may have L + V = 0 (a light straight behind a hit, seen from the eye), the
// |H|^2 below which shading takes it as 0 (contract: no specular term). Exactly there the
// computed |H|^2 is rounding, not 0: H = L / |L| - D / |D| leaves the two unit vectors'
// length errors, and the one-light dots' 2 + 2 L.V / (|L| |D|) their sum, a few times 1e-6
// at most with 1 / |L| and 1 / |D| refined (as such frames have them: RsqrtToleranceAll is
// 0 there; `--rsqrt approx` forces the approximations and their ~1e-4 on it), whose
// direction would make N.H anything (TestLightStraightBehindAHit: 77 levels of specular at
// that pixel on AVX2 and SSE4). Below it |H| < 0.0055: H's direction from float L and V is
// unreliable there anyway.
inline constexpr float kOppositeHLen2 = 3e-5f;

// The lanes whose H is taken to exist (|H|^2 above kOppositeHLen2): the one rule for both
// of its uses, 1 / |H|'s input (HLen2ForRsqrt) and the specular term (AddTerms).
template <class D, class V = hn::Vec<D>>
HWY_INLINE hn::Mask<D> HasHalfVector(D d, V h_len2) {
  return hn::Gt(h_len2, hn::Set(d, kOppositeHLen2));
}

// |H|^2 as 1 / |H| takes it: under kGuardH (a frame where L + V = 0 may occur), 1 where it
// is at most kOppositeHLen2, a lane AddTerms then leaves without a specular term. Without
// kGuardH the plan has bounded |H|^2 below by 2 (FrameConstants::h_bounded), so neither
// select is made.
template <bool kGuardH, class D, class V = hn::Vec<D>>
HWY_INLINE V HLen2ForRsqrt(D d, V h_len2) {
  if constexpr (!kGuardH) return h_len2;
  return hn::IfThenElse(HasHalfVector(d, h_len2), h_len2, hn::Set(d, 1.0f));
}

// One light's diffuse and specular terms of K packets from their N.L / |N| |L|, N.H / |N| |H|
// and |H|^2 (no specular term where it is 0, L = -V: at most kOppositeHLen2, which only
// kGuardH tests), added to their colours, or with kOntoAmbient to the ambient term.
template <bool kOntoAmbient, bool kGuardH, std::size_t K, class D, class Material,
          class V = hn::Vec<D>>
HWY_INLINE void AddTerms(D d, const LightF& light, const Material& m, bool integer_n,
                         const PacketArray<D, K>& n_dot_l, const PacketArray<D, K>& n_dot_h,
                         const PacketArray<D, K>& h_len2, PacketArray<D, K>& red,
                         PacketArray<D, K>& green, PacketArray<D, K>& blue) {
  PacketArray<D, K> spec;
  if (integer_n) {
    PowInteger(d, n_dot_h, std::uint32_t(m.NUniform()), spec);
  } else {
    HWY_UNROLL(8)
    for (std::size_t p = 0; p < K; ++p) spec.Set(p, PowUnit(d, n_dot_h.Get(p), m.Exponent(d)));
  }
  PacketArray<D, 3> diffuse, specular;
  for (int c = 0; c < 3; ++c)
    diffuse.Set(std::size_t(c), hn::Mul(m.Diffuse(d, c), hn::Set(d, light.diffuse[c]))),
        specular.Set(std::size_t(c), hn::Mul(m.Specular(d, c), hn::Set(d, light.specular[c])));
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    const V r = kOntoAmbient ? m.Ambient(d, 0) : red.Get(p);
    const V g = kOntoAmbient ? m.Ambient(d, 1) : green.Get(p);
    const V b = kOntoAmbient ? m.Ambient(d, 2) : blue.Get(p);
    V s = spec.Get(p);
    if constexpr (kGuardH) s = hn::IfThenElseZero(HasHalfVector(d, h_len2.Get(p)), s);
    const V l = n_dot_l.Get(p);
    red.Set(p, hn::MulAdd(diffuse.Get(0), l, hn::MulAdd(specular.Get(0), s, r)));
    green.Set(p, hn::MulAdd(diffuse.Get(1), l, hn::MulAdd(specular.Get(1), s, g)));
    blue.Set(p, hn::MulAdd(diffuse.Get(2), l, hn::MulAdd(specular.Get(2), s, b)));
  }
}

// One light's diffuse and specular terms of K packets added to their colours, or with
// kOntoAmbient to the ambient term (Ka * sum of La, precomputed per ellipsoid by the plan),
// for ShadeFromNormals. refine_l: 1 / |L| with its Newton step.
template <bool kRefine, bool kOntoAmbient, bool kGuardH, std::size_t K, class D, class Dirs,
          class Material, class V = hn::Vec<D>>
HWY_INLINE void AddLight(D d, const LightF& light, const Material& m, bool integer_n,
                         bool refine_l, const Dirs& dirs, const PacketArray<D, K>& t,
                         const PacketArray<D, K>& nx, const PacketArray<D, K>& ny,
                         const PacketArray<D, K>& nz, const PacketArray<D, K>& inv_n,
                         const PacketArray<D, K>& inv_d, PacketArray<D, K>& red,
                         PacketArray<D, K>& green, PacketArray<D, K>& blue) {
  // [doc:simd-light]
  // Each step over every packet before the next (see ShadeFromNormals).
  PacketArray<D, K> lx, ly, lz, inv, n_dot_l, hx, hy, hz, h_len2;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    // Light position relative to the eye minus S - E = t D.
    lx.Set(p, hn::NegMulAdd(t.Get(p), dirs.X(p), hn::Set(d, light.position[0])));
    ly.Set(p, hn::NegMulAdd(t.Get(p), dirs.Y(d, p), hn::Set(d, light.position[1])));
    lz.Set(p, hn::NegMulAdd(t.Get(p), dirs.Z(d, p), hn::Set(d, light.position[2])));
  }
  const auto l_len2 = [&](std::size_t p) HWY_ATTR {
    const V x = lx.Get(p), y = ly.Get(p), z = lz.Get(p);
    return Dot<D>(x, y, z, x, y, z);
  };
  RsqrtEach(d, refine_l, l_len2, inv);
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    const V x = hn::Mul(lx.Get(p), inv.Get(p)), y = hn::Mul(ly.Get(p), inv.Get(p)),
            z = hn::Mul(lz.Get(p), inv.Get(p));  // L
    n_dot_l.Set(p, PositivePart(d, hn::Mul(Dot<D>(nx.Get(p), ny.Get(p), nz.Get(p), x, y, z),
                                           inv_n.Get(p))));
    // H = normalize(L + V), L + V = L - D / |D|; contract: L + V = 0 gives no specular term.
    const V h_x = hn::NegMulAdd(dirs.X(p), inv_d.Get(p), x);
    const V h_y = hn::NegMulAdd(dirs.Y(d, p), inv_d.Get(p), y);
    const V h_z = hn::NegMulAdd(dirs.Z(d, p), inv_d.Get(p), z);
    hx.Set(p, h_x), hy.Set(p, h_y), hz.Set(p, h_z);
    h_len2.Set(p, Dot<D>(h_x, h_y, h_z, h_x, h_y, h_z));
  }
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p)
    inv.Set(p, Rsqrt<kRefine>(d, HLen2ForRsqrt<kGuardH>(d, h_len2.Get(p))));
  PacketArray<D, K> n_dot_h;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p)
    n_dot_h.Set(p, PositivePart(d, hn::Mul(Dot<D>(nx.Get(p), ny.Get(p), nz.Get(p), hx.Get(p),
                                                  hy.Get(p), hz.Get(p)),
                                           hn::Mul(inv.Get(p), inv_n.Get(p)))));
  AddTerms<kOntoAmbient, kGuardH>(d, light, m, integer_n, n_dot_l, n_dot_h, h_len2, red, green,
                                  blue);
  // [/doc:simd-light]
}

// The one light's dot products for K packets of one winner (OneLightF, FrameConstants::
// one_light_f): its `record` (null: shading forms L and H instead) and, under AxisDirs,
// each row's part of the linear forms D.(P / A^2) and D.(-2 P) (AxisDirs::RowLin). Each
// packet's -N.D (PixelNormalFacing) goes beside them, a PacketArray of its own.
template <std::size_t K>
struct OneLightTerms {
  const OneLightF* record = nullptr;
  float p_inv2_row[K] = {}, neg2p_row[K] = {};
};

// AddLight onto the ambient term for the frame's one light from dot products alone
// (OneLightF): |L|^2, L.D and N.L as polynomials in t whose coefficients are linear forms of
// D, so neither L nor H is formed. H = L / |L| - D / |D| enters through N.H |H| =
// N.L / |L| - N.D / |D|, each 1/sqrt as it is (refined or approximate: AddLight's N.H), and
// |H|^2 = 2 - 2 L.D / (|L| |D|), which takes |L|^2 / |L|^2 and |D|^2 / |D|^2 as 1 where
// the approximate 1/sqrt makes them (1 + e)^2: RsqrtToleranceAll's one_light_dots term
// (4 operations a packet fewer). `facing`: -N.D (PixelNormalFacing), `len2`: |D|^2.
// PERF: BM_CanonicalTiles/avx3/lit
template <bool kRefine, bool kGuardH, std::size_t K, class D, class Dirs, class Material,
          class V = hn::Vec<D>>
HWY_INLINE void AddOneLight(D d, const LightF& light, const OneLightTerms<K>& one,
                            const Material& m, bool integer_n, bool refine_l, const Dirs& dirs,
                            const PacketArray<D, K>& t, const PacketArray<D, K>& facing,
                            const PacketArray<D, K>& len2, const PacketArray<D, K>& inv_n,
                            const PacketArray<D, K>& inv_d, PacketArray<D, K>& red,
                            PacketArray<D, K>& green, PacketArray<D, K>& blue) {
  const OneLightF* q = Reread(one.record);
  // [doc:simd-one-light]
  PacketArray<D, K> l_len2, l_dot_d2, n_dot_l, inv_l;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    // t |D|^2 - 2 P.D, then |L|^2 = |P|^2 + t (t |D|^2 - 2 P.D) and -2 L.D = t |D|^2 + that
    const V tp = t.Get(p);
    const V inner =
        hn::MulAdd(tp, len2.Get(p), dirs.Lin(d, p, light.neg2_position, one.neg2p_row[p]));
    l_len2.Set(p, hn::MulAdd(tp, inner, hn::Set(d, light.position2)));
    l_dot_d2.Set(p, hn::MulAdd(tp, len2.Get(p), inner));
    // N.L = N.P - t N.D = t (D.(P / A^2) - N.D) + (o' / A).P
    const V p_dot = dirs.Lin(d, p, q->p_inv2, one.p_inv2_row[p]);  // D.(P / A^2)
    n_dot_l.Set(p, hn::MulAdd(tp, hn::Add(p_dot, facing.Get(p)), hn::Set(d, q->oi_p)));
  }
  RsqrtEach(d, refine_l, [&](std::size_t p) HWY_ATTR { return l_len2.Get(p); }, inv_l);
  PacketArray<D, K> h_len2, n_dot_h, n_dot_l_unit;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    const V il = inv_l.Get(p), id = inv_d.Get(p);
    h_len2.Set(p, hn::MulAdd(l_dot_d2.Get(p), hn::Mul(il, id), hn::Set(d, 2.0f)));
    n_dot_l_unit.Set(p, hn::Mul(n_dot_l.Get(p), il));  // N.L / |L|
  }
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    const V inv_h = Rsqrt<kRefine>(d, HLen2ForRsqrt<kGuardH>(d, h_len2.Get(p)));
    const V unit = n_dot_l_unit.Get(p), in = inv_n.Get(p);
    n_dot_h.Set(p, PositivePart(d, hn::Mul(hn::MulAdd(facing.Get(p), inv_d.Get(p), unit),
                                           hn::Mul(inv_h, in))));
    n_dot_l.Set(p, PositivePart(d, hn::Mul(unit, in)));
  }
  AddTerms<true, kGuardH>(d, light, m, integer_n, n_dot_l, n_dot_h, h_len2, red, green, blue);
  // [/doc:simd-one-light]
}

// The lighting of a frame, a policy of ShadeFromNormals: kOneLight, the frame has exactly
// one light, its terms added straight onto the ambient; kGuardH false, the plan has bounded
// |H| below (FrameConstants::h_bounded), so the tests for L + V = 0 are left out. The rows
// in step take OneBoundedLight where it holds, the default scene's (PERF:
// BM_CanonicalTiles/avx3/lit); everything else takes AnyLights.
struct AnyLights {
  static constexpr bool kOneLight = false, kGuardH = true;
};
struct OneBoundedLight {
  static constexpr bool kOneLight = true, kGuardH = false;
};

// Blinn-Phong of K packets from their (unnormalised) normals N, one material for all (`m`:
// ShadeMaterial or RecordMaterial). N is left unnormalised: its dot products are scaled by
// 1 / |N| instead, negated where N faces away from the viewer (N.D > 0: N.V < 0 with
// V = -D / |D|; kFacing, every hit a near root seen from outside, skips the test). V enters
// only H = L + V = L - D / |D|, so it is never formed. Then each light adds its diffuse and
// specular terms (AddLight), or with `one.record` the frame's one light from dot products
// (AddOneLight; `facing`: each packet's -N.D, which then also decides the flip, else
// unread). The packets go through every step together (a loop over them per step): each
// is one long chain of dependent operations (normalise, dot, rsqrt and its Newton step,
// power), and a second packet in step gives the core independent work while the first
// waits. Each loop over the packets is unrolled whole (HWY_UNROLL(8): K <= 8), so the
// PacketArrays live in registers, what of them the compiler does not spill.
// PERF: BM_Frame/avx3/canonical/16384, BM_CanonicalTiles/avx3/lit (N and V unformed). The
// lights are read through Reread, as RecordMaterial's fields. kRefine =
// false: 1 / |N| and 1 / |H| without their Newton steps (RsqrtMode), and 1 / |D| and
// 1 / |L| too where the frame admits it (UseApproxRsqrtAll, a run-time choice: a third
// template variant would cost the kernels' compile another half). PERF:
// BM_CanonicalTiles/avx3/lit. `Lights` (AnyLights, OneBoundedLight): with kGuardH false
// the tests for L + V = 0 are left out (HLen2ForRsqrt, AddTerms), two compares into masks
// a packet. A template policy, chosen once per tile by the caller (a run-time choice here,
// between two copies of the light loops, left the 8-packet loop's vectors in memory).
// PERF: BM_CanonicalTiles/avx3/lit
template <bool kRefine, bool kFacing, std::size_t K, class Lights = AnyLights, class D, class Dirs,
          class Material, class V = hn::Vec<D>>
HWY_INLINE void ShadeFromNormals(D d, const FrameConstants& f, const Material& m,
                                 const Dirs& dirs, const OneLightTerms<K>& one,
                                 const PacketArray<D, K>& facing, const PacketArray<D, K>& t,
                                 const PacketArray<D, K>& nx, const PacketArray<D, K>& ny,
                                 const PacketArray<D, K>& nz, PacketArray<D, K>& red,
                                 PacketArray<D, K>& green, PacketArray<D, K>& blue) {
  constexpr bool kOneLight = Lights::kOneLight, kGuardH = Lights::kGuardH;
  const float n = m.NUniform();
  const bool integer_n = n >= 0 && n <= 65535.0f && n == float(std::uint32_t(n));
  const bool refine_ld = kRefine || !UseApproxRsqrtAll(f, ApproxRsqrtError());
  const bool dots = one.record != nullptr;
  PacketArray<D, K> inv_n, inv_d, len2;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    const V x = nx.Get(p), y = ny.Get(p), z = nz.Get(p);
    V in = InvLength<kRefine>(d, x, y, z);
    const V l2 = dirs.Len2(d, p);
    len2.Set(p, l2);
    if constexpr (kRefine) inv_d.Set(p, Rsqrt<true>(d, l2));  // in step, as it was
    // Turn N toward the viewer (the inside surface of a cut ellipsoid).
    if constexpr (!kFacing) {
      V n_dot_d;
      if (dots)
        n_dot_d = hn::Neg(facing.Get(p));
      else
        n_dot_d = Dot<D>(x, y, z, dirs.X(p), dirs.Y(d, p), dirs.Z(d, p));
      in = hn::IfThenElse(hn::Gt(n_dot_d, hn::Zero(d)), hn::Neg(in), in);
    }
    inv_n.Set(p, in);
  }
  if constexpr (!kRefine)
    RsqrtEach(d, refine_ld, [&](std::size_t p) HWY_ATTR { return len2.Get(p); }, inv_d);
  // Each light adds its terms to the colour (AddLight). kOneLight (the frame has exactly one)
  // adds them straight onto the ambient term, with no loop: the colours held across a loop
  // over the lights, three vectors a packet, cost registers even where it runs once.
  // PERF: BM_CanonicalTiles/avx3/lit
  const LightF* lights = Reread(f.lights_f.data());
  if (dots) {  // the frame's one light, from dot products
    AddOneLight<kRefine, kGuardH>(d, lights[0], one, m, integer_n, refine_ld, dirs, t, facing,
                                  len2, inv_n, inv_d, red, green, blue);
  } else if constexpr (kOneLight) {
    AddLight<kRefine, true, kGuardH>(d, lights[0], m, integer_n, refine_ld, dirs, t, nx, ny, nz,
                                     inv_n, inv_d, red, green, blue);
  } else {
    HWY_UNROLL(8)
    for (std::size_t p = 0; p < K; ++p)
      red.Set(p, m.Ambient(d, 0)), green.Set(p, m.Ambient(d, 1)), blue.Set(p, m.Ambient(d, 2));
    for (std::size_t i = 0; i < f.lights_f.size(); ++i)
      AddLight<kRefine, false, kGuardH>(d, lights[i], m, integer_n, refine_ld, dirs, t, nx, ny,
                                        nz, inv_n, inv_d, red, green, blue);
  }
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) {
    red.Set(p, Clamp01(d, red.Get(p))), green.Set(p, Clamp01(d, green.Get(p)));
    blue.Set(p, Clamp01(d, blue.Get(p)));
  }
}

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
HWY_INLINE void ShadeLit(D d, const FrameConstants& f, V pixel_x, float pixel_y, V dir_x,
                         V dir_y, V dir_z, V t, VI index16, int uniform, V& red, V& green,
                         V& blue) {
  const float* record = uniform >= 0 ? &f.shade_f[0].ox + 16 * std::size_t(uniform) : nullptr;
  auto field = [&](int k) { return ShadeField(d, f, record, index16, k); };
  LaneDirs<D, 1> dirs;
  dirs.Set(0, dir_x, dir_y, dir_z);
  PacketArray<D, 1> nx, ny, nz;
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
    const V u = hn::Sub(pixel_x, geom(kGeomXe));
    const V v = hn::Sub(hn::Set(d, pixel_y), geom(kGeomYe));
    auto offset = [&](int k) {
      return hn::MulAdd(u, geom(kGeomL1 + k), hn::MulAdd(v, geom(kGeomL2 + k), geom(kGeomLe + k)));
    };
    const V lx = offset(0), ly = offset(1), lz = offset(2);  // L = d' x o'
    const V a = Dot<D>(px, py, pz, px, py, pz);
    const V disc = PositivePart(d, hn::Sub(a, Dot<D>(lx, ly, lz, lx, ly, lz)));
    const V b = Dot<D>(px, py, pz, field(kShadeOx), field(kShadeOx + 1), field(kShadeOx + 2));
    // t a + b = -+sqrt(disc) says which root t is, but t's rounding swamps it when the roots
    // are close (a small, far ellipsoid): only an ellipsoid the window may cut asks.
    const V root = hn::Sqrt(disc);
    const V s = hn::IfThenElse(hn::Gt(geom(kGeomFarRoot), hn::Zero(d)),
                               hn::CopySign(root, hn::MulAdd(t, a, b)), hn::Neg(root));
    nx.Set(0, hn::Mul(hn::MulAdd(s, px, hn::MulSub(ly, pz, hn::Mul(lz, py))), ix));
    ny.Set(0, hn::Mul(hn::MulAdd(s, py, hn::MulSub(lz, px, hn::Mul(lx, pz))), iy));
    nz.Set(0, hn::Mul(hn::MulAdd(s, pz, hn::MulSub(lx, py, hn::Mul(ly, px))), iz));
  }
  OneLightTerms<1> one;  // with one winner and the cheap normal, as ShadeLitSole's callers
  PacketArray<D, 1> facing;
  if (cheap_normal) {
    PacketArray<D, 3> i2, oi;
    CheapNormalFactors<D>(field, i2, oi);
    CheapNormal(d, dirs, 0, t, i2, oi, nx, ny, nz);
    if (kFormula == Formula::kPixel && record) one.record = OneLightFor(f, std::size_t(uniform));
    if (one.record) {
      const PixelQuadricF& p = f.pixel_quadric_f[std::size_t(uniform)];
      facing.Set(0, PixelNormalFacing(d, p, grecord[kGeomFarRoot] > 0,
                                      hn::Sub(pixel_x, hn::Set(d, p.xe)), pixel_y - p.ye, t,
                                      hn::Mul(dir_x, dir_x), hn::Mul(dir_y, dir_y),
                                      hn::Mul(dir_z, dir_z)));
    }
  }
  PacketArray<D, 1> tt, r, g, b;
  tt.Set(0, t);
  ShadeFromNormals<kRefine, false, 1>(d, f, LoadMaterial(d, f, record, index16), dirs, one,
                                      facing, tt, nx, ny, nz, r, g, b);
  red = r.Get(0), green = g.Get(0), blue = b.Get(0);
}

// A sole winner's shading scalars: its ShadeF record and CheapNormal's factors, formed once
// (for a covered tile) as CheapNormalFactors forms them, so ShadeLitSole reads them from
// memory where it uses them.
struct SoleShade {
  const float* record;
  float i2[3], oi[3];
  SoleShade(const FrameConstants& f, std::uint32_t id)
      : record(&f.shade_f[0].ox + 16 * std::size_t(id)) {
    for (int k = 0; k < 3; ++k) {
      const float i = record[kShadeIx + k];
      i2[k] = i * i, oi[k] = record[kShadeOx + k] * i;
    }
  }
};

// Lit colours of K packets (`dirs`: LaneDirs or AxisDirs) whose every hit lane has the one
// winner `sole`, a well-conditioned one (the cheap normal): shaded in step
// (ShadeFromNormals, with `one` and `facing` as it takes them), every per-ellipsoid value
// read where it is used (Reread).
template <bool kRefine, bool kFacing, std::size_t K, class Lights = AnyLights, class D, class Dirs,
          class V = hn::Vec<D>>
HWY_INLINE void ShadeLitSole(D d, const FrameConstants& f, const SoleShade& sole,
                             const Dirs& dirs, const OneLightTerms<K>& one,
                             const PacketArray<D, K>& facing, const PacketArray<D, K>& t,
                             PacketArray<D, K>& red, PacketArray<D, K>& green,
                             PacketArray<D, K>& blue) {
  const SoleShade* s = Reread(&sole);
  PacketArray<D, 3> i2, oi;
  for (std::size_t k = 0; k < 3; ++k)
    i2.Set(k, hn::Set(d, s->i2[k])), oi.Set(k, hn::Set(d, s->oi[k]));
  PacketArray<D, K> nx, ny, nz;
  HWY_UNROLL(8)
  for (std::size_t p = 0; p < K; ++p) CheapNormal(d, dirs, p, t.Get(p), i2, oi, nx, ny, nz);
  const RecordMaterial<D> m{s->record};
  ShadeFromNormals<kRefine, kFacing, K, Lights>(d, f, m, dirs, one, facing, t, nx, ny, nz, red,
                                                green, blue);
}

// floor(255 c + 0.5) per lane (docs/contract.md "Colour") for c already in [0, 1], in the
// lane's low byte; its other bytes are those of the float 2^23 (0x4B000000: bytes 1 and 2
// zero, byte 3 0x4B), which the packing shifts out, leaves unstored or overwrites (StoreLit,
// StorePacked8). One FMA and no conversion: c * 255 + 2^23 is in [2^23, 2^23 + 255], where
// floats are the integers, so the fused sum is 255 c rounded to the nearest integer (ties to
// even) plus 2^23, and the integer sits in the float's low mantissa bits. That is
// floor(255 c + 0.5) but at a tie, 255 c = k + 1/2, i.e. c = (2k + 1) / 510, which is a
// float only at c = 1/2 (k = 127), where both give 128:
// with a fused MulAdd (HWY_NATIVE_FMA) the level is QuantizeUnorm8's of the same float,
// exactly (TestQuantizeIsTheScalarLevel); unfused, the product's rounding can move a value
// within 2^-16 of a half by one level, as the truncation of 255 c + 0.5 this replaces did
// on every target. PERF: BM_CanonicalTiles/avx3/lit (3 conversions a packet fewer)
template <class D, class V = hn::Vec<D>>
HWY_INLINE hn::Vec<hn::RebindToSigned<D>> Quantize(D d, V c) {
  const hn::RebindToSigned<D> di;
  return hn::BitCast(di, hn::MulAdd(c, hn::Set(d, 255.0f), hn::Set(d, 8388608.0f)));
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

// RGBA8 pixels one to a 32-bit lane, R in the low byte (every target here is little-
// endian, so the lane's bytes in memory are R, G, B, A): `count` of them (count <= Lanes)
// to `out`. One vector store where the interleaving stores of four byte vectors took a
// dozen shuffles (each channel's demotion to bytes, then the interleave). A packet cut by
// the tile's edge goes through a stack buffer, as in StorePixels. `stream` (a non-temporal
// frame): a packet that is one whole, aligned cache line (16 lanes) is written with a non-
// temporal store, which does not read the line from memory first as an ordinary store
// does; the caller ends with hwy::FlushStream(). PERF: BM_Frame/avx3/canonical*/16384
static_assert(std::endian::native == std::endian::little, "packed RGBA8 lanes");
inline constexpr std::int32_t kAlpha8 = std::int32_t(0xFF000000u);  // A = 255 in a lane

// Whether a vector of byte tag `d8` stored at `dst` in a non-temporal frame (`stream`) is
// one whole cache line, aligned: then it is streamed (StorePackedRgba8, ClearPixels), which
// does not read the line from memory first. Only 64-byte vectors (AVX-512): a shorter
// packet writes part of a line, and streaming parts costs more than reading the line.
inline constexpr std::size_t kCacheLine = 64;
template <class D8>
HWY_INLINE bool StreamsWholeLine(D8 d8, bool stream, const std::uint8_t* dst) {
  return hn::MaxLanes(d8) == kCacheLine && stream &&
         reinterpret_cast<std::uintptr_t>(dst) % kCacheLine == 0;
}

template <class DI, class VI = hn::Vec<DI>>
HWY_INLINE void StorePackedRgba8(DI di, std::size_t count, VI rgba, bool stream,
                                 std::uint8_t* HWY_RESTRICT out) {
#if HWY_TARGET != HWY_SCALAR  // (whose one lane cannot be reinterpreted as four bytes)
  const hn::Repartition<std::uint8_t, DI> d8;
  if (count == hn::Lanes(di)) {
    if (StreamsWholeLine(d8, stream, out))
      hn::Stream(hn::BitCast(d8, rgba), d8, out);
    else
      hn::StoreU(hn::BitCast(d8, rgba), d8, out);
    return;
  }
#else
  (void)stream;
#endif
  HWY_ALIGN std::int32_t staging[hn::MaxLanes(di)];
  hn::Store(rgba, di, staging);
  std::memcpy(out, staging, count * sizeof(std::int32_t));
}

// RGB8 pixels from lanes packed as R | G << 8 | B << 16 (as StorePackedRgba8, without
// alpha): each lane's low three bytes, `count` pixels one after another. A byte shuffle in
// each 16-byte block moves its four pixels into the block's first 12 bytes, a 32-bit lane
// permutation closes the gaps between blocks, and a masked store writes the 3 x Lanes bytes
// and none beyond (a neighbour's pixels, maybe another thread's): 2 shuffles and a store
// where StoreInterleaved3 of three byte vectors took a dozen, after each channel's demotion
// to bytes. A packet cut by the tile's edge goes through a stack buffer, as in StorePixels.
// PERF: BM_Frame/avx3/canonical*/16384 (RGB8 frames)
template <std::size_t kLanes>
struct Rgb8Tables {
  // Byte j of a block: source byte j / 3 * 4 + j % 3 for the first 12, zero (0x80) after.
  // Lane i: source lane i / 3 * 4 + i % 3 for the first 3 / 4 of them, the rest unused.
  std::uint8_t bytes[kLanes * 4];
  std::int32_t lanes[kLanes];
  constexpr Rgb8Tables() : bytes(), lanes() {
    for (std::size_t j = 0; j < kLanes * 4; ++j)
      bytes[j] = j % 16 < 12 ? std::uint8_t(j % 16 / 3 * 4 + j % 16 % 3) : std::uint8_t(0x80);
    const std::size_t words = kLanes * 3 / 4;
    for (std::size_t i = 0; i < kLanes; ++i)
      lanes[i] = std::int32_t(i < words ? i / 3 * 4 + i % 3 : (i - words) * 4 + 3);
  }
};

template <class DI, class VI = hn::Vec<DI>>
HWY_INLINE void StorePackedRgb8(DI di, std::size_t count, VI rgb, std::uint8_t* HWY_RESTRICT out) {
  constexpr std::size_t kMax = hn::MaxLanes(di);
  if constexpr (kMax >= 4) {  // whole blocks of four pixels (not HWY_SCALAR's one)
    if (count == hn::Lanes(di)) {
      const hn::Repartition<std::uint8_t, DI> d8;
      static constexpr Rgb8Tables<kMax> kTables;
      VI words = hn::BitCast(
          di, hn::TableLookupBytesOr0(hn::BitCast(d8, rgb), hn::LoadU(d8, kTables.bytes)));
      if constexpr (kMax > 4)
        words = hn::TableLookupLanes(words, hn::SetTableIndices(di, kTables.lanes));
      hn::BlendedStore(words, hn::FirstN(di, count * 3 / 4), di,
                       reinterpret_cast<std::int32_t*>(out));
      return;
    }
  }
  HWY_ALIGN std::int32_t staging[kMax];
  hn::Store(rgb, di, staging);
  for (std::size_t i = 0; i < count; ++i) std::memcpy(out + 3 * i, staging + i, 3);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // ELL_KERNELS_SHADE_INL_H_
