// Screen bounds and tile binning (src/plan): closed-form rectangles, the special kinds, and
// that no pixel a ray hits lies outside its ellipsoid's rectangle or before its t_min.
#include "src/plan/screen_bounds.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/task_arena.h>

#include "kernels/scalar.h"
#include "kernels/trace_tile.h"
#include "src/plan/plan_vectors.h"
#include "src/scene/random_scene.h"
#include "tests/test_util.h"

namespace ell {
namespace {

ScreenBounds Bounds(const Scene& s, int w, int h, const glm::dvec3& c, const glm::dvec3& a,
                    double margin = 1.0) {
  const ViewBasis v = MakeViewBasis(s.camera, w, h);
  return ComputeScreenBounds(s.camera.eye, v, s.camera.window_distance, w, h, c, a, margin);
}

// An on-axis sphere (radius r, distance L) projects to a disc of radius
// 0.5 r / sqrt(L^2 - r^2) around the window centre.
TEST(ScreenBounds, OnAxisSphereRectangleIsItsDisc) {
  const double r = 0.2, L = 1.0, rho = 0.5 * r / std::sqrt(L * L - r * r);
  const ScreenBounds b = Bounds(Scene{}, 1000, 1000, {0.5, 0.5, 0.5}, {r, r, r}, 0.0);
  ASSERT_EQ(b.kind, ScreenBounds::Kind::kRect);
  // Pixel k's centre is at (k + 0.5) / 1000; the disc spans 0.5 +- rho.
  EXPECT_NEAR(b.rect.x0, (0.5 - rho) * 1000 - 0.5, 1.01);
  EXPECT_NEAR(b.rect.x1, (0.5 + rho) * 1000 + 0.5, 1.51);
  EXPECT_EQ(b.rect.x0, b.rect.y0);
  EXPECT_EQ(b.rect.x1, b.rect.y1);
  // Nearest point at depth L - r = 0.8 from the eye; the window at 0.5: t >= 1.6.
  EXPECT_NEAR(b.t_min, 1.6, 1e-12);
}

TEST(ScreenBounds, SpecialKinds) {
  const Scene s;
  using K = ScreenBounds::Kind;
  EXPECT_EQ(Bounds(s, 64, 64, {0.5, 0.5, -0.5}, {1, 1, 1}).kind, K::kFullScreen);  // eye inside
  // Around the eye but nearer than the window everywhere: t < 1, never drawn.
  EXPECT_EQ(Bounds(s, 64, 64, {0.5, 0.5, -0.5}, {0.1, 0.1, 0.1}).kind, K::kHidden);
  EXPECT_EQ(Bounds(s, 64, 64, {0.5, 0.5, -0.4}, {1, 1, 0.6}).kind, K::kFullScreen);  // eye plane
  EXPECT_EQ(Bounds(s, 64, 64, {0.5, 0.5, -3}, {0.5, 0.5, 0.5}).kind, K::kHidden);   // behind
  EXPECT_EQ(Bounds(s, 64, 64, {0.5, 0.5, -0.25}, {0.1, 0.1, 0.1}).kind, K::kHidden);  // before window
  EXPECT_EQ(Bounds(s, 64, 64, {5, 0.5, 0.5}, {0.1, 0.1, 0.1}).kind, K::kHidden);     // off-screen
  const ScreenBounds cut = Bounds(s, 64, 64, {0.5, 0.5, 0.0}, {0.2, 0.2, 0.2});      // window cut
  EXPECT_EQ(cut.kind, K::kRect);
  EXPECT_EQ(cut.t_min, 1.0);
  const ScreenBounds full = Bounds(s, 64, 48, {0.5, 0.5, -0.5}, {3, 3, 3});
  EXPECT_EQ(full.rect.x1, 64);
  EXPECT_EQ(full.rect.y1, 48);
}

// Every pixel the exact (double) reference hits lies inside the hit ellipsoid's rectangle,
// at a t no smaller than its t_min: for random scenes, custom cameras and odd frames.
TEST(ScreenBounds, RectanglesContainEveryHit) {
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    RandomSceneOptions o;
    o.min_radius = 1e-3, o.max_radius = 0.5;
    o.box_min = glm::dvec3(-1.0), o.box_max = glm::dvec3(2.0);
    Scene s = RandomScene(seed, 60, o);
    if (seed % 2 == 0) {
      s.camera.eye = {0.3, 1.2, -0.8};
      s.camera.lookat = {0.1, -0.5, 1};
      s.camera.up = {0.2, 1, 0};
      s.camera.window_distance = 0.8;
    }
    const int w = seed % 3 == 0 ? 97 : 64, h = seed % 3 == 1 ? 41 : 64;
    PlanOptions po;
    po.width = w, po.height = h;
    const FramePlan plan = BuildFramePlan(s, po);
    std::vector<std::uint32_t> all(s.ellipsoids.size());
    std::iota(all.begin(), all.end(), 0u);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const auto dir = scalar::PixelDirection<double>(plan.frame, x, y);
        for (std::uint32_t id : all) {
          const double t = scalar::VisibleRoot(dir * scalar::InvAxes<double>(plan.frame, id),
                                               scalar::OPrime<double>(plan.frame, id),
                                               plan.frame.c[id]);
          if (!std::isfinite(t)) continue;
          // The plan's bounds as the kernels read them (a hidden one has an empty rectangle,
          // which no pixel is in), t_min rounded down to float.
          const CandidateBounds& b = plan.frame.bounds[id];
          ASSERT_TRUE(x >= b.x0 && x < b.x1 && y >= b.y0 && y < b.y1)
              << "seed " << seed << " id " << id << " pixel " << x << "," << y;
          ASSERT_GE(t, double(b.t_min)) << "seed " << seed << " id " << id;
        }
      }
  }
}

