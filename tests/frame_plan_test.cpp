#include "src/plan/frame_plan.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <tuple>

#include <glm/geometric.hpp>

#include "kernels/trace_tile.h"
#include "src/plan/plan_vectors.h"
#include "src/plan/tile_sort.h"
#include "src/scene/random_scene.h"
#include "tests/test_util.h"

namespace ell {
namespace {

std::size_t ExpectListsLeaveOutOnlyMissedTiles(const FramePlan& full, const FramePlan& lean);

glm::dvec3 RayPoint(const FramePlan& p, int i, int j) {
  return p.frame.eye + p.frame.dir00 + double(i) * p.frame.dir_dx + double(j) * p.frame.dir_dy;
}

void ExpectNear(const glm::dvec3& a, const glm::dvec3& b, double eps = 1e-14) {
  EXPECT_NEAR(a.x, b.x, eps);
  EXPECT_NEAR(a.y, b.y, eps);
  EXPECT_NEAR(a.z, b.z, eps);
}

FramePlan Plan(const Scene& s, int w, int h) {
  PlanOptions o;
  o.width = w, o.height = h;
  return BuildFramePlan(s, o);
}

// docs/contract.md: with the default camera and W = H the pixel -> world mapping is the identity.
TEST(FramePlan, DefaultSquareMappingIsIdentity) {
  const FramePlan p = Plan(Scene{}, 512, 512);
  EXPECT_EQ(p.view.right, glm::dvec3(1, 0, 0));
  EXPECT_EQ(p.view.down, glm::dvec3(0, 1, 0));
  for (int j : {0, 1, 255, 511})
    for (int i : {0, 17, 256, 511})
      ExpectNear(RayPoint(p, i, j), {(i + 0.5) / 512, (j + 0.5) / 512, 0.0});
  // The window is at t = 1: D = P - E.
  ExpectNear(p.frame.dir00, glm::dvec3(0.5 / 512, 0.5 / 512, 0) - p.frame.eye);
}

// Non-square frames keep square pixels and a window of 1 unit along the shorter side.
TEST(FramePlan, WideFrameWindowIsAspectByOne) {
  const FramePlan p = Plan(Scene{}, 200, 100);
  EXPECT_DOUBLE_EQ(p.view.window_width, 2.0);
  EXPECT_DOUBLE_EQ(p.view.window_height, 1.0);
  EXPECT_DOUBLE_EQ(glm::length(p.frame.dir_dx), glm::length(p.frame.dir_dy));
  ExpectNear(RayPoint(p, 0, 0), {0.5 - 1.0 + 0.5 / 100, 0.5 / 100, 0.0});
  ExpectNear(RayPoint(p, 199, 99), {0.5 + 1.0 - 0.5 / 100, 1.0 - 0.5 / 100, 0.0});
}

TEST(FramePlan, TallFrameWindowIsOneByAspect) {
  const FramePlan p = Plan(Scene{}, 100, 300);
  EXPECT_DOUBLE_EQ(p.view.window_width, 1.0);
  EXPECT_DOUBLE_EQ(p.view.window_height, 3.0);
  ExpectNear(RayPoint(p, 0, 0), {0.5 / 100, 0.5 - 1.5 + 0.5 / 100, 0.0});
}

TEST(FramePlan, WindowSizesGivenAreUsedAsGiven) {
  Scene s;
  s.camera.window_width = 2.0;
  s.camera.window_height = 0.5;
  const FramePlan p = Plan(s, 100, 100);  // non-square pixels on purpose
  EXPECT_DOUBLE_EQ(p.view.window_width, 2.0);
  EXPECT_DOUBLE_EQ(p.view.window_height, 0.5);
  Scene one;
  one.camera.window_height = 2.0;
  const FramePlan q = Plan(one, 300, 100);
  EXPECT_DOUBLE_EQ(q.view.window_width, 6.0);
}

// A turned camera: basis as glm::lookAt builds it, lookat a direction.
TEST(FramePlan, CustomCameraBasis) {
  Scene s;
  s.camera.eye = {3, 4, 5};
  s.camera.lookat = {2, 0, 0};  // a direction, not a point
  s.camera.up = {0, 0, 1};
  s.camera.window_distance = 2;
  const FramePlan p = Plan(s, 64, 64);
  ExpectNear(p.view.right, {0, -1, 0});
  ExpectNear(p.view.down, {0, 0, -1});
  // Centre of the frame: eye + 2 * look.
  const glm::dvec3 centre = 0.5 * (RayPoint(p, 31, 31) + RayPoint(p, 32, 32));
  ExpectNear(centre, {5, 4, 5});
}

// RsqrtTolerance solves e diffuse + ((1 + e)^(2n) - 1) specular = half a level / 255.
TEST(FramePlan, RsqrtToleranceSolvesItsBound) {
  const double budget = kApproxRsqrtBudgetLevels / 255.0;
  const auto error = [](double e, double diffuse, double specular, double n) {
    return e * diffuse + (std::pow(1.0 + e, 2.0 * n) - 1.0) * specular;
  };
  for (const auto& [diffuse, specular, n] :
       {std::tuple{0.6, 0.3, 9.0}, {1.0, 1.0, 1.0}, {0.2, 0.9, 200.0}, {2.0, 0.0, 50.0}}) {
    const double e = RsqrtTolerance(diffuse, specular, n);
    EXPECT_LE(error(e, diffuse, specular, n), budget * (1 + 1e-12)) << diffuse << " " << n;
    EXPECT_GT(error(e * 1.0001, diffuse, specular, n), budget) << diffuse << " " << n;
  }
  EXPECT_NEAR(RsqrtTolerance(0.6, 0.3, 9.0), 3.26e-4, 0.01e-4);  // the canonical scene
  EXPECT_DOUBLE_EQ(RsqrtTolerance(0.5, 0.0, 1e6), budget / 0.5);  // no specular: n is moot
  EXPECT_EQ(RsqrtTolerance(0.0, 0.0, 0.0), 1.0);                  // nothing to move
  EXPECT_LT(RsqrtTolerance(0.0, 1.0, 1e9), 1e-12);                 // no overflow to 1
}

// A lit plan's tolerance takes the scene's largest diffuse and specular terms (material
// times the lights' sums, per channel) and the largest exponent among materials with a
// specular term; an unlit plan has none.
TEST(FramePlan, RsqrtToleranceFollowsMaterialsAndLights) {
  PlanOptions po;
  po.width = po.height = 16;
  Scene s = test::Canonical();
  EXPECT_DOUBLE_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance, RsqrtTolerance(0.6, 0.3, 9.0));
  // An exponent without a specular term does not count, nor does a specular term in a
  // channel the lights leave dark.
  s.ellipsoids.Add({0.5, 0.5, 5.0}, {0.1, 0.1, 0.1},
                   Material{{0.1, 0.1, 0.1}, {0.2, 0.2, 0.2}, {0.0, 0.0, 0.0}, 5000.0});
  s.ellipsoids.Add({0.2, 0.5, 5.0}, {0.1, 0.1, 0.1},
                   Material{{0.1, 0.1, 0.1}, {0.2, 0.2, 0.2}, {0.0, 0.0, 0.9}, 4000.0});
  s.lights.at(0).specular = {1.0, 1.0, 0.0};
  EXPECT_DOUBLE_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance, RsqrtTolerance(0.6, 0.3, 9.0));
  // Two lights: their sums.
  s.lights.push_back({{0.0, 0.0, -1.0}, {0.0, 0.0, 0.0}, {0.5, 0.5, 0.5}, {0.5, 0.5, 0.5}});
  EXPECT_DOUBLE_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance,
                   RsqrtTolerance(0.9, 0.45, 4000.0));
  po.mode = ShadeMode::kUnlit;
  EXPECT_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance, 0.0);
}

