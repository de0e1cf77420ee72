// Whole frames: the renderer against the independent long-double oracle (src/verify/oracle.h),
// golden images, and invariance under thread count and tile size.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <tbb/task_arena.h>

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "src/render/fill_policy.h"
#include "src/render/render.h"
#include "src/verify/oracle.h"
#include "tests/test_util.h"

namespace ell {
namespace {

// A ray this close (relative) to a decision may go either way in float/double arithmetic
// (docs/contract.md "Exactness"); the renderer's stated precision.
constexpr long double kDecisionEps = 1e-6L;

struct Agreement {
  int pixels = 0, near_decision = 0, hit_mismatch = 0, colour_mismatch = 0, max_lsb = 0;
};

Agreement CompareWithOracle(const Scene& scene, const test::RenderSettings& rs) {
  const auto px = test::Render8(scene, rs);
  const int ch = rs.alpha ? 4 : 3;
  Agreement a;
  for (int j = 0; j < rs.height; ++j)
    for (int i = 0; i < rs.width; ++i) {
      const oracle::Sample o = oracle::Trace(scene, rs.width, rs.height, i, j);
      const std::uint8_t* p = &px[(std::size_t(j) * rs.width + i) * ch];
      ++a.pixels;
      const bool near = o.tangency < kDecisionEps || o.window < kDecisionEps ||
                        (o.id >= 0 && o.tie < kDecisionEps);
      if (near) {
        ++a.near_decision;
        continue;
      }
      oracle::V3 want = o.colour;
      if (o.id >= 0 && rs.mode == ShadeMode::kUnlit) {
        const auto& d = scene.ellipsoids.material[o.id].diffuse;
        want = {d.x, d.y, d.z};
      }
      const int expect[3] = {oracle::Level(want.x), oracle::Level(want.y),
                             oracle::Level(want.z)};
      int lsb = 0;
      for (int k = 0; k < 3; ++k) lsb = std::max(lsb, std::abs(int(p[k]) - expect[k]));
      a.max_lsb = std::max(a.max_lsb, lsb);
      a.colour_mismatch += lsb > 1;
      // Unlit 8-bit pixels must be exact (contract: computed in double from the diffuse colour).
      if (rs.mode == ShadeMode::kUnlit) a.colour_mismatch += lsb > 0;
      if (ch == 4) a.hit_mismatch += (p[3] == 255) != (o.id >= 0);
    }
  return a;
}

struct OracleCase {
  const char* name;
  int width, height;
  ShadeMode mode;
  const char* simd;
};

void PrintTo(const OracleCase& c, std::ostream* os) { *os << c.name; }

class RenderVsOracle : public testing::TestWithParam<OracleCase> {};

// Done-when of the renderer issue: within 1 LSB of an independent double-precision (here
// long double) rendering of the contract on every pixel not within kDecisionEps of a decision.
TEST_P(RenderVsOracle, CanonicalWithinOneLsb) {
  const OracleCase& c = GetParam();
  test::RenderSettings rs;
  rs.width = c.width, rs.height = c.height, rs.mode = c.mode, rs.simd = c.simd;
  rs.alpha = true;
  const Agreement a = CompareWithOracle(test::Canonical(), rs);
  RecordProperty("near_decision", a.near_decision);
  std::printf("  %s: %d pixels, %d near a decision, max %d LSB\n", c.name, a.pixels,
              a.near_decision, a.max_lsb);
  EXPECT_EQ(a.hit_mismatch, 0);
  EXPECT_EQ(a.colour_mismatch, 0) << "max error " << a.max_lsb << " LSB";
  EXPECT_LT(a.near_decision, a.pixels / 1000 + 1);
}

const OracleCase kOracleCases[] = {
    {"Lit512", 512, 512, ShadeMode::kLit, "scalar"},
    {"Unlit512", 512, 512, ShadeMode::kUnlit, "scalar"},
    {"LitWide640x360", 640, 360, ShadeMode::kLit, "scalar"},
    {"UnlitTall360x640", 360, 640, ShadeMode::kUnlit, "scalar"},
    {"LitFloat512", 512, 512, ShadeMode::kLit, "scalar-float"},
    {"UnlitFloatWide300x200", 300, 200, ShadeMode::kUnlit, "scalar-float"},
    // The default path, as `render` runs it (the best SIMD target here, its plan).
    {"LitAuto512", 512, 512, ShadeMode::kLit, "auto"},
    {"UnlitAuto512", 512, 512, ShadeMode::kUnlit, "auto"},
    {"LitAutoWide640x360", 640, 360, ShadeMode::kLit, "auto"},
    {"UnlitAutoTall360x640", 360, 640, ShadeMode::kUnlit, "auto"},
};
INSTANTIATE_TEST_SUITE_P(All, RenderVsOracle, testing::ValuesIn(kOracleCases),
                         [](const auto& info) { return std::string(info.param.name); });

// A busier scene with a custom camera and several lights, against the oracle too.
TEST(Render, ManyEllipsoidsCustomCameraAndLightsMatchOracle) {
  std::string json = R"({"camera":{"eye":[0.2,1.5,-1],"lookat":[0.3,-1,1],"up":[0,1,0],
    "window_distance":0.7},"lights":[
    {"x":2,"y":2,"z":-2,"ambient":[0.2,0.2,0.2],"diffuse":[0.8,0.7,0.6],"specular":[1,1,1]},
    {"x":-1,"y":0,"z":0,"ambient":[0,0,0],"diffuse":[0.3,0.3,0.9],"specular":[0.5,0.5,0.5]}],
    "ellipsoids":[)";
  std::srand(7);
  auto u = [] { return double(std::rand()) / RAND_MAX; };
  for (int k = 0; k < 40; ++k) {
    if (k) json += ",";
    // std::string("[") first: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
    json += test::Element(u(), u(), u(), 0.02 + 0.2 * u(), 0.02 + 0.2 * u(), 0.02 + 0.2 * u(),
                          std::string("[") + std::to_string(u()) + "," + std::to_string(u()) +
                              "," + std::to_string(u()) + "]",
                          double(k % 12));
  }
  json += "]}";
  const Scene s = ParseScene(json, "random.json");
  for (const char* simd : {"scalar", "scalar-float"}) {
    test::RenderSettings rs;
    rs.width = 160, rs.height = 120, rs.alpha = true, rs.simd = simd;
    const Agreement a = CompareWithOracle(s, rs);
    EXPECT_EQ(a.hit_mismatch, 0) << simd;
    EXPECT_EQ(a.colour_mismatch, 0) << simd << ": max error " << a.max_lsb << " LSB";
  }
}

// A light straight behind the middle ellipsoid, on the middle pixel's ray at odd sizes: there
// L = -V, so the contract gives no specular term; where a path's L + V is rounding instead of 0, its
// direction makes N.H anything (the SIMD paths' 77 LSB before kOppositeHLen2). Both scalar
// paths against the oracle (the SIMD ones: TestLightStraightBehindAHit).
TEST(Render, LightStraightBehindAHitMatchesOracle) {
  const Scene s = test::CanonicalLitFromBehind();
  for (const char* simd : {"scalar", "scalar-float"})
    for (int size : {33, 511}) {
      test::RenderSettings rs;
      rs.width = rs.height = size, rs.simd = simd;
      const Agreement a = CompareWithOracle(s, rs);
      EXPECT_EQ(a.colour_mismatch, 0) << simd << " at " << size << ": max error " << a.max_lsb
                                      << " LSB";
    }
}

// Determinism: the same bytes for any thread count and tile size.
TEST(Render, IdenticalForAnyThreadCountAndTileSize) {
  const Scene s = test::Canonical();
  test::RenderSettings rs;
  rs.width = 203, rs.height = 157, rs.alpha = true;
  const auto reference = test::Render8(s, rs);
  for (int threads : {1, 2, 3})
    for (int tile : {1, 7, 32, 500}) {
      rs.tile = tile;
      tbb::task_arena arena(threads);
      std::vector<std::uint8_t> px;
      arena.execute([&] { px = test::Render8(s, rs); });
      ASSERT_EQ(px, reference) << threads << " threads, tile " << tile;
    }
}

// A lit frame's runs of covered tiles are one kernel call each (KernelJobs, KernelJobEnd):
// every tile the kernel renders is in exactly one job, in tile order; a job of several
// tiles is side by side in one row, all covered by the same ellipsoid, within one aligned
// block of kCoveredRunTiles columns, and ends only where its block or its run does; and
// the frame is the same bytes as each of its tiles rendered by a call of its own. Unlit
// frames (whose covered tiles are fills) keep one tile a job.
TEST(Render, CoveredRunsAreTheirTilesRenderedApart) {
  const Scene s = test::CanonicalBeforeAWideOne();
  for (const ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
    for (const int tile : {16, 8}) {  // (8 is planned as 16: a multiple of kMaxPacketLanes)
      PlanOptions po;
      po.width = po.height = 768, po.mode = mode, po.tile_size = tile;
      po.double_records = false;  // the SIMD kernels' plan, with covered tiles marked
      const FramePlan plan = BuildFramePlan(s, po);
      const std::vector<TileRun> jobs = KernelJobs(plan);
      std::size_t next = 0, runs = 0, longest = 0;
      for (const TileRun& job : jobs) {
        for (; next < job.first; ++next) ASSERT_FALSE(NeedsKernel(plan, next)) << next;
        ASSERT_LT(job.first, job.end);
        ASSERT_LE(job.end - job.first, kCoveredRunTiles);
        for (std::size_t k = job.first; k < job.end; ++k) {
          ASSERT_TRUE(NeedsKernel(plan, k)) << k;
          if (k == job.first) continue;
          EXPECT_EQ(plan.TileCover(k), plan.TileCover(job.first)) << k;
          EXPECT_GE(plan.TileCover(k), 0) << k;
          EXPECT_EQ(plan.tiles[k].y0, plan.tiles[job.first].y0) << k;
          EXPECT_EQ(plan.tiles[k].x0, plan.tiles[k - 1].x1) << k;
        }
        // It ends where its row's aligned block does, or where the run does.
        const std::size_t column = job.first % plan.tiles.tiles_x();
        const std::size_t block_end =
            job.first - column + std::min(plan.tiles.tiles_x(),
                                          (column / kCoveredRunTiles + 1) * kCoveredRunTiles);
        ASSERT_LE(job.end, block_end) << job.first;
        if (job.end < block_end && plan.TileCover(job.first) >= 0 && mode == ShadeMode::kLit &&
            plan.tile_size % kMaxPacketLanes == 0) {
          EXPECT_NE(plan.TileCover(job.end), plan.TileCover(job.first)) << job.end;
        }
        runs += job.end - job.first > 1;
        longest = std::max(longest, job.end - job.first);
        next = job.end;
      }
      for (; next < plan.tiles.size(); ++next) ASSERT_FALSE(NeedsKernel(plan, next)) << next;
      if (mode == ShadeMode::kUnlit) {
        EXPECT_EQ(runs, 0u) << tile << " px tiles";
        continue;
      }
      EXPECT_GT(runs, 50u);
      EXPECT_EQ(longest, kCoveredRunTiles);
      // The frame, then every kernel tile cleared to another value and rendered alone.
      for (const int channels : {3, 4}) {
        const OutputSpec spec{po.width, po.height, channels, PixelType::kU8};
        Framebuffer whole(spec), apart(spec);
        RenderFrame(plan, SimdKernel(), whole.View(), nullptr);
        const PixelBuffer view = apart.View();
        auto* bytes = static_cast<std::uint8_t*>(view.data);
        std::memcpy(bytes, whole.data(), whole.bytes());
        const std::ptrdiff_t stride = view.row_stride;
        for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
          if (!NeedsKernel(plan, k)) continue;
          const Tile t = plan.tiles[k];
          for (int y = t.y0; y < t.y1; ++y)
            std::memset(bytes + y * stride + t.x0 * channels, 0xCD,
                        std::size_t(t.x1 - t.x0) * channels);
          SimdKernel().trace(plan.frame, MakeTileJob(plan, k, view, 0, po.height));
          if (plan.HasDoublePath(k)) TraceDoublePath(plan, k, view, 0, po.height);
        }
        ASSERT_EQ(std::memcmp(whole.data(), apart.data(), whole.bytes()), 0)
            << channels << " channels, " << SimdKernel().name;
      }
    }
}

// Every byte of the frame is written, whatever the buffer held, and clearing the background
// with non-temporal stores (frames beyond kNonTemporalBytes; runs of 1 KiB and more) writes
// the same bytes, also on rows that are not 16-byte aligned (1100 x 3 bytes). The 1100 px
// frames have four bands of whole background rows, which a FillPolicy whose every run is a
// window writes both ways (streamed, streamed, then ordinary stores).
TEST(Render, NonTemporalClearsWriteTheSameBytes) {
  const Scene s = test::Canonical();
  for (const char* simd : {"auto", "scalar"})
    for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit})
      for (bool alpha : {false, true})
        for (int width : {203, 1100}) {
          test::RenderSettings rs;
          rs.width = width, rs.height = 157, rs.mode = mode, rs.alpha = alpha, rs.simd = simd;
          rs.tile = width == 1100 ? 16 : 0;
          const auto reference = test::Render8(s, rs);
          rs.prefill = 0xCD;
          for (bool non_temporal : {false, true}) {
            FillPolicy fills(1);
            rs.non_temporal = non_temporal, rs.fills = &fills;
            ASSERT_EQ(test::Render8(s, rs), reference)
                << simd << " width " << width << (alpha ? " alpha" : "")
                << (non_temporal ? " non-temporal" : "");
            if (non_temporal && width == 1100) {
              EXPECT_GT(fills.streamed_bytes(), 0u) << simd;
              EXPECT_GT(fills.plain_bytes(), 0u) << simd;
            }
          }
        }
}

