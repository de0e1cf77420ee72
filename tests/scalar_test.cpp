// The reference path against closed-form answers (docs/contract.md "Visibility", "Colour"),
// in float and in double.
#include "kernels/scalar.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/test_util.h"

namespace ell {
namespace {

template <class T>
class ScalarTest : public testing::Test {};
using Types = testing::Types<float, double>;
TYPED_TEST_SUITE(ScalarTest, Types);

Scene Spheres(std::initializer_list<std::pair<glm::dvec3, glm::dvec3>> list) {
  Scene s;
  for (const auto& [centre, axes] : list) s.ellipsoids.Add(centre, axes, Material{});
  return s;
}

FramePlan Plan(const Scene& s, int w = 64, int h = 64) {
  PlanOptions o;
  o.width = w, o.height = h;
  return BuildFramePlan(s, o);
}

template <class T>
scalar::RayHit<T> Trace(const FramePlan& p, const glm::dvec3& dir) {
  return scalar::TraceRay(p.frame, scalar::Vec3<T>(dir), p.candidates.data(),
                          p.candidates.size());
}

// An on-axis sphere of radius r at distance L from the eye covers, on the window at distance
// 0.5, a disc of radius 0.5 r / sqrt(L^2 - r^2). Pixel centres inside hit, outside miss.
TYPED_TEST(ScalarTest, OnAxisSphereCoversItsClosedFormDisc) {
  using T = TypeParam;
  const double r = 0.2, L = 1.0;
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, 0.5}, {r, r, r}}}), 257, 257);
  const double rho = 0.5 * r / std::sqrt(L * L - r * r);
  int inside = 0;
  for (int j = 0; j < 257; ++j)
    for (int i = 0; i < 257; ++i) {
      const double x = (i + 0.5) / 257 - 0.5, y = (j + 0.5) / 257 - 0.5;
      const double dist = std::hypot(x, y);
      if (std::abs(dist - rho) < 1e-5) continue;  // within float precision of the silhouette
      const auto hit = Trace<T>(p, scalar::PixelDirection<double>(p.frame, i, j));
      ASSERT_EQ(hit.hit(), dist < rho) << "pixel " << i << "," << j;
      inside += hit.hit();
    }
  // Area check: pixel count of the disc, within its perimeter.
  const double area = M_PI * rho * rho * 257 * 257;
  EXPECT_NEAR(inside, area, 2 * M_PI * rho * 257);
}

// Window plane z = 0 cuts the sphere: the near root lies before the window, so the far
// root (the inside surface) is seen, and its normal faces the eye.
TYPED_TEST(ScalarTest, WindowCutEllipsoidShowsItsInside) {
  using T = TypeParam;
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, 0.0}, {0.25, 0.25, 0.25}}}));
  const auto hit = Trace<T>(p, {0, 0, 0.5});  // through the window centre
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 1.5, 1e-6);  // z = -0.5 + 0.5 t = 0.25
  // Inside surface lit head-on: N flipped to (0,0,-1), L and V along -z as well.
  const auto rgb = scalar::ShadeLit<T>(p.frame, {0, 0, 0.5}, hit);
  // Material{} has zero reflectances: black; use the canonical material instead.
  EXPECT_EQ(rgb, scalar::Vec3<T>(0));
  Scene lit = Spheres({{{0.5, 0.5, 0.0}, {0.25, 0.25, 0.25}}});
  lit.ellipsoids.material[0] = {{0.1, 0.1, 0.1}, {0.5, 0.25, 0}, {0.25, 0.25, 0.25}, 3};
  const FramePlan q = Plan(lit);
  const auto c = scalar::ShadeLit<T>(q.frame, {0, 0, 0.5}, Trace<T>(q, {0, 0, 0.5}));
  EXPECT_NEAR(c.x, 0.1 + 0.5 + 0.25, 1e-6);
  EXPECT_NEAR(c.y, 0.1 + 0.25 + 0.25, 1e-6);
  EXPECT_NEAR(c.z, 0.1 + 0.0 + 0.25, 1e-6);
}

