// The shipped path holds the pixel contract (docs/contract.md "Exactness"): every path `render` can
// run, with the plan it builds (SetUpFrame: cover marks, fast paths and the routing to the
// double path), against the long-double oracle on seeded scenes over the whole accepted
// range and on the regression scenes the stress runs found; and the bytes do not depend on
// the tile size, the thread count or the bands.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <tbb/task_arena.h>

#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/render/frame_setup.h"
#include "src/render/render_frame.h"
#include "src/scene/scene_json.h"
#include "src/verify/stress_scene.h"
#include "src/verify/verify.h"
#include "tests/test_util.h"

namespace ell {
namespace {

void ExpectHolds(const Scene& scene, int width, int height, const std::string& what,
                 const std::vector<std::string>& paths) {
  const OracleImage oracle = TraceOracle(scene, width, height);
  for (const ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.mode = mode;
    for (const std::string& path : paths) {
      const PathReport r = VerifyPath(scene, oracle, po, path);
      EXPECT_TRUE(r.Holds()) << what << " " << (mode == ShadeMode::kLit ? "lit" : "unlit")
                             << " " << r.path << ": " << r.wrong_hit << " wrong hits, "
                             << r.wrong_colour << " wrong colours (max " << r.max_lsb
                             << " LSB), first at (" << r.worst_x << ", " << r.worst_y << ")";
    }
  }
}

// A fixed list of seeds of the stress generator (tools/stress runs more, for longer).
TEST(Contract, StressScenesHoldOnEveryPath) {
  const std::vector<std::string> paths = DefaultVerifyPaths(true);
  for (std::uint32_t seed = 1; seed <= 300; ++seed) {
    const Scene scene = ParseScene(StressSceneJson(seed), "stress-" + std::to_string(seed));
    ExpectHolds(scene, 64, 48, "seed " + std::to_string(seed), paths);
  }
}

// The cases the stress runs and users found, each kept as a scene (tests/regression/, at
// its own image size where it has one, else 96 x 64), on every path this CPU has.
TEST(Contract, RegressionScenesHoldOnEveryPath) {
  int scenes = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(test::SourceDir() + "/tests/regression")) {
    if (entry.path().extension() != ".json") continue;
    const Scene scene = LoadScene(entry.path().string());
    ExpectHolds(scene, scene.width.value_or(96), scene.height.value_or(64),
                entry.path().filename().string(), DefaultVerifyPaths(true));
    ++scenes;
  }
  EXPECT_GE(scenes, 3);
}

// The stress generator's scenes are what the loader accepts, and a seed is one scene.
TEST(Contract, StressScenesAreValidAndRepeatable) {
  for (std::uint32_t seed = 1; seed <= 50; ++seed) {
    EXPECT_EQ(StressSceneJson(seed), StressSceneJson(seed));
    EXPECT_NO_THROW(ParseScene(StressSceneJson(seed), "stress")) << seed;
  }
}

// The image is a function of the scene, size, mode and path: the same bytes for any tile
// size, thread count and band of rows, on every path, at odd sizes.
std::vector<std::uint8_t> Render(const Scene& scene, int width, int height, ShadeMode mode,
                                 const std::string& path, int tile, int threads, int band) {
  std::vector<std::uint8_t> bytes;
  tbb::task_arena arena(threads);
  arena.execute([&] {
    PlanOptions po;
    po.width = width, po.height = height, po.mode = mode, po.tile_size = tile;
    po.threads = threads;
    const FrameSetup setup = SetUpFrame(scene, po, path);
    Framebuffer frame(OutputSpec{width, height, 4, PixelType::kU8});
    for (int y = 0; y < height; y += band)
      RenderRows(setup.plan, setup.kernel, frame.View(), y, std::min(height, y + band),
                 nullptr);
    const auto* p = static_cast<const std::uint8_t*>(frame.data());
    bytes.assign(p, p + frame.bytes());
  });
  return bytes;
}

TEST(Contract, IdenticalBytesForAnyTileThreadsAndBands) {
  std::vector<std::pair<std::string, Scene>> scenes;
  scenes.emplace_back("canonical", test::Canonical());
  scenes.emplace_back("canonical before a wide one", test::CanonicalBeforeAWideOne());
  scenes.emplace_back("random1000", LoadScene(test::SourceDir() + "/scenes/random1000.json"));
  scenes.emplace_back("disc", LoadScene(test::SourceDir() + "/tests/regression/disc-face-on.json"));
  struct Split {
    int tile, threads, band;
  };
  const Split splits[] = {{1, 1, 1000}, {7, 2, 1000}, {13, 2, 7}, {64, 1, 1000},
                          {4096, 2, 1000}, {0, 1, 1}, {0, 2, 33}};
  for (const auto& [name, scene] : scenes)
    for (const ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
      for (const std::string& path : DefaultVerifyPaths(true)) {
        const auto reference = Render(scene, 203, 157, mode, path, 0, 2, 1000);
        for (const Split& s : splits)
          ASSERT_EQ(Render(scene, 203, 157, mode, path, s.tile, s.threads, s.band), reference)
              << name << (mode == ShadeMode::kLit ? " lit " : " unlit ") << path << ", tile "
              << s.tile << ", " << s.threads << " threads, bands of " << s.band;
      }
}

// The plan's routes (ChooseRoute): the thin disc takes the double path, the canonical
// ellipsoids the float path as it is, and the small far ones of random1000 whose cheap normal
// falls short the offset normal (their records marked so that no kernel takes the cheap one,
// and no one-light dot products); a plan for the double path routes nothing.
TEST(Contract, EachEllipsoidTakesTheRouteItsErrorsAllow) {
  PlanOptions po;
  po.double_records = false;
  const FramePlan canonical = BuildFramePlan(test::Canonical(), po);
  EXPECT_EQ(canonical.double_path_count, 0u);
  EXPECT_EQ(canonical.offset_normal_count, 0u);
  const Scene disc = LoadScene(test::SourceDir() + "/tests/regression/disc-face-on.json");
  const FramePlan routed = BuildFramePlan(disc, po);
  EXPECT_EQ(routed.double_path_count, 1u);
  EXPECT_EQ(routed.frame.c.size(), 1u);  // the double path's records, formed for it
  const FramePlan random = BuildFramePlan(
      LoadScene(test::SourceDir() + "/scenes/random1000.json"), po);
  EXPECT_EQ(random.double_path_count, 0u);
  EXPECT_GT(random.offset_normal_count, 0u);
  std::size_t marked = 0;  // (a kappa of its own is finite)
  for (std::size_t k = 0; k < random.frame.count(); ++k) {
    if (!std::isinf(random.frame.shade_geom_f[k].kappa)) continue;
    ++marked;
    EXPECT_EQ(OneLightFor(random.frame, k), nullptr) << k;
  }
  EXPECT_EQ(marked, random.offset_normal_count);
  po.family = KernelFamily::kScalarDouble;
  po.double_records = true;
  EXPECT_EQ(BuildFramePlan(disc, po).double_path_count, 0u);
}

// QuickFloat, the plan's shortcut for most lit ellipsoids, accepts the float path only where
// ChooseRoute does: over the stress generator's scenes and random1000, for every ellipsoid,
// with its o', 1/A and material rounded to float as the records hold them; and it accepts
// what ChooseRoute does on random1000 (every ellipsoid but those it routes otherwise).
TEST(Contract, QuickFloatAcceptsOnlyWhatChooseRouteAccepts) {
  std::vector<Scene> scenes{LoadScene(test::SourceDir() + "/scenes/random1000.json")};
  for (std::uint32_t seed = 1; seed <= 200; ++seed)
    scenes.push_back(ParseScene(StressSceneJson(seed), "stress-" + std::to_string(seed)));
  for (const Scene& s : scenes) {
    glm::dvec3 diffuse_light(0.0), specular_light(0.0);
    for (const PointLight& l : s.lights) diffuse_light += l.diffuse, specular_light += l.specular;
    const double window = s.camera.window_distance;
    std::size_t accepted = 0, float_path = 0;
    for (std::size_t i = 0; i < s.ellipsoids.size(); ++i) {
      const glm::dvec3 axes = s.ellipsoids.Axes(i), centre = s.ellipsoids.Centre(i);
      const Material& mat = s.ellipsoids.material[i];
      const glm::dvec3 inv = 1.0 / axes, o = (s.camera.eye - centre) * inv;
      Material rounded;  // as ShadeF holds it
      for (int c = 0; c < 3; ++c)
        rounded.diffuse[c] = float(mat.diffuse[c]), rounded.specular[c] = float(mat.specular[c]);
      rounded.n = float(mat.n);
      const double len2_max = 4.0 * window * window;  // a window about as wide as it is far
      const PrecisionInput in{centre, axes, &mat, s.camera.eye, diffuse_light, specular_light,
                              len2_max, window, ShadeMode::kLit, s.lights.data(),
                              s.lights.size()};
      const Route exact = ChooseRoute(KernelFamily::kSimd, in);
      const bool quick = QuickFloat(glm::dvec3(glm::vec3(o)), glm::dvec3(glm::vec3(inv)),
                                    rounded, in);
      if (quick) EXPECT_EQ(exact, Route::kFloat) << s.source << " " << i;
      accepted += quick;
      float_path += exact == Route::kFloat;
    }
    if (s.source.find("random1000") != std::string::npos) EXPECT_EQ(accepted, float_path);
  }
}

}  // namespace
}  // namespace ell