// Renders on different paths run side by side in one process: a kernel and a plan's SIMD
// target are values, and choosing one changes nothing another render reads. Every path's
// frames rendered at once on threads of their own are its frames rendered alone, and the
// best target stays what "auto" picks.
TEST(Render, PathsRunSideBySide) {
  std::vector<std::string> paths = SupportedTargetNames();
  paths.push_back("scalar");
  const std::string best = SelectKernel("auto").name;
  for (const std::string& path : paths)
    EXPECT_EQ(SelectKernel(path).name, path == "scalar" ? "scalar-double" : path);
  test::RenderSettings rs;
  rs.width = 203, rs.height = 157;
  std::vector<std::vector<std::uint8_t>> alone;
  for (const std::string& path : paths) {
    rs.simd = path;
    alone.push_back(test::Render8(test::Canonical(), rs));
  }
  std::vector<std::vector<std::uint8_t>> together(paths.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < paths.size(); ++i)
    threads.emplace_back([&, i] {
      test::RenderSettings mine = rs;
      mine.simd = paths[i];
      for (int round = 0; round < 3; ++round) together[i] = test::Render8(test::Canonical(), mine);
    });
  for (std::thread& t : threads) t.join();
  for (std::size_t i = 0; i < paths.size(); ++i) EXPECT_EQ(together[i], alone[i]) << paths[i];
  EXPECT_EQ(SelectKernel("auto").name, best);
}