// RsqrtToleranceAll solves (2e + e^2) diffuse + n (1 + D)^(n - 1) D specular = half a level
// / 255, D = (4e / h)(1 + e)^2 + 2e + e^2, h = sqrt(2 + 2 cos_min), and refuses what it
// cannot bound.
TEST(FramePlan, RsqrtToleranceAllSolvesItsBound) {
  const double budget = kApproxRsqrtBudgetLevels / 255.0;
  const auto error = [](double e, double diffuse, double specular, double n, double cos_min) {
    const double moved = 4.0 * e / std::sqrt(2.0 + 2.0 * cos_min) * std::pow(1.0 + e, 2.0) +
                         2.0 * e + e * e;
    return (2.0 * e + e * e) * diffuse +
           (n >= 1.0 ? n * std::pow(1.0 + moved, n - 1.0) * moved : 0.0) * specular;
  };
  for (const auto& [diffuse, specular, n, cos_min] :
       {std::tuple{0.6, 0.3, 9.0, 1.0 / 3.0}, {1.0, 1.0, 1.0, 0.01}, {0.2, 0.9, 200.0, 0.9},
        {2.0, 0.0, 50.0, 0.5}}) {
    const double e = RsqrtToleranceAll(diffuse, specular, n, n, cos_min);
    EXPECT_LE(error(e, diffuse, specular, n, cos_min), budget * (1 + 1e-12)) << diffuse;
    EXPECT_GT(error(e * 1.0001, diffuse, specular, n, cos_min), budget) << diffuse;
    EXPECT_LE(e, RsqrtTolerance(diffuse, specular, n)) << diffuse;
  }
  // The canonical scene (cos_min 1/3, ShadeExtremes::AddGeometry): 1.48e-4, within AVX-512's
  // 2^-14 = 6.1e-5 and not SSE's or AVX2's 1.5 * 2^-12 = 3.66e-4.
  EXPECT_NEAR(RsqrtToleranceAll(0.6, 0.3, 9.0, 5.0, 1.0 / 3.0), 1.48e-4, 0.01e-4);
  EXPECT_EQ(RsqrtToleranceAll(0.6, 0.3, 9.0, 5.0, 0.0), 0.0);   // no bound on |H|
  EXPECT_EQ(RsqrtToleranceAll(0.6, 0.3, 9.0, 0.5, 0.5), 0.0);   // x^0.5: no slope at 0
  EXPECT_GT(RsqrtToleranceAll(0.6, 0.0, 9.0, 0.5, 0.5), 0.0);   // ... unless no specular
  EXPECT_DOUBLE_EQ(RsqrtToleranceAll(0.5, 0.3, 0.0, HUGE_VAL, 0.5),  // x^0 = 1 moves nothing
                   RsqrtToleranceAll(0.5, 0.0, 0.0, HUGE_VAL, 0.5));
}

