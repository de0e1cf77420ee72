// Every compiled SIMD target against the scalar reference path: one gtest instance per
// target (HWY_EXPORT_AND_TEST_P), each first checking that the target it names is the one
// that ran. This file is compiled once per target by hwy/foreach_target.h.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "src/base/quantize.h"
#include "src/scene/random_scene.h"
#include "tests/simd_compare.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "tests/trace_tile_test.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h.
#include "hwy/highway.h"
#include "hwy/tests/hwy_gtest.h"
#include "kernels/shade-inl.h"  // Quantize, per target

HWY_BEFORE_NAMESPACE();
namespace ell::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Without this guard a build whose kernels and tests compile different target sets would
// run, say, SSSE3 code under a test named SCALAR and still pass.
#define ELL_EXPECT_THIS_TARGET() \
  ASSERT_EQ(SimdKernel().target, HWY_TARGET) << "dispatch mismatch"

void ExpectAgreement(const Scene& scene, const test::RenderSettings& rs, const char* what) {
  const test::PixelClasses c = test::CompareSimdWithScalar(scene, rs);
  std::printf("  [%s] %s %dx%d %s: %s\n", hwy::TargetName(HWY_TARGET), what, rs.width,
              rs.height, rs.mode == ShadeMode::kLit ? "lit" : "unlit", c.Summary().c_str());
  EXPECT_EQ(c.wrong_hit, 0) << what << ": " << c.Summary();
  EXPECT_EQ(c.wrong_colour, 0) << what << ": " << c.Summary();
  // Excused pixels are rare: a thin band along silhouettes and intersections.
  EXPECT_LE(c.near_tangent + c.near_tie + c.near_window, c.pixels / 100 + 2)
      << what << ": " << c.Summary();
}

void TestCanonical() {
  ELL_EXPECT_THIS_TARGET();
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
    for (auto [w, h] : {std::pair{512, 512}, {300, 200}, {200, 333}}) {
      test::RenderSettings rs;
      rs.width = w, rs.height = h, rs.mode = mode, rs.alpha = true;
      ExpectAgreement(test::Canonical(), rs, "canonical");
    }
}

void TestRandomScenes() {
  ELL_EXPECT_THIS_TARGET();
  for (std::size_t count : {1, 10, 1000}) {
    RandomSceneOptions o;
    o.min_radius = 1e-3, o.max_radius = count == 1000 ? 0.1 : 0.3;
    for (std::uint32_t seed : {1u, 2u}) {
      const Scene s = RandomScene(seed * 7919u + std::uint32_t(count), count, o);
      for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
        test::RenderSettings rs;
        rs.width = count == 1000 ? 96 : 160, rs.height = count == 1000 ? 80 : 120;
        rs.mode = mode, rs.alpha = seed == 1;
        ExpectAgreement(s, rs, s.source.c_str());
      }
    }
  }
}

// The canonical scene with its light and then up to two more, `count` in all (0 to 3).
Scene CanonicalWithLights(std::size_t count) {
  Scene s = test::Canonical();
  const PointLight all[3] = {
      s.lights.at(0),
      {{-0.5, 1.5, -1.0}, {0.1, 0.0, 0.2}, {0.3, 0.6, 0.2}, {0.8, 0.4, 0.9}},
      {{0.9, 0.1, -0.2}, {0.0, 0.1, 0.0}, {0.2, 0.2, 0.5}, {0.5, 0.5, 0.5}}};
  s.lights.assign(all, all + count);
  s.source += " (" + std::to_string(count) + " lights)";
  return s;
}

// The canonical scene under a rolled camera: its pixel grid off the axes (LaneDirs).
Scene RolledCanonical() {
  Scene s = test::Canonical();
  s.camera.up = {0.2, -1.0, 0.1};
  s.source += " (rolled camera)";
  return s;
}

// The lit kernels against the scalar reference by the frame's light count: none, one and
// several, each through the loop over the lights (the ids this comparison asks for keep
// covered tiles on the pair loop; TestCoveredTilesFillTheirColour holds their one-light and
// many-light variants to it), with and without alpha.
void TestLightCounts() {
  ELL_EXPECT_THIS_TARGET();
  for (std::size_t count : {0, 1, 2, 3}) {
    const Scene s = CanonicalWithLights(count);
    for (bool alpha : {false, true}) {
      test::RenderSettings rs;
      rs.width = 256, rs.height = 256, rs.mode = ShadeMode::kLit, rs.alpha = alpha;
      ExpectAgreement(s, rs, s.source.c_str());
    }
  }
}

// The canonical scene with a tenth of its specular terms and exponent 1: it tolerates an
// error of 3e-3 in 1 / |N| and 1 / |H| (RsqrtTolerance), beyond every target's approximate
// 1/sqrt, so RsqrtMode::kAuto shades it without Newton steps on every target.
Scene MatteCanonical() {
  Scene s = test::Canonical();
  for (Material& m : s.ellipsoids.material) m.specular *= 0.1, m.n = 1.0;
  s.source += " (matte)";
  return s;
}

// The bound the kernels claim for this target's approximate 1/sqrt (ApproxRsqrtError,
// which RsqrtMode::kAuto trusts) holds for every float in [1, 4), where the error of any
// normal x lies (x and x 4^k have the same error), and at some of those scaled by 4^k.
void TestApproxRsqrtErrorBound() {
  ELL_EXPECT_THIS_TARGET();
  const double bound = ApproxRsqrtError();
  if (bound == 0.0) {
    std::printf("  [%s] no bound claimed: shading always refines\n", hwy::TargetName(HWY_TARGET));
    return;
  }
  const hn::ScalableTag<float> d;
  const hn::RebindToUnsigned<decltype(d)> du;
  const std::size_t lanes = hn::Lanes(d);
  HWY_ALIGN float x[hn::MaxLanes(d)], r[hn::MaxLanes(d)];
  double worst = 0.0, worst_scaled = 0.0;
  const auto check = [&](double& w) {
    hn::Store(hn::ApproximateReciprocalSqrt(hn::Load(d, x)), d, r);
    for (std::size_t i = 0; i < lanes; ++i)
      w = std::max(w, std::abs(double(r[i]) * std::sqrt(double(x[i])) - 1.0));
  };
  const std::uint32_t one = 0x3F800000u, four = 0x40800000u;  // 1.0f, 4.0f
  for (std::uint32_t bits = one; bits < four; bits += std::uint32_t(lanes)) {
    hn::Store(hn::BitCast(d, hn::Iota(du, bits)), d, x);
    check(worst);
    if ((bits - one) % (4099 * lanes) == 0)  // a sample at scales from 4^-60 to 4^60
      for (int k = -60; k <= 60; k += 7) {
        for (std::size_t i = 0; i < lanes; ++i) x[i] = std::ldexp(x[i], 2 * k);
        check(worst_scaled);
        for (std::size_t i = 0; i < lanes; ++i) x[i] = std::ldexp(x[i], -2 * k);
      }
  }
  std::printf("  [%s] approximate 1/sqrt: worst relative error %.4g in [1, 4), %.4g scaled; "
              "bound %.4g\n",
              hwy::TargetName(HWY_TARGET), worst, worst_scaled, bound);
  EXPECT_LE(worst, bound);
  EXPECT_LE(worst_scaled, bound);
}