// The eye inside an ellipsoid: one root behind the eye, one ahead; the ahead one is seen.
TYPED_TEST(ScalarTest, EyeInsideSeesTheFarWall) {
  using T = TypeParam;
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, -0.5}, {2, 2, 2}}}));
  const auto hit = Trace<T>(p, {0, 0, 0.5});
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 4.0, 1e-5);
}

// Exactly tangent (every value a power of two, so the discriminant is exactly 0): hits.
TYPED_TEST(ScalarTest, TangentRayHits) {
  using T = TypeParam;
  const FramePlan p = Plan(Spheres({{{0.75, 0.5, 0.5}, {0.25, 0.25, 0.25}}}));
  const auto hit = Trace<T>(p, {0, 0, 0.5});  // the ray x = 0.5 touches x = 0.75 - 0.25
  ASSERT_TRUE(hit.hit());
  EXPECT_EQ(hit.t, T(2));
  // Nudged outward by a hair it misses.
  EXPECT_FALSE(Trace<T>(p, {-1e-3, 0, 0.5}).hit());
}

TYPED_TEST(ScalarTest, EqualDepthGoesToLowerIndex) {
  using T = TypeParam;
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, 0.5}, {0.1, 0.2, 0.1}},
                                    {{0.5, 0.5, 0.5}, {0.2, 0.1, 0.1}}}));
  EXPECT_EQ(Trace<T>(p, {0, 0, 0.5}).id, 0);
  // Whatever order the candidates come in.
  const std::uint32_t reversed[] = {1, 0};
  EXPECT_EQ(scalar::TraceRay(p.frame, scalar::Vec3<T>(0, 0, 0.5), reversed, 2).id, 0);
}

TYPED_TEST(ScalarTest, ClosestHitWins) {
  using T = TypeParam;
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, 0.9}, {0.1, 0.1, 0.1}},
                                    {{0.5, 0.5, 0.5}, {0.1, 0.1, 0.1}}}));
  const auto hit = Trace<T>(p, {0, 0, 0.5});
  EXPECT_EQ(hit.id, 1);
  EXPECT_NEAR(hit.t, 1.8, 1e-6);
}

// Behind the eye, or between the eye and the window (t < 1): not drawn.
TYPED_TEST(ScalarTest, BehindTheEyeOrTheScreenIsNotDrawn) {
  using T = TypeParam;
  EXPECT_FALSE(Trace<T>(Plan(Spheres({{{0.5, 0.5, -2}, {0.3, 0.3, 0.3}}})), {0, 0, 0.5}).hit());
  EXPECT_FALSE(
      Trace<T>(Plan(Spheres({{{0.5, 0.5, -0.25}, {0.1, 0.1, 0.1}}})), {0, 0, 0.5}).hit());
}

TYPED_TEST(ScalarTest, EllipsoidStraddlingTheEyePlaneShowsOnlyWhatIsBeyondTheWindow) {
  using T = TypeParam;
  // Sphere centred between eye and window reaching past it: z in [-0.75, 0.25].
  const FramePlan p = Plan(Spheres({{{0.5, 0.5, -0.25}, {0.5, 0.5, 0.5}}}));
  const auto hit = Trace<T>(p, {0, 0, 0.5});
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.t, 1.5, 1e-6);
}

// Hand-computed canonical pixel: the ray through the window centre hits the yellow
// ellipsoid head-on at S = (0.5, 0.5, 0.4): N = V = L = H = (0,0,-1), so
// colour = ka + kd + ks = (1.0, 1.0, 0.4) -> (255, 255, 102); unlit = kd -> (153, 153, 0).
TEST(Scalar, CanonicalCentrePixelByHand) {
  const Scene s = test::Canonical();
  for (auto mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    test::RenderSettings rs;
    rs.width = rs.height = 511;  // odd: pixel 255 is centred on (0.5, 0.5)
    rs.mode = mode;
    const auto px = test::Render8(s, rs);
    const std::size_t at = (255 * 511 + 255) * 3;
    if (mode == ShadeMode::kLit) {
      EXPECT_EQ(px[at], 255);
      EXPECT_EQ(px[at + 1], 255);
      EXPECT_EQ(px[at + 2], 102);
    } else {
      EXPECT_EQ(px[at], 153);
      EXPECT_EQ(px[at + 1], 153);
      EXPECT_EQ(px[at + 2], 0);
    }
  }
}