// The bound RsqrtToleranceAll solves against the shading it covers: at random points S
// outside the ball whose diameter is the eye-to-light segment, with random unit normals,
// N.L and N.H formed as the kernels form them (L / |L| and V / |V|, their sum, its length)
// with each of 1 / |N|, 1 / |H|, 1 / |L|, 1 / |D| off by a factor 1 +- e (every sign
// combination) move by at most 2e + e^2 and, raised to n, by at most n (1 + D)^(n - 1) D,
// h from the plan's bound on the angle (ShadeExtremes::AddGeometry for a point at S). The
// bound is loose by about half; without its direction term 4e / h it fails here (N.H moves
// by up to 1.12 times 2e + e^2). The one light's dot products (one_light_dots) take |H|^2
// as 2 + 2 (L.V)(1 + e_L)(1 + e_V), their own term in the bound.
TEST(FramePlan, RsqrtToleranceAllBoundsTheShading) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const auto unit = [&] {
    glm::dvec3 v;
    do v = {uniform(rng), uniform(rng), uniform(rng)};
    while (glm::dot(v, v) > 1.0 || glm::dot(v, v) < 1e-6);
    return glm::normalize(v);
  };
  const double e = 1e-3;
  for (const bool dots : {false, true})
  for (double n : {1.0, 9.0}) {
    double worst_diffuse = 0.0, worst_specular = 0.0;  // moved / bound
    for (int trial = 0; trial < 20000; ++trial) {
      const glm::dvec3 eye(0.0), light = 2.0 * unit();
      const ThalesBall ball = ThalesBall::Between(eye, light);
      // Outside the ball, most often just outside (where |H| is smallest).
      const double beyond = std::pow(std::abs(uniform(rng)), 4.0) * 3.0 + 1e-6;
      const glm::dvec3 s = ball.centre + ball.radius * (1.0 + beyond) * unit();
      ShadeExtremes at_s;
      at_s.AddGeometry({s, glm::dvec3(0.0)}, &ball, 1);
      ASSERT_GT(at_s.cos_min, 0.0);
      const double h = std::sqrt(2.0 + 2.0 * at_s.cos_min);
      double moved = 4.0 * e / h * (1.0 + e) * (1.0 + e) + 2.0 * e + e * e;
      if (dots) moved += (2.0 * e + e * e) * (1.0 + moved);
      const double power_bound = n * std::pow(1.0 + moved, n - 1.0) * moved;
      const glm::dvec3 normal = unit();
      const glm::dvec3 l = glm::normalize(light - s), v = glm::normalize(eye - s);
      const double n_dot_l = std::max(0.0, glm::dot(normal, l));
      const double n_dot_h = std::max(0.0, glm::dot(normal, glm::normalize(l + v)));
      for (int signs = 0; signs < 16; ++signs) {
        const auto off = [&](int k) { return 1.0 + ((signs >> k) & 1 ? e : -e); };
        const glm::dvec3 lt = l * off(0), vt = v * off(1), ht = lt + vt;
        const double nl = std::max(0.0, glm::dot(normal, lt) * off(2));
        const double h_len = dots ? std::sqrt(2.0 + 2.0 * glm::dot(l, v) * off(0) * off(1))
                                  : glm::length(ht);
        const double nh = std::max(0.0, glm::dot(normal, ht) / h_len * off(3) * off(2));
        worst_diffuse = std::max(worst_diffuse, std::abs(nl - n_dot_l) / (2.0 * e + e * e));
        worst_specular = std::max(
            worst_specular, std::abs(std::pow(nh, n) - std::pow(n_dot_h, n)) / power_bound);
      }
    }
    std::printf("n %g%s: worst moved / bound: N.L %.3f, N.H^n %.3f\n", n,
                dots ? " (one light's dot products)" : "", worst_diffuse, worst_specular);
    EXPECT_LE(worst_diffuse, 1.0 + 1e-9);  // reached: both factors 1 + e at N = L
    EXPECT_LE(worst_specular, 1.0) << n;
    EXPECT_GT(worst_specular, 0.3) << n;  // the bound is not vacuous here
  }
}

// A lit plan bounds the angle between the eye and each light at every point of every
// ellipsoid (its bounding ball against the light's Thales ball), or gives up (0).
TEST(FramePlan, RsqrtToleranceAllFollowsLightsAndGeometry) {
  PlanOptions po;
  po.width = po.height = 16;
  Scene s = test::Canonical();
  // The light (0.5, 0.5, -2) and the eye (0.5, 0.5, -0.5): the ball centred at z = -1.25,
  // radius 0.75; the nearest ellipsoid, centre (0.5, 0.5, 0.5), reach 0.25: q = 1.5,
  // cos >= (1.5 - 0.75) / (1.5 + 0.75) = 1/3.
  // With one light, less the dot products' extra error in 1/|L| (OneLightF).
  EXPECT_DOUBLE_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance_all,
                   RsqrtToleranceAll(0.6, 0.3, 9.0, 5.0, 1.0 / 3.0, true) - kOneLightRsqrtError);
  EXPECT_TRUE(BuildFramePlan(s, po).frame.h_bounded);  // cos >= 1/3 > 0: |H|^2 >= 2
  // A light among the ellipsoids: some hit may see it nearly opposite the eye.
  s.lights.push_back({{0.5, 0.5, 1.2}, {0.0, 0.0, 0.0}, {0.1, 0.1, 0.1}, {0.1, 0.1, 0.1}});
  EXPECT_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance_all, 0.0);
  EXPECT_GT(BuildFramePlan(s, po).frame.rsqrt_tolerance, 0.0);
  EXPECT_FALSE(BuildFramePlan(s, po).frame.h_bounded);
  po.mode = ShadeMode::kUnlit;
  EXPECT_EQ(BuildFramePlan(s, po).frame.rsqrt_tolerance_all, 0.0);
  EXPECT_FALSE(BuildFramePlan(test::Canonical(), po).frame.h_bounded);  // no shading
}

// A seed gives one scene whatever compiler built the program: each ellipsoid takes twelve
// draws of std::mt19937 (a sequence the standard fixes) in one order, its centre's z, y, x
// first (a constructor's arguments, evaluated right to left by GCC and left to right by
// clang, had made the scenes differ). In the unit box a centre is its draws exactly.
TEST(RandomScene, DrawsInOneOrderWhateverTheCompiler) {
  const std::uint32_t seed = 1;
  const Scene s = RandomScene(seed, 3);
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < 3; ++i) {
    double u[12];
    for (double& x : u) x = double(rng() >> 8) / 16777216.0;
    EXPECT_EQ(s.ellipsoids.Centre(i), glm::dvec3(u[2], u[1], u[0])) << i;
    const RandomSceneOptions o;
    const auto radius = [&](double v) {
      return o.min_radius * std::exp(std::log(o.max_radius / o.min_radius) * v);
    };
    EXPECT_EQ(s.ellipsoids.Axes(i), glm::dvec3(radius(u[5]), radius(u[4]), radius(u[3]))) << i;
    EXPECT_EQ(s.ellipsoids.material[i].diffuse, glm::dvec3(u[7], u[8], u[9])) << i;
    EXPECT_EQ(s.ellipsoids.material[i].n, std::floor(1.0 + 30.0 * u[11])) << i;
  }
}