// Quantize's level (a lane's low byte) is QuantizeUnorm8's of the same float, and the lane's
// other bits are 2^23's (bytes 1 and 2 zero, which StoreLit's packing relies on): every
// float within 64 of each level's edge ((k + 1/2) / 255, where 255 c + 0.5 crosses an
// integer), 0, 1/2, 1 and one float in 4099 of the rest of [0, 1]. Exact where MulAdd is
// fused (HWY_NATIVE_FMA); unfused, the product is rounded first, which may move a value
// within 2^-16 of an edge by one level, and only there.
void TestQuantizeIsTheScalarLevel() {
  ELL_EXPECT_THIS_TARGET();
  const hn::ScalableTag<float> d;
  const hn::RebindToSigned<decltype(d)> di;
  const std::size_t lanes = hn::Lanes(d);
  std::vector<float> values = {0.0f, 0.5f, 1.0f};
  for (int k = 0; k < 255; ++k) {
    float below = float((k + 0.5) / 255.0), above = below;
    for (int i = 0; i < 64; ++i) {
      below = std::nextafter(below, 0.0f), above = std::nextafter(above, 1.0f);
      values.push_back(below), values.push_back(above);
    }
  }
  for (std::uint32_t bits = 0; bits <= 0x3F800000u; bits += 4099) {
    float c;
    std::memcpy(&c, &bits, sizeof c);
    values.push_back(c);
  }
  values.resize((values.size() + lanes - 1) / lanes * lanes, 1.0f);
  HWY_ALIGN std::int32_t q[hn::MaxLanes(di)];
  std::size_t off = 0, off_away_from_edges = 0, wrong_upper_bits = 0;
  for (std::size_t j = 0; j < values.size(); j += lanes) {
    hn::Store(Quantize(d, hn::LoadU(d, values.data() + j)), di, q);
    for (std::size_t i = 0; i < lanes; ++i) {
      const double c = values[j + i];
      const int level = q[i] & 0xFF, expected = QuantizeUnorm8(c);
      wrong_upper_bits += std::uint32_t(q[i]) >> 8 != 0x4B0000u;
      if (level == expected) continue;
      ++off;
      const double x = 255.0 * c + 0.5;
      off_away_from_edges +=
          std::abs(level - expected) > 1 || std::abs(x - std::round(x)) > 0x1p-16;
    }
  }
  std::printf("  [%s] Quantize: %zu floats, %zu a level off the scalar's (%s MulAdd)\n",
              hwy::TargetName(HWY_TARGET), values.size(), off,
              HWY_NATIVE_FMA ? "fused" : "unfused");
  EXPECT_EQ(wrong_upper_bits, 0u);
  EXPECT_EQ(off_away_from_edges, 0u);
  if (HWY_NATIVE_FMA) EXPECT_EQ(off, 0u);
}

// MatteCanonical with a second, dim light among the ellipsoids, which some hit may see nearly
// opposite the eye: the plan cannot bound |H| (RsqrtToleranceAll 0) while 1 / |N| and
// 1 / |H| still tolerate every target's approximation.
Scene MatteWithLightAmong() {
  Scene s = MatteCanonical();
  s.lights.push_back({{0.5, 0.5, 1.2}, {0.0, 0.0, 0.0}, {0.1, 0.1, 0.1}, {0.1, 0.1, 0.1}});
  s.source += " (a light among them)";
  return s;
}

// A light straight behind the middle ellipsoid on the middle pixel's ray (an odd frame, whose
// centre pixel looks along the view axis), so L + V = 0 there and nearly so around it: the
// plan cannot bound |H| (FrameConstants::h_bounded false), shading tests for it and agrees
// with the scalar path, which leaves the specular term out there (docs/contract.md): at 33² through
// the pair loop, at 511² (32 px tiles) also through the lone-tile rows, ShadeCoveredRows's
// guarded variant (these plans carry double records, so no tile is marked covered). The
// canonical light, behind the eye, is bounded, and its frames leave the tests out
// (TestCanonical).
void TestLightStraightBehindAHit() {
  ELL_EXPECT_THIS_TARGET();
  const Scene s = test::CanonicalLitFromBehind();
  PlanOptions po;
  po.mode = ShadeMode::kLit;
  EXPECT_TRUE(BuildFramePlan(test::Canonical(), po).frame.h_bounded);
  EXPECT_FALSE(BuildFramePlan(s, po).frame.h_bounded);
  for (int size : {33, 511}) {
    test::RenderSettings rs;
    rs.width = rs.height = size;
    ExpectAgreement(s, rs, "light behind the middle hit");
  }
}

// Lit shading with and without Newton steps (RsqrtMode) against the scalar reference:
// newton always, auto always, and approx (no 1/sqrt refined) where the scene's tolerance
// for all four admits this target's error. auto's image is approx's where it admits all
// four and newton's where it admits none. Between (1 / |N| and 1 / |H| approximate, 1 / |L|
// and 1 / |D| refined), the same plan with its tolerance for all four raised to 1 renders
// approx's image, and a different one from auto's: the kernels' run-time choice is made.
void TestRsqrtModes() {
  ELL_EXPECT_THIS_TARGET();
  const double error = ApproxRsqrtError();
  for (const Scene& s :
       {test::Canonical(), MatteCanonical(), CanonicalWithLights(2), MatteWithLightAmong()}) {
    PlanOptions po;
    po.mode = ShadeMode::kLit;
    const FramePlan probe = BuildFramePlan(s, po);
    const double tolerance = probe.frame.rsqrt_tolerance;
    if (s.source == MatteCanonical().source && error > 0.0) {
      EXPECT_GE(tolerance, error) << "the matte scene should take the approximation";
    }
    const bool admitted = error > 0.0 && error <= tolerance;
    const bool admitted_all = admitted && error <= probe.frame.rsqrt_tolerance_all;
    if (s.source == MatteWithLightAmong().source && error > 0.0) {
      EXPECT_TRUE(admitted && !admitted_all) << "the scene should fall between";
    }
    for (RsqrtMode mode : {RsqrtMode::kNewton, RsqrtMode::kAuto, RsqrtMode::kApprox}) {
      if (mode == RsqrtMode::kApprox && !admitted_all) continue;
      test::RenderSettings rs;
      rs.width = 192, rs.height = 160, rs.mode = ShadeMode::kLit, rs.rsqrt = mode;
      ExpectAgreement(s, rs, (s.source + ", --rsqrt " + RsqrtModeName(mode)).c_str());
    }
    // The CLI's plans (covered tiles marked).
    const auto plan_for = [&](RsqrtMode mode) {
      PlanOptions p;
      p.width = 192, p.height = 160, p.mode = ShadeMode::kLit, p.rsqrt = mode;
      p.double_records = false;
      return BuildFramePlan(s, p);
    };
    const auto render = [&](const FramePlan& plan) {
      Framebuffer frame(OutputSpec{plan.frame.width, plan.frame.height, 3, PixelType::kU8});
      RenderFrame(plan, SimdKernel(HWY_TARGET), frame.View(), nullptr);
      const auto* bytes = static_cast<const std::uint8_t*>(frame.data());
      return std::vector<std::uint8_t>(bytes, bytes + frame.bytes());
    };
    const FramePlan automatic = plan_for(RsqrtMode::kAuto);
    const auto auto_image = render(automatic);
    if (admitted_all) {
      EXPECT_TRUE(auto_image == render(plan_for(RsqrtMode::kApprox))) << s.source;
    } else if (!admitted) {
      EXPECT_TRUE(auto_image == render(plan_for(RsqrtMode::kNewton))) << s.source;
    } else {
      FramePlan all = automatic;
      all.frame.rsqrt_tolerance_all = 1.0;
      const auto all_image = render(all);
      EXPECT_TRUE(all_image == render(plan_for(RsqrtMode::kApprox))) << s.source;
      EXPECT_FALSE(all_image == auto_image)
          << s.source << ": the same image with 1/|L| and 1/|D| refined and not";
    }
    if (admitted) {  // the variants differ somewhere, or the tests above prove nothing
      EXPECT_FALSE(render(plan_for(RsqrtMode::kApprox)) == render(plan_for(RsqrtMode::kNewton)))
          << s.source;
    }
  }
}

