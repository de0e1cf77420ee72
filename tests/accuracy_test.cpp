// The oracle's measures, kPixel's per-ellipsoid coefficients, and the failures of
// the cheaper formulas that tools/error_vs_time reports (so the report stays honest).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <glm/geometric.hpp>

#include "tests/accuracy.h"
#include "tests/test_util.h"

namespace ell {
namespace {

// `route` false: the path's float arithmetic alone (PlanOptions::route), as the report
// compares the formulas.
accuracy::ErrorStats Measure(const std::string& name, const std::string& kernel,
                             Formula formula = Formula::kPixel, bool route = true) {
  const std::string path = test::SourceDir() + "/scenes/stiff/" + name + ".json";
  const Scene scene = LoadScene(path);
  const accuracy::OracleFrame& oracle = accuracy::CachedOracle(path, scene);
  PlanOptions po;
  po.width = oracle.width, po.height = oracle.height, po.formula = formula, po.route = route;
  const FramePlan plan = BuildFramePlan(scene, po);
  return accuracy::CompareWithOracle(
      accuracy::RenderWithIds(plan, SelectKernel(kernel), false), oracle, 3);
}

// A unit sphere 10 units down the axis; the ray of pixel (i, j) passes the centre at a
// known distance s, so the oracle's tangency must be |1 - s^2|.
TEST(Oracle, TangencyIsTheRelativeDistanceFromTheSilhouette) {
  Scene scene = test::Canonical();
  scene.ellipsoids = Ellipsoids();
  const int w = 101, h = 101;
  // Pixel (50, 50) looks straight down +z through (0.5, 0.5, 0) at distance 0.5 from the eye.
  // A sphere of radius r centred at distance L on a ray of pixel (60, 50) lies off the
  // axis; the axis ray passes it at L sin(angle).
  const glm::dvec3 eye(0.5, 0.5, -0.5);
  const glm::dvec3 d60 = glm::dvec3((60 + 0.5) / w, (50 + 0.5) / h, 0.0) - eye;
  const glm::dvec3 axis = glm::normalize(glm::dvec3(0, 0, 1));
  const double L = 4.0;
  const glm::dvec3 centre = eye + L * glm::normalize(d60);
  const double sin_angle = glm::length(glm::cross(glm::normalize(d60), axis));
  const double radius = 1.25 * L * sin_angle;  // the axis ray passes at 0.8 radii
  scene.ellipsoids.Add(centre, glm::dvec3(radius), Material{});
  const oracle::Sample s = oracle::Trace(scene, w, h, 50, 50);
  ASSERT_EQ(s.id, 0);
  EXPECT_NEAR(double(s.tangency), 1.0 - 0.8 * 0.8, 1e-12);
  // Far away and tiny, the measure does not shrink with the size (the old b^2-scaled one
  // went as 1/|o'|^2 and excused everything there).
  scene.ellipsoids = Ellipsoids();
  scene.ellipsoids.Add(eye + 1000.0 * L * glm::normalize(d60), glm::dvec3(1000.0 * radius),
                       Material{});
  EXPECT_NEAR(double(oracle::Trace(scene, w, h, 50, 50).tangency), 1.0 - 0.8 * 0.8, 1e-9);
}

// The kPixel polynomial reproduces |d'|^2 - |d' x o'|^2 of the exact ray, relative to the
// discriminant's scale, across the frame; its expansion point is the centre's projection.
TEST(PixelFormula, PolynomialMatchesTheDiscriminant) {
  const Scene scene = test::Canonical();
  PlanOptions po;
  po.width = 512, po.height = 512;
  const FramePlan plan = BuildFramePlan(scene, po);
  const FrameConstants& f = plan.frame;
  // Centre (0.5, 0.5, 0.5) of ellipsoid 2 projects onto the window centre: pixel 255.5.
  EXPECT_FLOAT_EQ(f.pixel_quadric_f[test::RecordOf(plan, 2)].xe, 255.5f);
  EXPECT_FLOAT_EQ(f.pixel_quadric_f[test::RecordOf(plan, 2)].ye, 255.5f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> px(0, 511);
  for (std::size_t i = 0; i < f.count(); ++i) {
    const PixelQuadricF& q = f.pixel_quadric_f[i];
    const glm::dvec3 inv(f.ix[i], f.iy[i], f.iz[i]), o(f.ox[i], f.oy[i], f.oz[i]);
    for (int k = 0; k < 200; ++k) {
      const double x = std::round(px(rng)), y = std::round(px(rng));
      const glm::dvec3 dp = (f.dir00 + x * f.dir_dx + y * f.dir_dy) * inv;
      const glm::dvec3 l = glm::cross(dp, o);
      const double want = glm::dot(dp, dp) - glm::dot(l, l);
      const double u = x - q.xe, v = y - q.ye;
      const double got = q.q0 + u * q.qu + v * q.qv + u * u * q.quu + u * v * q.quv + v * v * q.qvv;
      EXPECT_NEAR(got, want, 1e-6 * (glm::dot(dp, dp) + glm::dot(l, l))) << i << " " << x << "," << y;
    }
  }
}

// What the report shows, pinned: the default path is exact where the cheaper float forms
// are not. These scenes are the report's; the counts are the best target's.
TEST(StiffScenes, TextbookFormFlipsHitsOnTinyFarAndHugeEllipsoids) {
  for (const char* name : {"tiny-far", "huge", "ratio-1e6"}) {
    const accuracy::ErrorStats e = Measure(name, "auto", Formula::kTextbook, false);
    EXPECT_GT(e.flips_other, 0) << name << ": b^2 - ac cancels as |o'|^2";
    EXPECT_EQ(Measure(name, "auto").flips_other, 0) << name;
  }
}

TEST(StiffScenes, DirectionFormsMissColoursOfTinyFarAndFlatEllipsoids) {
  // The Lagrange form from the float ray: o' + t d' and the ray's own rounding cost tens of
  // LSB on 1e-6 ellipsoids; the scalar float path likewise on 1e6 pancakes.
  EXPECT_GT(Measure("tiny-far", "auto", Formula::kLagrange, false).max_lsb, 10);
  EXPECT_GT(Measure("ratio-1e6", "scalar-float", Formula::kPixel, false).max_lsb, 10);
  EXPECT_LE(Measure("tiny-far", "auto").max_lsb, tolerance::kMaxLsb);
  EXPECT_LE(Measure("ratio-1e6", "auto").max_lsb, tolerance::kMaxLsb);
  // The double reference path is exact on both.
  EXPECT_EQ(Measure("tiny-far", "scalar").max_lsb, 0);
  EXPECT_EQ(Measure("ratio-1e6", "scalar").max_lsb, 0);
}

}  // namespace
}  // namespace ell