// The workload families are what their names say, and a seed gives one scene: deep overlap
// is thin discs facing the eye that cover most of the view at their depth, one per depth
// step; needles are 0.6 long and 0.002 thick along x or y; the cluster sits in a box 0.16
// across. uniform is the benchmarks' RandomUnitBox.
TEST(RandomScene, WorkloadFamilies) {
  const std::size_t n = 500;
  const Scene deep = WorkloadScene(SceneFamily::kDeepOverlap, 1, n);
  ASSERT_EQ(deep.ellipsoids.size(), n);
  std::vector<double> depths;
  bool shuffled = false;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 c = deep.ellipsoids.Centre(i), a = deep.ellipsoids.Axes(i);
    const double distance = c.z + 0.5;  // from the default eye, whose view's half-width it is
    EXPECT_EQ(a.x, a.y);
    EXPECT_GE(a.x, 0.8 * distance);
    EXPECT_LT(a.z, 0.01 * a.x);
    if (i > 0 && c.z < depths.back()) shuffled = true;
    depths.push_back(c.z);
  }
  EXPECT_TRUE(shuffled);
  std::sort(depths.begin(), depths.end());
  for (std::size_t i = 1; i < n; ++i) EXPECT_GT(depths[i], depths[i - 1]);

  const Scene needles = WorkloadScene(SceneFamily::kNeedles, 1, n);
  std::size_t along_x = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 a = needles.ellipsoids.Axes(i);
    EXPECT_TRUE(a == glm::dvec3(0.3, 0.001, 0.001) || a == glm::dvec3(0.001, 0.3, 0.001));
    along_x += a.x > a.y;
  }
  EXPECT_GT(along_x, n / 4);
  EXPECT_LT(along_x, 3 * n / 4);

  const Scene cluster = WorkloadScene(SceneFamily::kClustered, 1, n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 c = cluster.ellipsoids.Centre(i);
    EXPECT_TRUE(c.x >= 0.42 && c.x <= 0.58 && c.y >= 0.42 && c.y <= 0.58) << i;
  }

  const Scene again = WorkloadScene(SceneFamily::kNeedles, 1, n);
  for (std::size_t i = 0; i < n; ++i)
    EXPECT_EQ(again.ellipsoids.Centre(i), needles.ellipsoids.Centre(i)) << i;
  RandomSceneOptions o;
  o.min_radius = 0.6 / std::sqrt(double(n)) / 3, o.max_radius = 0.6 / std::sqrt(double(n)) * 2;
  const Scene uniform = WorkloadScene(SceneFamily::kUniform, 3, n), random = RandomScene(3, n, o);
  for (std::size_t i = 0; i < n; ++i)
    EXPECT_EQ(uniform.ellipsoids.Axes(i), random.ellipsoids.Axes(i)) << i;
  EXPECT_THROW(ParseSceneFamily("nope"), std::invalid_argument);
  EXPECT_EQ(ParseSceneFamily("deep"), SceneFamily::kDeepOverlap);
}

// The plan's SIMD bound (FillRecords, per light and lane) is ShadeExtremes::AddGeometry's
// over every ellipsoid: a random scene whose count is no multiple of any vector size, with
// a second light behind the eye (a bound) or among the ellipsoids (none).
TEST(FramePlan, RsqrtToleranceAllIsTheOneEllipsoidBoundOverTheScene) {
  for (const glm::dvec3 second : {glm::dvec3(0.2, 0.9, -3.0), glm::dvec3(0.5, 0.5, 0.4)}) {
    Scene s = RandomScene(7, 1003);
    s.lights.push_back({second, {0.0, 0.0, 0.0}, {0.3, 0.3, 0.3}, {0.2, 0.2, 0.2}});
    PlanOptions po;
    po.width = po.height = 64, po.mode = ShadeMode::kLit;
    ShadeExtremes x;
    glm::dvec3 diffuse_light(0.0), specular_light(0.0);
    std::vector<ThalesBall> balls;
    for (const PointLight& l : s.lights) {
      diffuse_light += l.diffuse, specular_light += l.specular;
      balls.push_back(ThalesBall::Between(s.camera.eye, l.position));
    }
    for (std::size_t i = 0; i < s.ellipsoids.size(); ++i) {
      x.Add(s.ellipsoids.material[i], diffuse_light, specular_light);
      x.AddGeometry(s.ellipsoids.geometry[i], balls.data(), balls.size());
    }
    const double expected = RsqrtToleranceAll(x.diffuse, x.specular, x.n, x.n_min, x.cos_min);
    std::printf("second light (%g, %g, %g): cos_min %.6g, tolerance %.6g\n", second.x, second.y,
                second.z, x.cos_min, expected);
    EXPECT_NEAR(BuildFramePlan(s, po).frame.rsqrt_tolerance_all, expected, 1e-9 * expected);
  }
}