// Row widths around the packet size: the tail packet must write exactly its pixels.
void TestRowWidthsAroundLanes() {
  ELL_EXPECT_THIS_TARGET();
  const int lanes = int(hn::Lanes(hn::ScalableTag<float>()));
  for (int w : {1, lanes - 1, lanes, lanes + 1, 2 * lanes + 3}) {
    if (w < 1) continue;
    for (int tile : {1, 5, 32}) {
      test::RenderSettings rs;
      rs.width = w, rs.height = 9, rs.tile = tile, rs.alpha = tile == 5;
      ExpectAgreement(test::Canonical(), rs, "row width");
    }
  }
}

// Embree's inactive-rays idea: pixels outside the tile, and row padding, stay untouched,
// whether the tile's rows end in a cut packet or a whole one (whose store ends at the edge).
void TestWritesOnlyItsTile() {
  ELL_EXPECT_THIS_TARGET();
  const int lanes = int(hn::Lanes(hn::ScalableTag<float>()));
  const Scene scene = test::Canonical();
  PlanOptions po;
  po.width = 3 * lanes + 5, po.height = 16;
  const FramePlan plan = BuildFramePlan(scene, po);
  for (int x1 : {2 * lanes + 2, 3 * lanes - 1})
    for (PixelType type : {PixelType::kU8, PixelType::kF32})
      for (int channels : {3, 4}) {
        const std::size_t elem = type == PixelType::kU8 ? 1 : 4;
        const std::ptrdiff_t stride = std::ptrdiff_t(po.width) * channels + 7;  // padded rows
        std::vector<std::uint8_t> bytes(std::size_t(stride) * po.height * elem, 0xAB);
        TileJob job;
        job.x0 = lanes - 1, job.x1 = x1, job.y0 = 3, job.y1 = 11;
        job.candidates = plan.candidates.data();
        job.num_candidates = plan.candidates.size();
        job.out = {bytes.data(), type, channels, stride, 0};
        SimdKernel(HWY_TARGET).trace(plan.frame, job);
        for (int y = 0; y < po.height; ++y)
          for (std::ptrdiff_t e = 0; e < stride; ++e) {
            const bool inside = y >= job.y0 && y < job.y1 && e >= job.x0 * channels &&
                                e < job.x1 * channels;
            if (inside) continue;
            for (std::size_t b = 0; b < elem; ++b)
              ASSERT_EQ(bytes[(std::size_t(y) * stride + e) * elem + b], 0xAB)
                  << "row " << y << " element " << e << " channels " << channels << " x1 " << x1;
          }
      }
}

// The scalar tests' edge cases, pixel for pixel: tangent, window cut, eye inside, tie,
// behind the eye, and a tiny and a huge ellipsoid.
void TestEdgeCases() {
  ELL_EXPECT_THIS_TARGET();
  struct Case {
    const char* name;
    std::vector<std::pair<glm::dvec3, glm::dvec3>> ellipsoids;
  };
  const Case cases[] = {
      {"tangent", {{{0.75, 0.5, 0.5}, {0.25, 0.25, 0.25}}}},
      {"window cut", {{{0.5, 0.5, 0.0}, {0.25, 0.3, 0.25}}}},
      {"eye inside", {{{0.5, 0.5, -0.5}, {2, 3, 2}}}},
      {"tie", {{{0.5, 0.5, 0.5}, {0.1, 0.2, 0.1}}, {{0.5, 0.5, 0.5}, {0.2, 0.1, 0.1}}}},
      {"behind eye", {{{0.5, 0.5, -2}, {0.3, 0.3, 0.3}}, {{0.5, 0.5, 0.5}, {0.1, 0.1, 0.1}}}},
      {"straddles eye plane", {{{0.5, 0.5, -0.5}, {0.3, 0.3, 0.6}}}},
      {"tiny", {{{0.5, 0.5, 0.5}, {1e-3, 1e-3, 1e-3}}}},
      {"huge", {{{0.5, 0.5, 1e3 + 0.7}, {1e3, 1e3, 1e3}}}},
  };
  for (const Case& c : cases) {
    Scene s;
    for (const auto& [centre, axes] : c.ellipsoids)
      s.ellipsoids.Add(centre, axes, Material{{0.1, 0.1, 0.1}, {0.7, 0.4, 0.2}, {0.3, 0.3, 0.3}, 7});
    for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
      test::RenderSettings rs;
      rs.width = rs.height = 64, rs.mode = mode, rs.alpha = true;
      ExpectAgreement(s, rs, c.name);
    }
  }
}

// Float output (exr, float tif): the same colours as the scalar path to float tolerance with
// every 1/sqrt refined, and within the approximations' budget (kApproxRsqrtBudgetLevels of
// a level) without (--rsqrt auto, which on AVX-512 refines none of the four here).
void TestFloatOutputMatchesScalar() {
  ELL_EXPECT_THIS_TARGET();
  const Scene scene = test::Canonical();
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    for (RsqrtMode rsqrt : {RsqrtMode::kNewton, RsqrtMode::kAuto}) {
      PlanOptions po;
      po.width = 120, po.height = 90, po.mode = mode, po.rsqrt = rsqrt;
      const FramePlan plan = BuildFramePlan(scene, po);
      const OutputSpec spec{po.width, po.height, 4, PixelType::kF32};
      Framebuffer a(spec), b(spec);
      RenderFrame(plan, SimdKernel(HWY_TARGET), a.View(), nullptr);
      RenderFrame(plan, SelectKernel("scalar"), b.View(), nullptr);
      const float* pa = static_cast<const float*>(a.data());
      const float* pb = static_cast<const float*>(b.data());
      int differ = 0;
      float worst = 0.0f;
      for (std::size_t k = 0; k < a.bytes() / 4; ++k) {
        differ += std::abs(pa[k] - pb[k]) > (pb[k] == pa[k] ? 0.f : 1e-4f);
        worst = std::max(worst, std::abs(pa[k] - pb[k]));
      }
      if (rsqrt == RsqrtMode::kNewton) {
        EXPECT_LE(differ, 8) << "float channels off by more than 1e-4";
      } else {
        EXPECT_LE(worst, float(kApproxRsqrtBudgetLevels / 255.0) + 1e-4f);
      }
    }
  }
}