// The render API (src/render/render.h): a request with a plan built already renders what
// the same request with the scene does, into a buffer or into nothing (streamed); the
// profile comes back finished, a record a tile; a request without a frame is refused.
TEST(Render, RequestsWithAPlanOrASceneRenderTheSame) {
  const Scene scene = test::Canonical();
  const OutputSpec spec{203, 157, 3, PixelType::kU8};
  RenderRequest request;
  request.scene = &scene;
  request.plan_options.width = spec.width, request.plan_options.height = spec.height;
  request.kernel = SelectKernel("auto");
  request.profile = true;
  Framebuffer a(spec), b(spec);
  request.buffer = a.View();
  const RenderResult planned = Render(request);
  ASSERT_NE(planned.plan, nullptr);
  EXPECT_EQ(planned.plan, planned.own_plan.get());
  ASSERT_NE(planned.profile, nullptr);
  EXPECT_EQ(planned.profile->records().size(), planned.plan->tiles.size());
  EXPECT_GT(planned.stats.counts.hits, 0u);

  RenderRequest again = request;
  again.scene = nullptr;
  again.plan = planned.plan;
  again.profile = false;
  again.buffer = b.View();
  const RenderResult given = Render(again);
  EXPECT_EQ(given.plan, planned.plan);
  EXPECT_EQ(given.own_plan, nullptr);
  EXPECT_EQ(given.path_name, planned.path_name);
  EXPECT_EQ(given.stats.counts.hits, planned.stats.counts.hits);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.bytes()), 0);

  again.buffer = PixelBuffer{};  // streamed into no sink: rendered, not written
  again.spec = spec;
  EXPECT_EQ(Render(again).stats.counts.hits, planned.stats.counts.hits);

  RenderRequest none;
  EXPECT_THROW(Render(none), std::invalid_argument);
}