// The one light's factors (OneLightF) per plan number: P / A^2 and (o' / A).P as formed in
// double, NaN-marked exactly where OneLightRatio exceeds kOneLightRatio or kappa (max |o'_k|)
// exceeds kOneLightKappa (a random scene and ellipsoids near the light, behind the eye and
// around it); none with two lights, unlit or for the direction formulas. The canonical
// scene's ratios are about 1.2 and its kappas 10: all three use them.
TEST(FramePlan, OneLightFactorsWhereTheLightIsFarEnough) {
  Scene s = RandomScene(11, 1003);
  const Material m{{0.1, 0.1, 0.1}, {0.5, 0.5, 0.5}, {0.3, 0.3, 0.3}, 7};
  const glm::dvec3 light = s.lights.at(0).position;
  s.ellipsoids.Add(light + glm::dvec3(0.3, 0.0, 0.0), {0.1, 0.1, 0.1}, m);  // ratio ~ 19
  s.ellipsoids.Add(light + glm::dvec3(0.0, 0.0, 0.05), {0.1, 0.1, 0.1}, m);  // holds the light
  s.ellipsoids.Add(s.camera.eye, {3.0, 2.5, 4.0}, m);                        // the eye too
  s.ellipsoids.Add({0.5, 0.5, -3.0}, {0.4, 0.4, 0.4}, m);                    // behind the eye
  PlanOptions po;
  po.width = po.height = 64;
  const FramePlan plan = BuildFramePlan(s, po);
  const FrameConstants& f = plan.frame;
  ASSERT_EQ(f.one_light_f.size(), s.ellipsoids.size());
  const glm::dvec3 p = light - s.camera.eye;
  std::size_t usable = 0;
  for (std::size_t k = 0; k < f.count(); ++k) {
    const std::size_t i = f.bounds[k].index;
    const EllipsoidGeometry& g = s.ellipsoids.geometry[i];
    const double ratio = OneLightRatio(g, s.camera.eye, light);
    const glm::dvec3 inv = 1.0 / g.axes, o = (s.camera.eye - g.centre) * inv;
    const double kappa = std::max({std::abs(o.x), std::abs(o.y), std::abs(o.z)});
    const OneLightF* r = OneLightFor(f, k);
    // (An ellipsoid routed to the offset normal, whose kappa record is infinite, forms no
    // dot products: ChooseRoute.)
    const bool offset_normal = std::isinf(f.shade_geom_f[k].kappa);
    ASSERT_EQ(r != nullptr, ratio <= kOneLightRatio && kappa <= kOneLightKappa && !offset_normal)
        << "ellipsoid " << i << ", ratio " << ratio << ", kappa " << kappa;
    if (!r) continue;
    ++usable;
    for (int a = 0; a < 3; ++a)
      EXPECT_FLOAT_EQ(r->p_inv2[a], float(p[a] * inv[a] * inv[a])) << "ellipsoid " << i;
    EXPECT_FLOAT_EQ(r->oi_p, float(glm::dot(o * inv, p))) << "ellipsoid " << i;
  }
  EXPECT_GT(usable, 300u);  // of 1007: the rest small (kappa) or the four added
  EXPECT_LE(usable, s.ellipsoids.size() - 4);
  EXPECT_EQ(OneLightCount(f), usable);

  const FramePlan canonical = BuildFramePlan(test::Canonical(), po);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NE(OneLightFor(canonical.frame, k), nullptr);
  Scene two = test::Canonical();
  two.lights.push_back({{0.2, 0.9, -3.0}, {0.0, 0.0, 0.0}, {0.3, 0.3, 0.3}, {0.2, 0.2, 0.2}});
  EXPECT_TRUE(BuildFramePlan(two, po).frame.one_light_f.empty());
  PlanOptions unlit = po, lagrange = po;
  unlit.mode = ShadeMode::kUnlit, lagrange.formula = Formula::kLagrange;
  EXPECT_TRUE(BuildFramePlan(test::Canonical(), unlit).frame.one_light_f.empty());
  EXPECT_TRUE(BuildFramePlan(test::Canonical(), lagrange).frame.one_light_f.empty());
}

TEST(FramePlan, EyeSpaceConstants) {
  const FramePlan p = Plan(test::Canonical(), 8, 8);
  // Ellipsoid 0: centre (0.75, 0.75, 0.5), axes (0.2, 0.2, 0.1); eye (0.5, 0.5, -0.5).
  const std::size_t k = test::RecordOf(p, 0);
  EXPECT_DOUBLE_EQ(p.frame.ox[k], -0.25 / 0.2);
  EXPECT_DOUBLE_EQ(p.frame.oz[k], -1.0 / 0.1);
  EXPECT_DOUBLE_EQ(p.frame.iz[k], 1.0 / 0.1);
  EXPECT_DOUBLE_EQ(p.frame.c[k], p.frame.ox[k] * p.frame.ox[k] + p.frame.oy[k] * p.frame.oy[k] +
                                     p.frame.oz[k] * p.frame.oz[k] - 1.0);
  EXPECT_EQ(p.frame.material[k].unlit8, (std::array<std::uint8_t, 3>{0, 0, 153}));
}

TEST(FramePlan, TilesCoverTheFrameOnce) {
  for (auto [w, h, t] : {std::tuple{64, 64, 32}, {100, 37, 7}, {1, 1, 32}, {33, 65, 1}}) {
    std::vector<int> covered(std::size_t(w) * h, 0);
    const TileGrid grid(w, h, t);
    std::size_t k = 0;
    for (const Tile tile : grid) {
      ASSERT_EQ(tile.x0, int(k % grid.tiles_x()) * t) << "row-major";
      ASSERT_EQ(tile.y0, int(k / grid.tiles_x()) * t) << "row-major";
      ++k;
      for (int y = tile.y0; y < tile.y1; ++y)
        for (int x = tile.x0; x < tile.x1; ++x) ++covered[std::size_t(y) * w + x];
    }
    EXPECT_EQ(k, grid.size());
    for (int c : covered) ASSERT_EQ(c, 1) << w << "x" << h << " tile " << t;
  }
}

TEST(FramePlan, TileSizeGivesEveryThreadWork) {
  EXPECT_EQ(ChooseTileSize(4096, 4096, 2), 32);
  EXPECT_EQ(ChooseTileSize(64, 64, 2), 16);
  EXPECT_EQ(ChooseTileSize(4, 4, 16), 8);
}