// Found by the fuzzer (tests/fuzz/regression-coincident.json): two ellipsoids whose depths
// differ by 6e-13 relative. Float cannot order them; every differing pixel must fall in the
// excused near-tie class, none in "wrong".
void TestNearlyCoincidentSurfaces() {
  ELL_EXPECT_THIS_TARGET();
  const Scene s = LoadScene(test::SourceDir() + "/tests/fuzz/regression-coincident.json");
  for (int size : {16, 96}) {
    test::RenderSettings rs;
    rs.width = rs.height = size, rs.alpha = true;
    const test::PixelClasses c = test::CompareSimdWithScalar(s, rs);
    std::printf("  [%s] coincident %d: %s\n", hwy::TargetName(HWY_TARGET), size,
                c.Summary().c_str());
    EXPECT_EQ(c.wrong_hit, 0) << c.Summary();
    EXPECT_EQ(c.wrong_colour, 0) << c.Summary();
  }
}

// Random ellipsoids (seed 1..4) with one of every special kind; even seeds turn the camera.
Scene SpecialScene(std::uint32_t seed) {
  RandomSceneOptions o;
  o.min_radius = 0.01, o.max_radius = 0.2;
  Scene s = RandomScene(seed, 150, o);
  const Material m{{0.1, 0.1, 0.1}, {0.3, 0.6, 0.9}, {0.4, 0.4, 0.4}, 11};
  s.ellipsoids.Add({0.5, 0.5, -0.5}, {3, 2.5, 4}, m);         // contains the eye
  s.ellipsoids.Add({0.3, 0.6, 0.0}, {0.2, 0.1, 0.15}, m);     // cut by the window
  s.ellipsoids.Add({0.5, 0.5, 1e3 + 0.9}, {1e3, 1e3, 1e3}, m);  // huge
  s.ellipsoids.Add({0.41, 0.62, 0.3}, {1e-5, 1e-5, 1e-5}, m);   // tiny
  s.ellipsoids.Add({7, 0.5, 0.5}, {0.3, 0.3, 0.3}, m);        // off-screen
  s.ellipsoids.Add({0.5, 0.5, -3}, {0.4, 0.4, 0.4}, m);       // behind the eye
  s.ellipsoids.Add({0.2, 0.2, -0.5}, {0.3, 0.3, 1.0}, m);     // straddles the eye plane
  // Nearest points just beyond the default window (z = 0): inside and outside the margin
  // that makes an ellipsoid near-only (src/plan/float_records.h kNearOnlyMargin).
  s.ellipsoids.Add({0.7, 0.3, 0.1 + 1e-6}, {0.1, 0.08, 0.1}, m);
  s.ellipsoids.Add({0.6, 0.8, 0.1 + 1e-3}, {0.12, 0.1, 0.1}, m);
  if (seed % 2 == 0) {  // a turned camera
    s.camera.eye = {0.4, 0.9, -0.9};
    s.camera.lookat = {0.1, -0.4, 1};
    s.camera.up = {0.1, 1, 0.2};
    s.camera.window_distance = 0.6;
  }
  return s;
}

// Renders `s` with `po` (8-bit, `channels`) by this target, culled and by brute force, and
// expects the same bytes.
void ExpectCulledFrameIsBruteForce(const Scene& s, PlanOptions po, int channels,
                                   const std::string& what) {
  po.double_records = false;
  const FramePlan culled = BuildFramePlan(s, po);
  po.cull = false;
  const FramePlan brute = BuildFramePlan(s, po);
  const OutputSpec spec{po.width, po.height, channels, PixelType::kU8};
  Framebuffer a(spec), b(spec);
  RenderFrame(culled, SimdKernel(HWY_TARGET), a.View(), nullptr);
  RenderFrame(brute, SimdKernel(HWY_TARGET), b.View(), nullptr);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.bytes()), 0) << what;
}

// Culling (screen rectangles, tile lists, depth-ordered early exit) changes no pixel and no
// winner: the same bytes as brute force, for scenes with every kind of special ellipsoid;
// also for the SIMD kernels' own plan (no double records), whose lists leave a candidate out
// of the tiles its silhouette misses.
void TestCulledEqualsBruteForce() {
  ELL_EXPECT_THIS_TARGET();
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const Scene s = SpecialScene(seed);
    const int w = seed == 3 ? 150 : 100, h = seed == 4 ? 130 : 90;
    for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
      for (const bool lean : {false, true}) {
        PlanOptions po;
        po.width = w, po.height = h, po.mode = mode, po.tile_size = seed == 1 ? 8 : 0;
        po.double_records = !lean;
        const FramePlan culled = BuildFramePlan(s, po);
        po.cull = false;
        const FramePlan brute = BuildFramePlan(s, po);
        const test::FrameResult a = test::RenderWithIds(culled, SimdKernel(HWY_TARGET), true);
        const test::FrameResult b = test::RenderWithIds(brute, SimdKernel(HWY_TARGET), true);
        ASSERT_EQ(a.ids, b.ids) << "seed " << seed << (lean ? " lean" : "");
        ASSERT_EQ(a.pixels, b.pixels) << "seed " << seed << (lean ? " lean" : "");
      }
  }
  // A crowd on 8 px tiles: every packet of 16 lanes (AVX-512) is cut by its tile's edge, and
  // its lanes past the edge see only the tile's candidates when culled but every ellipsoid
  // in brute force; they must not sway how the tile's own pixels are shaded. Rendered by the
  // renderer itself (no winner ids: the id-less paths, which shade in their own ways).
  // Seeds whose frames differed on AVX-512 while those lanes still counted.
  RandomSceneOptions o;
  o.min_radius = 0.0063, o.max_radius = 0.038;  // bench_util.h's RandomUnitBox(1000)
  for (const std::uint32_t seed : {5u, 9u, 15u}) {
    PlanOptions po;
    po.width = 160, po.height = 120, po.tile_size = 8;
    ExpectCulledFrameIsBruteForce(RandomScene(seed, 1000, o), po, 4,
                                  "crowd, seed " + std::to_string(seed));
  }
}

// The benchmarks' workload families (WorkloadScene: deep overlap, needles, clustered), lit
// and unlit: the culled plan's frame is the brute-force plan's, byte for byte, as the
// renderer writes them (RGB8, the default tile size).
void TestWorkloadsCulledEqualBruteForce() {
  const std::pair<SceneFamily, std::size_t> workloads[] = {
      {SceneFamily::kDeepOverlap, 60}, {SceneFamily::kNeedles, 300},
      {SceneFamily::kClustered, 600}};
  for (const auto& [family, count] : workloads) {
    const Scene s = WorkloadScene(family, 1, count);
    for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
      PlanOptions po;
      po.width = 160, po.height = 120, po.mode = mode;
      ExpectCulledFrameIsBruteForce(s, po, 3, std::string(SceneFamilyName(family)) +
                                                  (mode == ShadeMode::kLit ? " lit" : " unlit"));
    }
  }
}