// Small scenes bin in one chunk; 70,000 ellipsoids in several (BinIntoTiles cuts chunks of
// 32768), whose cursors must interleave into the same lists, on 1 thread as on 2.
TEST(TileBinning, ListsAreSortedAndHoldTheOverlappingEllipsoidsNotHidden) {
  struct Case {
    std::size_t count;
    int width, height, tile;
    RandomSceneOptions scene;
  };
  RandomSceneOptions tiny;
  tiny.min_radius = 0.002, tiny.max_radius = 0.02;
  // Tile sizes of powers of two (the plan shifts) and not (it divides).
  for (const Case& c : {Case{200, 200, 150, 16, {}}, Case{70000, 120, 88, 8, tiny},
                        Case{300, 130, 97, 12, {}}}) {
    const Scene s = RandomScene(3, c.count, c.scene);
    PlanOptions po;
    po.width = c.width, po.height = c.height, po.tile_size = c.tile;
    FramePlan plan, one_thread;
    tbb::task_arena(2).execute([&] { plan = BuildFramePlan(s, po); });
    tbb::task_arena(1).execute([&] { one_thread = BuildFramePlan(s, po); });
    std::vector<ScreenBounds> bounds;
    for (std::uint32_t i = 0; i < s.ellipsoids.size(); ++i)
      bounds.push_back(ComputeScreenBounds(s.camera.eye, plan.view, s.camera.window_distance,
                                           po.width, po.height, s.ellipsoids.Centre(i),
                                           s.ellipsoids.Axes(i)));
    std::size_t entries = 0, tiles_with_hidden = 0;
    for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
      const Tile t = plan.tiles[k];
      std::vector<std::uint32_t> want;
      for (std::uint32_t i = 0; i < s.ellipsoids.size(); ++i) {
        const PixelRect& r = bounds[i].rect;
        if (bounds[i].kind != ScreenBounds::Kind::kHidden && r.x0 < t.x1 && r.x1 > t.x0 &&
            r.y0 < t.y1 && r.y1 > t.y0)
          want.push_back(i);
      }
      // The float kernel's list, sorted, then the ellipsoids routed to the double path.
      std::vector<std::uint32_t> got(plan.Candidates(k),
                                     plan.Candidates(k) + plan.NumDoublePathCandidates(k));
      ASSERT_EQ(got, std::vector<std::uint32_t>(
                         one_thread.Candidates(k),
                         one_thread.Candidates(k) + one_thread.NumDoublePathCandidates(k)))
          << c.count << " ellipsoids, tile " << k;
      const std::size_t kernel_end = plan.NumCandidates(k);
      for (std::size_t j = 0; j < got.size(); ++j)
        ASSERT_EQ(j >= kernel_end, !plan.double_path.empty() && plan.double_path[got[j]]);
      for (std::size_t j = 1; j < kernel_end; ++j) {
        const float a = plan.frame.bounds[got[j - 1]].t_min, b = plan.frame.bounds[got[j]].t_min;
        ASSERT_TRUE(a < b || (a == b && got[j - 1] < got[j])) << c.count << ", tile " << k;
      }
      for (std::size_t j = kernel_end + 1; j < got.size(); ++j) ASSERT_LT(got[j - 1], got[j]);
      // Those the list leaves out are hidden (occlusion): at every pixel of the tile the
      // list's nearest hit, in double, is nearer than their t_min can be.
      float nearest_left_out = std::numeric_limits<float>::infinity();
      std::vector<std::uint32_t> in_scene(got.size());
      for (std::size_t j = 0; j < got.size(); ++j) in_scene[j] = plan.frame.bounds[got[j]].index;
      std::sort(in_scene.begin(), in_scene.end());
      ASSERT_TRUE(std::includes(want.begin(), want.end(), in_scene.begin(), in_scene.end()))
          << c.count << " ellipsoids, tile " << k;
      if (in_scene.size() < want.size()) {
        ++tiles_with_hidden;
        for (std::uint32_t id = 0; id < plan.frame.count(); ++id)
          if (std::binary_search(want.begin(), want.end(), plan.frame.bounds[id].index) &&
              !std::binary_search(in_scene.begin(), in_scene.end(), plan.frame.bounds[id].index))
            nearest_left_out = std::min(nearest_left_out, plan.frame.bounds[id].t_min);
        for (int y = t.y0; y < t.y1; ++y)
          for (int x = t.x0; x < t.x1; ++x) {
            const auto hit = scalar::TraceRay(plan.frame, scalar::PixelDirection<double>(plan.frame, x, y),
                                              got.data(), got.size());
            ASSERT_TRUE(hit.hit() && hit.t < nearest_left_out)
                << c.count << " ellipsoids, tile " << k << ", pixel " << x << ", " << y;
          }
      }
      entries += got.size();
    }
    EXPECT_GT(entries, c.count / 2) << "most ellipsoids are on screen";
    if (c.count == 200) EXPECT_GT(tiles_with_hidden, 0u) << "big ellipsoids hide others";
  }
}