TEST(FramePlan, SceneFactsForInfo) {
  Scene s = test::Canonical();
  EXPECT_FALSE(ContainsEye(s, 0));
  EXPECT_FALSE(WindowPlaneCuts(s, 0));
  s.ellipsoids.Add({0.5, 0.5, 0.05}, {0.1, 0.1, 0.1}, {});  // straddles z = 0
  s.ellipsoids.Add({0.5, 0.5, -0.5}, {1, 1, 1}, {});       // around the eye
  EXPECT_TRUE(WindowPlaneCuts(s, 3));
  EXPECT_FALSE(ContainsEye(s, 3));
  EXPECT_TRUE(ContainsEye(s, 4));
}

// The tile size follows the lists: crowded ones (many small ellipsoids) get 16 px tiles,
// the canonical scene keeps 32; a size asked for is kept either way.
TEST(FramePlan, CrowdedTileListsGetSmallerTiles) {
  PlanOptions po;
  po.width = po.height = 512;
  EXPECT_EQ(BuildFramePlan(test::Canonical(), po).tile_size, 32);
  RandomSceneOptions ro;
  ro.min_radius = 0.003, ro.max_radius = 0.006;
  const Scene crowded = RandomScene(5, 20000, ro);
  const FramePlan plan = BuildFramePlan(crowded, po);
  EXPECT_EQ(plan.tile_size, 16);
  EXPECT_GT(double(plan.candidates.size()) / double(plan.tiles.size()), 10.0);
  po.tile_size = 32;
  EXPECT_EQ(BuildFramePlan(crowded, po).tile_size, 32);
}

// A light seen straight through a surface (L + V = 0 at the pixel whose ray passes it) puts
// the pixels about its direction on the double path: a rectangle holding its projection,
// smaller than the frame for a low exponent, the whole frame for a high one; none when the
// light is behind the eye (h_bounded) or in an unlit frame. The image holds the contract
// there on every path (tests/regression/light-behind-hit-*.json).
TEST(FramePlan, PixelsAboutALightBehindAHitTakeTheDoublePath) {
  const auto scene = [](double light_z, double n) {
    Scene s;
    s.ellipsoids.Add({0.5, 0.5, 5.0}, {3.0, 3.0, 0.5},
                     Material{{0.1, 0.1, 0.1}, {0.5, 0.4, 0.3}, {0.5, 0.5, 0.5}, n});
    s.lights.push_back(PointLight{{0.6, 0.55, light_z}, glm::dvec3(0.2), glm::dvec3(1.0),
                                  glm::dvec3(1.0)});
    return s;
  };
  PlanOptions po;
  po.width = po.height = 256;
  // The light's pixel: the ray from the eye (0.5, 0.5, -0.5) through it meets the window
  // (z = 0) at x = 0.5 + 0.1 / 20.5, y = 0.5 + 0.05 / 20.5 of the 1 x 1 window.
  const int lx = int(256 * (0.5 + 0.1 / 20.5)), ly = int(256 * (0.5 + 0.05 / 20.5));
  const FramePlan low = BuildFramePlan(scene(20.0, 20.0), po);
  ASSERT_FALSE(low.frame.h_bounded);
  ASSERT_EQ(low.double_path_rects.size(), 1u);
  const PixelRect r = low.double_path_rects[0];
  EXPECT_TRUE(r.x0 <= lx && lx < r.x1 && r.y0 <= ly && ly < r.y1);
  EXPECT_LT(std::int64_t(r.x1 - r.x0) * (r.y1 - r.y0), 256 * 256 / 4);
  const FramePlan high = BuildFramePlan(scene(20.0, 1000.0), po);
  ASSERT_EQ(high.double_path_rects.size(), 1u);
  EXPECT_EQ(high.double_path_rects[0].x1 - high.double_path_rects[0].x0, 256);
  EXPECT_TRUE(BuildFramePlan(scene(-20.0, 20.0), po).double_path_rects.empty());
  po.mode = ShadeMode::kUnlit;
  EXPECT_TRUE(BuildFramePlan(scene(20.0, 20.0), po).double_path_rects.empty());
}

// Radii the loader accepts but float cannot square (1e-25: 1 / a^2 = 1e50) take the double
// path, lit and unlit, culled or not: the float kernel never sees them (no tile's list up to
// tile_range's end holds them) and the double path's lists do.
TEST(FramePlan, FloatOverflowIsRoutedToTheDoublePath) {
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
    for (bool cull : {true, false}) {
      SCOPED_TRACE(testing::Message() << "mode " << int(mode) << " cull " << cull);
      PlanOptions po;
      po.width = po.height = 64, po.mode = mode, po.cull = cull;
      EXPECT_EQ(BuildFramePlan(test::Canonical(), po).double_path_count, 0u);
      Scene s = test::Canonical();
      s.ellipsoids.Add({0.5, 0.5, 0.5}, {0.2, 1e-25, 0.2}, Material{});
      const FramePlan plan = BuildFramePlan(s, po);
      ASSERT_EQ(plan.double_path_count, 1u);
      std::size_t in_double_lists = 0;
      for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
        const std::uint32_t* c = plan.Candidates(k);
        for (std::size_t j = 0; j < plan.NumDoublePathCandidates(k); ++j) {
          const bool routed = plan.double_path[c[j]] != 0;
          EXPECT_EQ(routed, j >= plan.NumCandidates(k)) << "tile " << k << " entry " << j;
          if (routed) {
            EXPECT_EQ(plan.frame.bounds[c[j]].index, 3u);
            ++in_double_lists;
          }
        }
      }
      EXPECT_GT(in_double_lists, 0u);
    }
}