// Tile lists longer than the kernel's scan block (512 entries, scanned block by block for
// every packet pair, with the depth-ordered early exit firing in any block): crowded 32 px
// tiles culled (up to two blocks), and brute force, whose single list holds every
// ellipsoid (three), give the same winners and bytes; the SIMD path agrees with the scalar
// one too.
void TestListsLongerThanAScanBlock() {
  ELL_EXPECT_THIS_TARGET();
  RandomSceneOptions o;
  o.min_radius = 0.02, o.max_radius = 0.09;
  const Scene s = RandomScene(29, 1500, o);
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.width = 64, po.height = 48, po.mode = mode, po.tile_size = 32;
    const FramePlan culled = BuildFramePlan(s, po);
    std::size_t longest = 0;
    for (std::size_t k = 0; k < culled.tiles.size(); ++k)
      longest = std::max(longest, culled.NumCandidates(k));
    EXPECT_GT(longest, 512u) << "a culled list spans two scan blocks";
    po.cull = false;
    const FramePlan brute = BuildFramePlan(s, po);
    const test::FrameResult a = test::RenderWithIds(culled, SimdKernel(HWY_TARGET), true);
    const test::FrameResult b = test::RenderWithIds(brute, SimdKernel(HWY_TARGET), true);
    ASSERT_EQ(a.ids, b.ids);
    ASSERT_EQ(a.pixels, b.pixels);
    test::RenderSettings rs;
    rs.width = 64, rs.height = 48, rs.mode = mode, rs.tile = 32, rs.alpha = true;
    ExpectAgreement(s, rs, "1500 overlapping ellipsoids");
  }
}

// Equal t goes to the lower scene index, not the lower plan number (a culled plan numbers
// ellipsoids in tile order). Two identical ellipsoids tie at every pixel they cover; with
// their scene indices swapped in the plan's bounds, record 1 (blue) is scene ellipsoid 0
// and must win everywhere, on this target and on the scalar path, in its colour.
void TestTiesGoToTheLowerSceneIndex() {
  ELL_EXPECT_THIS_TARGET();
  Scene s;
  s.ellipsoids.Add({0.5, 0.5, 0.5}, {0.3, 0.2, 0.25}, {{0.1, 0.1, 0.1}, {1, 0, 0}, {0, 0, 0}, 1});
  s.ellipsoids.Add({0.5, 0.5, 0.5}, {0.3, 0.2, 0.25}, {{0.1, 0.1, 0.1}, {0, 0, 1}, {0, 0, 0}, 1});
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.width = 96, po.height = 80, po.mode = mode;
    FramePlan plan = BuildFramePlan(s, po);
    ASSERT_EQ(plan.frame.bounds[0].index, 0u);
    std::swap(plan.frame.bounds[0].index, plan.frame.bounds[1].index);
    for (const Kernel& kernel : {SimdKernel(HWY_TARGET), SelectKernel("scalar")}) {
      const test::FrameResult r = test::RenderWithIds(plan, kernel, false);
      std::size_t hits = 0;
      for (std::size_t p = 0; p < r.ids.size(); ++p) {
        if (r.ids[p] < 0) continue;
        ++hits;
        ASSERT_EQ(r.ids[p], 0) << "pixel " << p;
        ASSERT_GT(r.pixels[3 * p + 2], r.pixels[3 * p]) << "pixel " << p << ": record 1's blue";
      }
      EXPECT_GT(hits, 200u);
    }
  }
}

// A lit packet with several winners gathers their records; its lanes that missed must read
// none but its winners' (kernels/trace_tile.cpp FinishPacket), or a record far from the
// packet could sway what the packet decides across its lanes (ShadeLit's choice of normal
// formula from every lane's kappa). Record 0, won by few pixels, is made to look stiff
// (kappa above kCheapNormalKappa): every float pixel that another ellipsoid wins keeps its
// bits. Fails when missed lanes read record 0: checked.
void TestMissedLanesReadOnlyWinners() {
  ELL_EXPECT_THIS_TARGET();
  RandomSceneOptions o;
  o.min_radius = 0.02, o.max_radius = 0.05;
  const Scene s = RandomScene(4242, 400, o);
  PlanOptions po;
  po.width = 96, po.height = 80, po.tile_size = 16;  // packets: within 16-px row segments
  FramePlan plan = BuildFramePlan(s, po);
  const std::int32_t poisoned = std::int32_t(plan.frame.bounds[0].index);  // record 0's
  const OutputSpec spec{po.width, po.height, 3, PixelType::kF32};
  Framebuffer before(spec), after(spec);
  RenderFrame(plan, SimdKernel(HWY_TARGET), before.View(), nullptr);
  const std::vector<std::int32_t> ids =
      test::RenderWithIds(plan, SimdKernel(HWY_TARGET), false).ids;
  ASSERT_LT(plan.frame.shade_geom_f[0].kappa, kCheapNormalKappa);
  plan.frame.shade_geom_f[0].kappa = 1e6f;
  RenderFrame(plan, SimdKernel(HWY_TARGET), after.View(), nullptr);
  const float* a = static_cast<const float*>(before.data());
  const float* b = static_cast<const float*>(after.data());
  // A packet that record 0 wins some lanes of may rightly decide otherwise: skip its
  // 16-px row segment (a packet of any target lies within one).
  const auto segment_has_poisoned = [&](std::size_t p) {
    const std::size_t begin = p / 16 * 16;
    return std::find(ids.begin() + begin, ids.begin() + begin + 16, poisoned) !=
           ids.begin() + begin + 16;
  };
  std::size_t others = 0;
  for (std::size_t p = 0; p < ids.size(); ++p) {
    if (ids[p] < 0 || segment_has_poisoned(p)) continue;
    ++others;
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(std::memcmp(&a[3 * p + k], &b[3 * p + k], sizeof(float)), 0)
          << "pixel " << p << " (winner " << ids[p] << ") channel " << k;
  }
  EXPECT_GT(others, std::size_t(po.width) * po.height / 4);
}

// An unlit packet pair covered by one near-only candidate alone takes its disc >= 0 mask
// as coverage without solving for t (kernels/trace_tile.cpp); asking for winner ids turns
// that off. Both give the same bytes, and the coverage (alpha) is the lit frame's, culled
// and brute force, on the canonical scene and every special kind of ellipsoid.
void TestUnlitCoverageWithoutRoots() {
  ELL_EXPECT_THIS_TARGET();
  std::vector<Scene> scenes{test::Canonical()};
  for (std::uint32_t seed = 1; seed <= 4; ++seed) scenes.push_back(SpecialScene(seed));
  for (const Scene& s : scenes)
    for (bool cull : {true, false}) {
      PlanOptions po;
      po.width = 120, po.height = 100, po.cull = cull;
      po.mode = ShadeMode::kUnlit;
      const FramePlan unlit = BuildFramePlan(s, po);
      po.mode = ShadeMode::kLit;
      const FramePlan lit = BuildFramePlan(s, po);
      const OutputSpec spec{po.width, po.height, 4, PixelType::kU8};
      Framebuffer frame(spec), lit_frame(spec);
      RenderFrame(unlit, SimdKernel(HWY_TARGET), frame.View(), nullptr);
      RenderFrame(lit, SimdKernel(HWY_TARGET), lit_frame.View(), nullptr);
      const auto* p = static_cast<const std::uint8_t*>(frame.data());
      const auto* q = static_cast<const std::uint8_t*>(lit_frame.data());
      const std::vector<std::uint8_t> rootless(p, p + frame.bytes());
      ASSERT_EQ(rootless, test::RenderWithIds(unlit, SimdKernel(HWY_TARGET), true).pixels)
          << s.source << (cull ? " culled" : " brute force");
      for (std::size_t i = 3; i < frame.bytes(); i += 4)
        ASSERT_EQ(p[i], q[i]) << s.source << " pixel " << i / 4 << ": unlit and lit coverage";
    }
}