// Diffuse term by hand: the centre ray hits the sphere at (0.5, 0.5, 0.25) with
// N = (0,0,-1); a light along (1, 0, -1) from there gives N.L = cos 45 degrees.
TEST(Scalar, DiffuseTermFollowsTheCosine) {
  Scene s = Spheres({{{0.5, 0.5, 0.5}, {0.25, 0.25, 0.25}}});
  s.ellipsoids.material[0] = {{0, 0, 0}, {1, 1, 1}, {0, 0, 0}, 1};
  s.lights = {PointLight{{0.5 + 100, 0.5, 0.25 - 100}, {0, 0, 0}, {1, 1, 1}, {0, 0, 0}}};
  const FramePlan p = Plan(s);
  const auto hit = Trace<double>(p, {0, 0, 0.5});
  const auto c = scalar::ShadeLit<double>(p.frame, {0, 0, 0.5}, hit);
  EXPECT_NEAR(c.x, std::sqrt(0.5), 1e-12);
}

double SpecularOnly(const glm::dvec3& light_position, double n) {
  Scene s = Spheres({{{0.5, 0.5, 0.5}, {0.25, 0.25, 0.25}}});
  s.ellipsoids.material[0] = {{0, 0, 0}, {0, 0, 0}, {0.5, 0.5, 0.5}, n};
  s.lights = {PointLight{light_position, {0, 0, 0}, {0, 0, 0}, {1, 1, 1}}};
  const FramePlan p = Plan(s);
  return scalar::ShadeLit<double>(p.frame, {0, 0, 0.5}, Trace<double>(p, {0, 0, 0.5})).x;
}

// x^0 = 1: with n = 0 the specular term is Ks Ls whatever N.H is (the light here sits
// behind the surface, where the diffuse term is 0 and N.H is small).
TEST(Scalar, ZeroExponentMakesSpecularOne) {
  EXPECT_DOUBLE_EQ(SpecularOnly({0.5, 3, 10}, 0), 0.5);
  EXPECT_LT(SpecularOnly({0.5, 3, 10}, 5), 0.01);
}

// L + V = 0 (light straight behind the hit, seen from the eye): no specular term at all.
TEST(Scalar, OppositeLightAndViewGiveNoSpecular) {
  EXPECT_EQ(SpecularOnly({0.5, 0.5, 10}, 0), 0.0);
}

TEST(Scalar, NoLightsLeaveHitsBlack) {
  Scene s = test::Canonical();
  s.lights.clear();
  test::RenderSettings rs;
  rs.alpha = true;
  const auto px = test::Render8(s, rs);
  int covered = 0;
  for (std::size_t k = 0; k < px.size(); k += 4) {
    ASSERT_EQ(px[k] | px[k + 1] | px[k + 2], 0);
    covered += px[k + 3] == 255;
  }
  EXPECT_GT(covered, 0);
}

TEST(Quantize, HalvesRoundUpAndValuesClamp) {
  EXPECT_EQ(QuantizeUnorm8(0.5 / 255), 1);
  EXPECT_EQ(QuantizeUnorm8(0.4999 / 255), 0);
  EXPECT_EQ(QuantizeUnorm8(0.6), 153);
  EXPECT_EQ(QuantizeUnorm8(1.5), 255);
  EXPECT_EQ(QuantizeUnorm8(-1.0), 0);
  EXPECT_EQ(QuantizeUnorm8(std::nan("")), 0);
}

}  // namespace
}  // namespace ell