// Which roots an ellipsoid's hits can be (src/plan/float_records.h): far_root when any part
// lies on or before the window (depth 0.5 from the default eye, plane z = 0); near_only only
// beyond it by kNearOnlyMargin of that depth.
TEST(FramePlan, RootKindsFromTheWindowDepth) {
  Scene s;
  const Material m{};
  s.ellipsoids.Add({0.5, 0.5, 0.5}, {0.2, 0.2, 0.2}, m);         // well beyond
  s.ellipsoids.Add({0.5, 0.5, 0.1 + 1e-6}, {0.1, 0.1, 0.1}, m);  // 2e-6 of the depth beyond
  s.ellipsoids.Add({0.5, 0.5, 0.1 + 1e-3}, {0.1, 0.1, 0.1}, m);  // 2e-3 beyond
  s.ellipsoids.Add({0.5, 0.5, 0.05}, {0.1, 0.1, 0.1}, m);        // cut by the window plane
  s.ellipsoids.Add({0.5, 0.5, -0.5}, {2, 2, 2}, m);              // contains the eye
  const FramePlan p = Plan(s, 32, 32);
  const float near_only[] = {1, 0, 1, 0, 0}, far_root[] = {0, 0, 0, 1, 1};
  for (std::size_t i = 0; i < s.ellipsoids.size(); ++i) {
    const std::size_t k = test::RecordOf(p, i);
    EXPECT_EQ(p.frame.pixel_quadric_f[k].near_only, near_only[i]) << "ellipsoid " << i;
    EXPECT_EQ(p.frame.shade_geom_f[k].far_root, far_root[i]) << "ellipsoid " << i;
  }
}

// A plan for the SIMD kernels (no double_records) leaves out the scalar paths' arrays, a
// lit plan the unlit colours and an unlit one shading's records, and every record it keeps
// is bit for bit the full plan's.
TEST(FramePlan, LeanPlansKeepTheSameFloatRecords) {
  const Scene s = RandomScene(4, 300);
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.width = 96, po.height = 64, po.mode = mode;
    const FramePlan full = BuildFramePlan(s, po);
    po.double_records = false;
    const FramePlan lean = BuildFramePlan(s, po);
    const FrameConstants &a = full.frame, &b = lean.frame;
    ASSERT_EQ(a.count(), s.ellipsoids.size());
    ASSERT_EQ(b.count(), s.ellipsoids.size());
    EXPECT_EQ(a.c.size(), s.ellipsoids.size());
    EXPECT_EQ(a.material.size(), s.ellipsoids.size());
    // (A plan that routes ellipsoids to the double path forms its records for it.)
    const std::size_t doubles = lean.double_path_count > 0 ? s.ellipsoids.size() : 0;
    for (const auto* v : {&b.ox, &b.oy, &b.oz, &b.ix, &b.iy, &b.iz, &b.c})
      EXPECT_EQ(v->size(), doubles);
    EXPECT_EQ(b.material.size(), doubles);
    const auto same_bytes = [](const auto& x, const auto& y) {
      return x.size() == y.size() &&
             (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
    };
    EXPECT_TRUE(same_bytes(a.pixel_quadric_f, b.pixel_quadric_f));
    EXPECT_TRUE(same_bytes(a.shade_f, b.shade_f));
    EXPECT_TRUE(same_bytes(a.unlit_rgb8, b.unlit_rgb8));
    EXPECT_TRUE(same_bytes(a.unlit_f, b.unlit_f));
    EXPECT_TRUE(same_bytes(a.bounds, b.bounds));
    EXPECT_TRUE(same_bytes(a.shade_geom_f, b.shade_geom_f));
    const std::size_t lit = mode == ShadeMode::kLit ? s.ellipsoids.size() : 0u;
    const std::size_t unlit = s.ellipsoids.size() - lit;
    EXPECT_EQ(b.shade_geom_f.size(), lit);
    EXPECT_EQ(b.shade_f.size(), lit);
    EXPECT_EQ(b.unlit_rgb8.size(), unlit);
    EXPECT_EQ(b.unlit_f.size(), unlit);
    EXPECT_GT(lean.candidates.size(), 0u);
    ExpectListsLeaveOutOnlyMissedTiles(full, lean);
  }
}

// The canonical scene's big ellipsoids on small tiles: the lean plan leaves them out of the
// corner tiles of their rectangles, and only of tiles they miss.
TEST(FramePlan, LeanListsLeaveOutTilesTheSilhouetteMisses) {
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    // 8 px asked, 16 px planned (a multiple of kMaxPacketLanes): a frame three times as wide
    // and high as the 8 px tiles needed, so that enough corner tiles lie outside.
    po.width = 768, po.height = 600, po.mode = mode, po.tile_size = 8;
    const FramePlan full = BuildFramePlan(test::Canonical(), po);
    po.double_records = false;
    const FramePlan lean = BuildFramePlan(test::Canonical(), po);
    EXPECT_GT(ExpectListsLeaveOutOnlyMissedTiles(full, lean), 20u);
  }
}

// The discriminant of candidate `id` at pixel (x, y) as the SIMD kernels evaluate it
// (PixelRowDisc: float, the row's terms folded first, two FMAs).
float KernelDisc(const PixelQuadricF& p, int x, int y) {
  const float u = float(x) - p.xe, v = float(y) - p.ye;
  const float s1 = p.qu + v * p.quv, s0 = p.q0 + v * (p.qv + v * p.qvv);
  return std::fma(u, std::fma(u, p.quu, s1), s0);
}

// Another plan's lists without double records (`lean`) against the full one's: the same
// entries in the same order but for candidates left out of tiles where they miss every
// pixel as the kernels evaluate them (disc < 0). Returns how many entries it left out.
std::size_t ExpectListsLeaveOutOnlyMissedTiles(const FramePlan& full, const FramePlan& lean) {
  EXPECT_EQ(full.tiles.size(), lean.tiles.size());
  if (full.tiles.size() != lean.tiles.size()) return 0;
  std::size_t dropped = 0;
  for (std::size_t k = 0; k < full.tiles.size(); ++k) {
    const std::uint32_t *a = full.Candidates(k), *b = lean.Candidates(k);
    const std::size_t na = full.NumCandidates(k), nb = lean.NumCandidates(k);
    const Tile t = full.tiles[k];
    std::size_t j = 0;
    for (std::size_t i = 0; i < na; ++i) {
      if (j < nb && b[j] == a[i]) {
        ++j;
        continue;
      }
      ++dropped;
      const PixelQuadricF& p = lean.frame.pixel_quadric_f[a[i]];
      for (int y = t.y0; y < t.y1; ++y)
        for (int x = t.x0; x < t.x1; ++x)
          EXPECT_LT(KernelDisc(p, x, y), 0.0f)
              << "candidate " << a[i] << " left out of tile " << k << " hits (" << x << ", "
              << y << ")";
    }
    EXPECT_EQ(j, nb) << "tile " << k << ": the lean list holds an entry the full one lacks";
  }
  return dropped;
}