// A kPixel plan marks the tiles one near-only candidate covers entirely (FramePlan::
// tile_cover): the renderer fills an unlit frame's with its colour, and the kernel shades a
// lit frame's without scans, early-exit or miss tests. Either gives the same bytes as the
// same plan without the marks, in 8-bit and float, with and without alpha, on the canonical
// scene (many covered tiles at 8 px) and every special kind of ellipsoid. Plans for the
// scalar paths and for the direction formulas mark none.
void TestCoveredTilesFillTheirColour() {
  ELL_EXPECT_THIS_TARGET();
  // The canonical scene under the default camera (its pixel grid on the axes: AxisDirs),
  // with one light (the covered rows' kOneLight variant), none and two (their loop over the
  // lights), and a rolled one (LaneDirs), all with covered tiles; and in front of a wide
  // ellipsoid, whose covered tiles make runs (KernelJobEnd) on 16 px tiles.
  const Scene rolled = RolledCanonical();
  const Scene wide = test::CanonicalBeforeAWideOne();
  std::vector<Scene> scenes{test::Canonical(), CanonicalWithLights(0), CanonicalWithLights(2),
                            rolled, MatteCanonical(), wide};
  for (std::uint32_t seed = 1; seed <= 4; ++seed) scenes.push_back(SpecialScene(seed));
  for (const Scene& s : scenes)
    for (const ShadeMode mode : {ShadeMode::kUnlit, ShadeMode::kLit})
      for (int tile : {8, 13, 16}) {  // 16: runs of covered tiles one job (KernelJobEnd)
        PlanOptions po;
        // (The plan rounds 8 and 13 up to 16: tiles are 16 px here, so the frame is twice as
        // wide and high as 8 px tiles needed.)
        po.width = 512, po.height = 400, po.mode = mode, po.tile_size = tile;
        po.double_records = false;  // a plan for the SIMD kernels
        const FramePlan plan = BuildFramePlan(s, po);
        PlanOptions scalar_po = po, lagrange_po = po;
        scalar_po.double_records = true;
        lagrange_po.formula = Formula::kLagrange;
        EXPECT_TRUE(BuildFramePlan(s, scalar_po).tile_cover.empty()) << "scalar paths trace";
        EXPECT_TRUE(BuildFramePlan(s, lagrange_po).tile_cover.empty()) << "marks are kPixel's";
        FramePlan unmarked = plan;
        unmarked.tile_cover.clear();
        std::size_t covered = 0;
        for (std::size_t k = 0; k < plan.tiles.size(); ++k) covered += plan.TileCover(k) >= 0;
        if (s.source.rfind(test::Canonical().source, 0) == 0 && tile != 16) {
          EXPECT_GE(covered, 5u) << s.source << ", " << tile << " px tiles";
        }
        if (s.source == wide.source && tile == 16 && mode == ShadeMode::kLit) {
          std::size_t runs = 0;
          for (const TileRun& job : KernelJobs(plan)) runs += job.end - job.first > 1;
          EXPECT_GE(runs, 5u) << s.source;
        }
        for (const PixelType type : {PixelType::kU8, PixelType::kF32})
          for (const int channels : {3, 4}) {
            const OutputSpec spec{po.width, po.height, channels, type};
            Framebuffer a(spec), b(spec);
            RenderFrame(plan, SimdKernel(HWY_TARGET), a.View(), nullptr);
            RenderFrame(unmarked, SimdKernel(HWY_TARGET), b.View(), nullptr);
            ASSERT_EQ(std::memcmp(a.data(), b.data(), a.bytes()), 0)
                << s.source << (mode == ShadeMode::kLit ? " lit, " : " unlit, ") << tile
                << " px tiles, " << channels << " channels, "
                << (type == PixelType::kU8 ? "8-bit" : "float");
          }
      }
}

// An edge tile of a lone ellipsoid (its only candidate, near-only, not covering the tile)
// is, lit, shaded eight rows at a time with its misses masked, as a covered tile is
// (ShadeCoveredRows' kMasked, for a well-conditioned one), and unlit, coloured by its
// discriminant's sign alone (UnlitLoneRows); the pair loop renders every tile where the
// winners are asked for (AuxBuffer). The two give the same bytes, tests and hits, lit and
// unlit, on 8, 13 and 32 px tiles (rows left over to the pair loop, a last row alone),
// RGB8 and RGBA8 (whose lit tiles the pair loop takes), into cached and non-temporal
// frames, with one light, none, two, a rolled camera (the pair loop's too), and the special
// scenes. The plan names those tiles TilePath::kLone.
void TestLoneEdgeTilesAreThePairLoops() {
  ELL_EXPECT_THIS_TARGET();
  const Scene rolled = RolledCanonical();
  std::vector<Scene> scenes{test::Canonical(), CanonicalWithLights(0), CanonicalWithLights(2),
                            rolled, test::CanonicalBeforeAWideOne()};
  for (std::uint32_t seed = 1; seed <= 4; ++seed) scenes.push_back(SpecialScene(seed));
  for (const Scene& s : scenes)
    for (const ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
      for (int tile : {8, 13, 32}) {
        PlanOptions po;
        po.width = 256, po.height = 199, po.mode = mode, po.tile_size = tile;
        po.double_records = false;  // a plan for the SIMD kernels
        const FramePlan plan = BuildFramePlan(s, po);
        const bool lit = mode == ShadeMode::kLit;
        std::size_t lone = 0;
        for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
          const std::uint32_t first = plan.NumCandidates(k) > 0 ? plan.Candidates(k)[0] : 0;
          const bool one_near_only = plan.NumCandidates(k) == 1 && plan.TileCover(k) < 0 &&
                                     plan.frame.pixel_quadric_f[first].near_only != 0.0f;
          ASSERT_EQ(plan.Path(k) == TilePath::kLone, one_near_only) << k;
          lone += one_near_only &&
                  (!lit || plan.frame.shade_geom_f[first].kappa < kCheapNormalKappa);
        }
        if (s.source.rfind(test::Canonical().source, 0) == 0) {
          EXPECT_GE(lone, 5u) << s.source << ", " << tile << " px tiles";
        }
        for (const int channels : {3, 4})
          for (const bool non_temporal : {false, true}) {
            const OutputSpec spec{po.width, po.height, channels, PixelType::kU8};
            Framebuffer a(spec), b(spec);
            std::vector<std::int32_t> ids(std::size_t(po.width) * po.height);
            AuxBuffer aux;
            aux.id = ids.data(), aux.row_stride = po.width;
            TileCounts pairs, rows;
            for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
              PixelBuffer va = a.View(), vb = b.View();
              va.non_temporal = vb.non_temporal = non_temporal;
              TileJob with_aux = MakeTileJob(plan, k, va, 0, po.height);
              with_aux.aux = aux;
              with_aux.reference = true;
              const TileCounts pair = SimdKernel(HWY_TARGET).trace(plan.frame, with_aux);
              const TileCounts row =
                  SimdKernel(HWY_TARGET).trace(plan.frame, MakeTileJob(plan, k, vb, 0, po.height));
              // Unlit, the counts of lone tiles: a covered one is filled, untested, and the
              // pair loop solves for t where winners are asked for, so its early exit then
              // leaves out tests that tiles with more candidates make without.
              if (lit || (plan.NumCandidates(k) == 1 && plan.TileCover(k) < 0))
                pairs += pair, rows += row;
            }
            const std::string what = s.source + (lit ? ", lit, " : ", unlit, ") +
                                     std::to_string(tile) + " px tiles, " +
                                     std::to_string(channels) + " channels" +
                                     (non_temporal ? ", non-temporal" : "");
            EXPECT_EQ(std::memcmp(a.data(), b.data(), a.bytes()), 0) << what;
            EXPECT_EQ(pairs.tests, rows.tests) << what;
            EXPECT_EQ(pairs.hits, rows.hits) << what;
          }
      }
}