TEST(Render, EmptySceneIsBlackAndTransparent) {
  test::RenderSettings rs;
  rs.alpha = true;
  for (std::uint8_t v : test::Render8(Scene{}, rs)) ASSERT_EQ(v, 0);
}

// Golden images (tests/golden/, made by this renderer once it matched the oracle above):
// OIIO's comparison, failing on any channel more than 1 LSB away.
class Golden : public testing::TestWithParam<ShadeMode> {};

TEST_P(Golden, CanonicalMatchesGoldenPng) {
  const ShadeMode mode = GetParam();
  const std::string name = mode == ShadeMode::kLit ? "canonical_lit_512.png"
                                                   : "canonical_unlit_512.png";
  OIIO::ImageBuf golden(test::SourceDir() + "/tests/golden/" + name);
  ASSERT_TRUE(golden.read()) << golden.geterror();
  test::RenderSettings rs;
  rs.width = rs.height = 512, rs.mode = mode;
  auto px = test::Render8(test::Canonical(), rs);
  OIIO::ImageBuf ours(OIIO::ImageSpec(512, 512, 3, OIIO::TypeDesc::UINT8), px.data());
  const auto r = OIIO::ImageBufAlgo::compare(ours, golden, 1.5f / 255, 0.5f / 255);
  EXPECT_FALSE(r.error);
  EXPECT_EQ(r.nfail, 0u) << "max error " << r.maxerror * 255 << " LSB at " << r.maxx << ","
                         << r.maxy;
}
INSTANTIATE_TEST_SUITE_P(Modes, Golden, testing::Values(ShadeMode::kLit, ShadeMode::kUnlit),
                         [](const auto& info) {
                           return info.param == ShadeMode::kLit ? "Lit" : "Unlit";
                         });

}  // namespace
}  // namespace ell