// The records are formed a SIMD vector of ellipsoids at a time (src/plan/plan_vectors.cpp)
// with no FMA contraction: every target, Highway's one-lane scalar one included, forms the
// same bits, for every array, for a count that leaves a short last batch.
// The plan names each tile's path (TilePath) from its list: background where no candidate
// is left, covered where tile_cover marks its one candidate, lone where one near-only
// candidate does not cover it, else general; the canonical frame has all four, lit and
// unlit.
TEST(FramePlan, NamesEachTilesPath) {
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.width = 256, po.height = 199, po.mode = mode, po.tile_size = 16;
    po.double_records = false;  // a plan for the SIMD kernels (covered tiles marked)
    const FramePlan plan = BuildFramePlan(test::Canonical(), po);
    std::size_t count[4] = {};
    for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
      const TilePath path = plan.Path(k);
      ++count[int(path)];
      const std::size_t n = plan.NumCandidates(k);
      const bool near_only =
          n == 1 && plan.frame.pixel_quadric_f[plan.Candidates(k)[0]].near_only != 0.0f;
      switch (path) {
        case TilePath::kBackground:
          EXPECT_EQ(n, 0u) << k;
          break;
        case TilePath::kCovered:
          ASSERT_EQ(n, 1u) << k;
          EXPECT_EQ(plan.TileCover(k), std::int32_t(plan.Candidates(k)[0])) << k;
          break;
        case TilePath::kLone:
          EXPECT_TRUE(near_only) << k;
          EXPECT_LT(plan.TileCover(k), 0) << k;
          break;
        case TilePath::kGeneral:
          EXPECT_TRUE(n > 1 || (n == 1 && !near_only)) << k;
          break;
      }
    }
    for (int p = 0; p < 4; ++p) EXPECT_GT(count[p], 0u) << "path " << p;
  }
}

TEST(FramePlan, RecordsAreTheSameOnEveryTarget) {
  const Scene s = RandomScene(9, 301);
  const auto bytes = [](const auto& v) {
    const auto* p = reinterpret_cast<const unsigned char*>(v.data());
    return std::vector<unsigned char>(p, p + v.size() * sizeof(v[0]));
  };
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
    for (Formula formula : {Formula::kLagrange, Formula::kPixel}) {  // QuadricF, OneLightF
    PlanOptions po;
    po.width = 96, po.height = 64, po.mode = mode, po.formula = formula;
    std::vector<std::vector<unsigned char>> first;
    for (const std::string& target : SupportedTargetNames()) {
      po.simd_target = SelectKernel(target).target;
      const FrameConstants f = BuildFramePlan(s, po).frame;
      ASSERT_EQ(f.quadric_f.size(), formula == Formula::kLagrange ? s.ellipsoids.size() : 0);
      ASSERT_EQ(f.one_light_f.size(),
                formula == Formula::kPixel && mode == ShadeMode::kLit ? s.ellipsoids.size() : 0);
      std::vector<unsigned char> material;
      for (const ShadeRecord& r : f.material) {
        const auto* p = reinterpret_cast<const unsigned char*>(&r.ambient);
        material.insert(material.end(), p, p + 10 * sizeof(double));
        material.insert(material.end(), r.unlit8.begin(), r.unlit8.end());
      }
      const std::vector<std::vector<unsigned char>> arrays = {
          bytes(f.ox), bytes(f.oy), bytes(f.oz), bytes(f.ix), bytes(f.iy), bytes(f.iz),
          bytes(f.c), material, bytes(f.quadric_f), bytes(f.pixel_quadric_f),
          bytes(f.shade_geom_f), bytes(f.shade_f), bytes(f.unlit_rgb8), bytes(f.unlit_f),
          bytes(f.one_light_f)};
      if (first.empty()) first = arrays;
      for (std::size_t a = 0; a < arrays.size(); ++a)
        EXPECT_TRUE(arrays[a] == first[a]) << target << ", array " << a;
    }
  }
}

// The tile lists' sort: distinct keys with the top bit clear, every length from empty past
// the rank sort's limit (std::sort beyond it), on every SIMD target: the same order as
// std::sort, keys with equal high halves (equal t) ordered by their low ones.
TEST(TileSort, SortsLikeStdSortOnEveryTarget) {
  std::mt19937_64 rng(5);
  for (const std::string& target : SupportedTargetNames()) {
    const std::int64_t t = SelectKernel(target).target;
    for (std::size_t n = 0; n <= kRankSortMax + 9; n += (n < 40 ? 1 : 13)) {
      std::vector<std::uint64_t> keys;
      for (std::size_t i = 0; i < n; ++i)  // few distinct t values: many ties on them
        keys.push_back((rng() % 4 + 0x3f800000ull) << 32 | ((rng() % 1000000) * 1000 + i));
      if (n > 2) keys[1] = 0x7f7fffffull << 32 | 7;  // the largest positive float's bits
      std::vector<std::uint64_t> expected = keys;
      std::sort(expected.begin(), expected.end());
      SortDistinctKeys(keys.data(), keys.size(), t);
      EXPECT_EQ(keys, expected) << target << ", " << n << " keys";
    }
  }
}

}  // namespace
}  // namespace ell