// A frame with one light shades from dot products (OneLightF, AddOneLight) where the
// light is far enough from an ellipsoid (kOneLightRatio) and its normal well conditioned
// (kOneLightKappa); the same plan with the factors left out forms L and H. The two agree:
// with Newton steps float channels within 1e-4 (each is within about 5e-5 of the
// double-precision path on these scenes; the canonical ones within 3e-6 of each other);
// with --rsqrt auto, whose approximate 1/sqrt each form uses in its own way, within the
// half level each keeps to (RsqrtToleranceAll; up to 9e-5 apart here on AVX-512); the
// 8-bit frames by one level at rounding ties only (at most 0.5% of pixels). On the
// canonical scene (covered tiles: AxisDirs), rolled (LaneDirs), with a window-cut ellipsoid
// (far roots) and every special kind of ellipsoid (some near the light or the eye: those
// keep the vectors). (Not SpecialScene(2): under its turned camera the ellipsoid across the
// eye plane, whose rectangle is the frame, takes the double path, PixelDiscHolds, and no
// pixel is left to the float shading compared here.)
void TestOneLightDotsMatchVectors() {
  ELL_EXPECT_THIS_TARGET();
  const Scene rolled = RolledCanonical();
  Scene cut = test::Canonical();
  cut.ellipsoids.Add({0.3, 0.6, 0.0}, {0.2, 0.1, 0.15},
                     {{0.1, 0.1, 0.1}, {0.3, 0.6, 0.9}, {0.4, 0.4, 0.4}, 11});
  cut.source += " (and one the window cuts)";
  std::vector<Scene> scenes{test::Canonical(), rolled, cut, SpecialScene(1), SpecialScene(3)};
  for (const Scene& s : scenes)
    for (const RsqrtMode rsqrt : {RsqrtMode::kNewton, RsqrtMode::kAuto}) {
      PlanOptions po;
      po.width = 200, po.height = 160, po.tile_size = 8, po.rsqrt = rsqrt;
      po.double_records = false;
      const FramePlan plan = BuildFramePlan(s, po);
      EXPECT_GT(OneLightCount(plan.frame), 0u) << s.source;
      FramePlan vectors = plan;
      vectors.frame.one_light_f.clear();
      const std::string what = s.source + (rsqrt == RsqrtMode::kNewton ? ", newton" : ", auto");
      {
        const OutputSpec spec{po.width, po.height, 4, PixelType::kF32};
        Framebuffer a(spec), b(spec);
        RenderFrame(plan, SimdKernel(HWY_TARGET), a.View(), nullptr);
        RenderFrame(vectors, SimdKernel(HWY_TARGET), b.View(), nullptr);
        const float* pa = static_cast<const float*>(a.data());
        const float* pb = static_cast<const float*>(b.data());
        float worst = 0.0f;
        std::size_t differ = 0;
        for (std::size_t k = 0; k < a.bytes() / sizeof(float); ++k) {
          worst = std::max(worst, std::abs(pa[k] - pb[k]));
          differ += pa[k] != pb[k];
        }
        std::printf("  [%s] %s: float %zu channels differ, by up to %.3g\n",
                    hwy::TargetName(HWY_TARGET), what.c_str(), differ, double(worst));
        EXPECT_GT(differ, 0u) << what << ": the dot products were not taken";
        EXPECT_LE(worst, rsqrt == RsqrtMode::kNewton ? 1e-4f
                                                     : float(kApproxRsqrtBudgetLevels / 255.0))
            << what;
      }
      const OutputSpec spec{po.width, po.height, 3, PixelType::kU8};
      Framebuffer a(spec), b(spec);
      RenderFrame(plan, SimdKernel(HWY_TARGET), a.View(), nullptr);
      RenderFrame(vectors, SimdKernel(HWY_TARGET), b.View(), nullptr);
      const auto* pa = static_cast<const std::uint8_t*>(a.data());
      const auto* pb = static_cast<const std::uint8_t*>(b.data());
      std::size_t off = 0;
      for (std::size_t p = 0; p < a.bytes() / 3; ++p) {
        bool pixel_off = false;
        for (int c = 0; c < 3; ++c) {
          ASSERT_LE(std::abs(int(pa[3 * p + c]) - int(pb[3 * p + c])), 1) << what << " pixel " << p;
          pixel_off = pixel_off || pa[3 * p + c] != pb[3 * p + c];
        }
        off += pixel_off;
      }
      EXPECT_LE(off, a.bytes() / 3 / 200) << what;
    }
}

// A lit frame's covered rows in a non-temporal RGB8 frame are staged and streamed
// (ShadeCoveredRows, StreamCopy): the same bytes as with ordinary stores, every one of them
// written whatever the buffer held, on rows that begin at every offset within a cache line
// (1401 x 3 bytes a row) and runs of covered tiles wider than one staged piece
// (kStagedRowPixels; one big ellipsoid, 64 px tiles), with one light (the dot products)
// and with two.
void TestStagedRowsStreamTheSameBytes() {
  ELL_EXPECT_THIS_TARGET();
  Scene big = CanonicalWithLights(1);
  const Material m = big.ellipsoids.material[0];
  big.ellipsoids = {};
  big.ellipsoids.Add({0.5, 0.5, 0.5}, {1.1, 0.7, 0.1}, m);
  Scene two = big;
  two.lights = CanonicalWithLights(2).lights;
  for (const Scene& s : {big, two}) {
    PlanOptions po;
    po.width = 1401, po.height = 1000, po.tile_size = 64;
    po.double_records = false;  // a plan for the SIMD kernels
    const FramePlan plan = BuildFramePlan(s, po);
    std::size_t wide = 0;
    for (const TileRun& job : KernelJobs(plan))
      wide += plan.tiles[job.end - 1].x1 - plan.tiles[job.first].x0 > kStagedRowPixels;
    EXPECT_GT(wide, 5u) << s.lights.size() << " lights";
    const OutputSpec spec{po.width, po.height, 3, PixelType::kU8};
    Framebuffer plain(spec), streamed(spec);
    PixelBuffer view = streamed.View();
    view.non_temporal = true;
    std::memset(view.data, 0xCD, streamed.bytes());
    RenderFrame(plan, SimdKernel(HWY_TARGET), plain.View(), nullptr);
    RenderFrame(plan, SimdKernel(HWY_TARGET), view, nullptr);
    ASSERT_EQ(std::memcmp(plain.data(), streamed.data(), plain.bytes()), 0)
        << s.lights.size() << " lights";
  }
}