TEST(TileBinning, CullingMakesFewerTests) {
  const Scene s = RandomScene(5, 500, {0.005, 0.03});
  test::RenderSettings rs;
  rs.width = rs.height = 128;
  PlanOptions po;
  po.width = po.height = 128;
  const FramePlan plan = BuildFramePlan(s, po);
  Framebuffer frame(OutputSpec{128, 128, 3, PixelType::kU8});
  const TileCounts c = RenderFrame(plan, SelectKernel("auto"), frame.View(), nullptr);
  EXPECT_LT(double(c.tests), 0.05 * plan.BruteForceTests());
  EXPECT_GT(c.hits, 0u);
}

// The plan forms the bounds a SIMD vector of ellipsoids at a time (src/plan/plan_vectors.cpp):
// on every target, rectangle and t_min are ComputeScreenBounds' (t_min rounded down by
// LowerBoundF) for every kind: eye inside, behind the eye, straddling the eye plane, nearer
// than the window, off-screen, huge, tiny, with a turned camera and a wide frame.
TEST(ScreenBounds, PlanBoundsAreComputeScreenBoundsOnEveryTarget) {
  Scene s = RandomScene(8, 203);
  const Material m{};
  s.ellipsoids.Add({0.5, 0.5, -0.5}, {0.3, 0.2, 0.4}, m);     // contains the eye
  s.ellipsoids.Add({0.5, 0.5, -3.0}, {0.3, 0.3, 0.3}, m);     // behind the eye
  s.ellipsoids.Add({0.5, 0.5, -0.5}, {0.1, 0.1, 2.0}, m);     // through the eye plane
  s.ellipsoids.Add({0.5, 0.5, -0.3}, {0.05, 0.05, 0.05}, m);  // before the window
  s.ellipsoids.Add({40.0, 0.5, 0.5}, {0.1, 0.1, 0.1}, m);     // off-screen
  s.ellipsoids.Add({0.5, 0.5, 2e3}, {1e3, 1e3, 1e3}, m);      // huge
  s.ellipsoids.Add({0.3, 0.6, 0.2}, {1e-5, 2e-5, 1e-5}, m);   // tiny
  for (const bool turned : {false, true}) {
    Scene scene = s;
    if (turned) scene.camera.lookat = {0.2, -0.1, 1.0}, scene.camera.up = {0.1, -1.0, 0.0};
    const int w = 160, h = 90;
    PlanOptions po;
    po.width = w, po.height = h;
    const ViewBasis view = MakeViewBasis(scene.camera, w, h);
    for (const std::string& target : SupportedTargetNames()) {
      po.simd_target = SelectKernel(target).target;
      const FramePlan plan = BuildFramePlan(scene, po);
      ASSERT_EQ(plan.frame.bounds.size(), scene.ellipsoids.size());
      for (const CandidateBounds& got : plan.frame.bounds) {
        const std::size_t i = got.index;
        const ScreenBounds want =
            ComputeScreenBounds(scene.camera.eye, view, scene.camera.window_distance, w, h,
                                scene.ellipsoids.Centre(i), scene.ellipsoids.Axes(i));
        EXPECT_EQ(got.x0, want.rect.x0) << target << ", ellipsoid " << i;
        EXPECT_EQ(got.y0, want.rect.y0) << target << ", ellipsoid " << i;
        EXPECT_EQ(got.x1, want.rect.x1) << target << ", ellipsoid " << i;
        EXPECT_EQ(got.y1, want.rect.y1) << target << ", ellipsoid " << i;
        EXPECT_EQ(got.t_min, LowerBoundF(want.t_min)) << target << ", ellipsoid " << i;
      }
    }
  }
}

}  // namespace
}  // namespace ell