// The renderer's fills of tiles without ray tests (kernels/trace_tile.h): Kernel::clear and
// Kernel::fill_unlit write exactly their rectangle, every pixel the background or the colour,
// with ordinary stores and with non-temporal ones (runs long enough to stream, starting at
// every alignment to 64 bytes), in 8-bit and float, 3 and 4 channels; and in a non-
// temporal frame with its long runs written by ordinary vector stores (stream_runs false,
// FillPolicy's other way).
void TestFillsWriteExactlyTheirRectangle() {
  ELL_EXPECT_THIS_TARGET();
  PlanOptions po;
  po.width = 64, po.height = 64, po.mode = ShadeMode::kUnlit;
  const FramePlan plan = BuildFramePlan(test::Canonical(), po);
  const FrameConstants& f = plan.frame;
  constexpr int kWidth = 700, kHeight = 5;
  for (const PixelType type : {PixelType::kU8, PixelType::kF32})
    for (const int channels : {3, 4})
      for (const auto& [non_temporal, stream_runs] :
           {std::pair{false, true}, std::pair{true, true}, std::pair{true, false}}) {
        const std::size_t elem = type == PixelType::kU8 ? 1 : sizeof(float);
        const std::size_t pixel_bytes = channels * elem, row_bytes = kWidth * pixel_bytes;
        std::vector<std::uint8_t> storage(kHeight * row_bytes + 64);
        // Rows start at every alignment as x0 moves; the buffer at a 64-byte boundary + 1.
        auto* base = reinterpret_cast<std::uint8_t*>(
            (reinterpret_cast<std::uintptr_t>(storage.data()) + 63) / 64 * 64 + 1);
        PixelBuffer out;
        out.data = base, out.type = type, out.channels = channels;
        out.row_stride = std::ptrdiff_t(kWidth) * channels, out.non_temporal = non_temporal;
        for (int x0 = 0; x0 < 70; x0 += 3)
          for (const int width : {1, 5, 21, 400, 650 - x0}) {
            const int x1 = x0 + width, y0 = 1, y1 = 4;
            const std::uint32_t id = std::uint32_t(x0 % 3);
            for (const bool clear : {false, true}) {
              std::fill(storage.begin(), storage.end(), std::uint8_t(0xCD));
              if (clear)
                SimdKernel(HWY_TARGET).clear(out, x0, x1, y0, y1, stream_runs);
              else
                SimdKernel(HWY_TARGET).fill_unlit(f, out, x0, x1, y0, y1, id, stream_runs);
              std::uint8_t pixel[16] = {};
              if (!clear && type == PixelType::kU8) {
                const std::int32_t rgb = f.unlit_rgb8[id];
                const std::uint8_t p[4] = {std::uint8_t(rgb), std::uint8_t(rgb >> 8),
                                           std::uint8_t(rgb >> 16), 255};
                std::memcpy(pixel, p, 4);
              } else if (!clear) {
                const float p[4] = {f.unlit_f[id].rgb[0], f.unlit_f[id].rgb[1],
                                    f.unlit_f[id].rgb[2], 1.0f};
                std::memcpy(pixel, p, 16);
              }
              std::vector<std::uint8_t> want(kHeight * row_bytes, 0xCD);
              for (int y = y0; y < y1; ++y)
                for (std::size_t b = x0 * pixel_bytes; b < x1 * pixel_bytes; ++b)
                  want[y * row_bytes + b] = pixel[b % pixel_bytes];
              const auto bad = std::mismatch(want.begin(), want.end(), base).first;
              ASSERT_TRUE(bad == want.end())
                  << (clear ? "clear" : "fill") << " x " << x0 << ".." << x1 << ": byte "
                  << (bad - want.begin()) << ", " << channels << " channels, "
                  << (type == PixelType::kU8 ? "8-bit" : "float")
                  << (non_temporal ? ", non-temporal" : "")
                  << (stream_runs ? "" : ", ordinary stores for long runs");
            }
          }
      }
}

// The default formula on every stiff scene (scenes/stiff) against the long-double
// oracle: no hit flip outside the stated precision (near-tangent, near-tie or near-window,
// src/verify/tolerances.h) and at most 1 LSB wherever the winner agrees.
void TestStiffScenes() {
  ELL_EXPECT_THIS_TARGET();
  int scenes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(test::SourceDir() + "/scenes/stiff")) {
    if (entry.path().extension() != ".json") continue;
    ++scenes;
    const Scene scene = LoadScene(entry.path().string());
    const accuracy::OracleFrame& oracle = accuracy::CachedOracle(entry.path().string(), scene);
    PlanOptions po;
    po.width = oracle.width, po.height = oracle.height;
    const FramePlan plan = BuildFramePlan(scene, po);
    const accuracy::ErrorStats e = accuracy::CompareWithOracle(
        accuracy::RenderWithIds(plan, SimdKernel(HWY_TARGET), false), oracle, 3);
    std::printf("  [%s] %s: %lld hit px, flips %lld near-tangent / %lld tie or window / %lld "
                "other, max %d LSB, max rel t error %.2g\n",
                hwy::TargetName(HWY_TARGET), entry.path().filename().c_str(), (long long)e.hits,
                (long long)e.flips_near_tangent, (long long)e.flips_near_tie_or_window,
                (long long)e.flips_other, e.max_lsb, e.max_rel_t);
    EXPECT_EQ(e.flips_other, 0) << entry.path() << " pixel " << e.worst_x << "," << e.worst_y;
    EXPECT_LE(e.max_lsb, tolerance::kMaxLsb) << entry.path() << " pixel " << e.worst_x << ","
                                             << e.worst_y;
    EXPECT_GT(e.hits, 0) << entry.path();
  }
  EXPECT_GE(scenes, 11);
}

}  // namespace ell::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ell {
HWY_BEFORE_TEST(TraceTileTest);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestCanonical);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestRandomScenes);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestLightCounts);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestApproxRsqrtErrorBound);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestQuantizeIsTheScalarLevel);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestLightStraightBehindAHit);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestRsqrtModes);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestRowWidthsAroundLanes);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestWritesOnlyItsTile);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestEdgeCases);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestFloatOutputMatchesScalar);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestCulledEqualsBruteForce);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestWorkloadsCulledEqualBruteForce);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestListsLongerThanAScanBlock);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestTiesGoToTheLowerSceneIndex);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestMissedLanesReadOnlyWinners);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestUnlitCoverageWithoutRoots);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestCoveredTilesFillTheirColour);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestLoneEdgeTilesAreThePairLoops);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestOneLightDotsMatchVectors);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestFillsWriteExactlyTheirRectangle);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestStagedRowsStreamTheSameBytes);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestNearlyCoincidentSurfaces);
HWY_EXPORT_AND_TEST_P(TraceTileTest, TestStiffScenes);
}  // namespace ell
#endif
