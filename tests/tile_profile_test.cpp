// Per-tile profiling: the records, the CSV, the trace and the heatmap.
#include "src/profile/tile_profile.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "src/scene/random_scene.h"
#include "tests/test_util.h"

namespace ell {
namespace {

namespace fs = std::filesystem;

struct Profiled {
  FramePlan plan;
  std::unique_ptr<TileProfiler> profile;
  std::vector<std::uint8_t> pixels;  // RGBA8
};

Profiled RenderProfiled(const Scene& scene, int w, int h, int tile, int threads,
                        PlanOptions po = {}) {
  po.width = w, po.height = h, po.tile_size = tile;
  Profiled r{BuildFramePlan(scene, po), nullptr, {}};
  r.profile = std::make_unique<TileProfiler>(r.plan, "test");
  Framebuffer frame(OutputSpec{w, h, 4, PixelType::kU8});
  tbb::task_arena arena(threads);
  arena.execute([&] {
    RenderFrame(r.plan, SelectKernel("auto"), frame.View(), nullptr, r.profile.get());
  });
  r.profile->Finish();
  const auto* p = static_cast<const std::uint8_t*>(frame.data());
  r.pixels.assign(p, p + frame.bytes());
  return r;
}

Scene Busy() { return RandomScene(11, 300, {0.01, 0.08}); }

TEST(TileProfile, RecordsCoverTheFrameOnceAndCountHits) {
  const Profiled r = RenderProfiled(Busy(), 203, 150, 16, 2);
  const auto& recs = r.profile->records();
  ASSERT_EQ(recs.size(), r.plan.tiles.size());
  std::vector<int> covered(203 * 150, 0);
  std::uint64_t hits = 0, rays = 0;
  for (const TileRecord& t : recs) {
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) ++covered[y * 203 + x];
    hits += t.hits, rays += t.rays;
    EXPECT_GE(t.thread, 0);
    EXPECT_LE(t.start_ns, t.end_ns);
  }
  for (int c : covered) ASSERT_EQ(c, 1);
  EXPECT_EQ(rays, 203u * 150u);
  // The hit counts agree with the image's coverage.
  std::uint64_t covered_px = 0;
  for (std::size_t k = 3; k < r.pixels.size(); k += 4) covered_px += r.pixels[k] == 255;
  EXPECT_EQ(hits, covered_px);
  EXPECT_GT(hits, 0u);
}

// Covered tiles of an unlit frame run no kernel: the band fills them with their ellipsoid's
// colour. Their records still say every ray hit and none was tested, on the band's thread.
TEST(TileProfile, CoveredTilesCountEveryRayAsAHitWithoutTests) {
  PlanOptions po;
  po.mode = ShadeMode::kUnlit;
  po.double_records = false;  // the SIMD kernels' plan: the one that marks covered tiles
  const Profiled r = RenderProfiled(test::Canonical(), 512, 512, 16, 2, po);
  const auto& recs = r.profile->records();
  ASSERT_EQ(recs.size(), r.plan.tiles.size());
  std::size_t covers = 0;
  std::uint64_t hits = 0;
  for (std::size_t k = 0; k < recs.size(); ++k) {
    const TileRecord& t = recs[k];
    hits += t.hits;
    if (r.plan.TileCover(k) < 0) continue;
    ++covers;
    EXPECT_EQ(t.hits, t.rays) << "tile " << k;
    EXPECT_EQ(t.tests, 0u) << "tile " << k;
    EXPECT_GE(t.thread, 0) << "tile " << k;
    EXPECT_EQ(t.start_ns, t.end_ns) << "tile " << k;
  }
  EXPECT_GT(covers, 10u);
  std::uint64_t covered_px = 0;
  for (std::size_t k = 3; k < r.pixels.size(); k += 4) covered_px += r.pixels[k] == 255;
  EXPECT_EQ(hits, covered_px);
}

// A lit frame's run of covered tiles is one kernel call (KernelJobs): its interval is split
// over its tiles, one after another on one thread, each of them its own pixels' hits and
// tests (every ray a hit of the cover).
TEST(TileProfile, CoveredRunsSplitTheirIntervalOverTheirTiles) {
  PlanOptions po;
  po.double_records = false;  // the SIMD kernels' plan: the one that marks covered tiles
  const Profiled r = RenderProfiled(test::CanonicalBeforeAWideOne(), 512, 512, 16, 2, po);
  const auto& recs = r.profile->records();
  std::size_t runs = 0;
  for (const TileRun& job : KernelJobs(r.plan)) {
    runs += job.end - job.first > 1;
    for (std::size_t k = job.first; k < job.end; ++k) {
      const TileRecord& t = recs[k];
      EXPECT_LE(t.start_ns, t.end_ns) << "tile " << k;
      EXPECT_GE(t.thread, 0) << "tile " << k;
      if (job.end - job.first == 1) continue;
      EXPECT_EQ(t.hits, t.rays) << "tile " << k;
      EXPECT_EQ(t.tests, t.rays) << "tile " << k;
      if (k == job.first) continue;
      EXPECT_EQ(t.start_ns, recs[k - 1].end_ns) << "tile " << k;
      EXPECT_EQ(t.thread, recs[k - 1].thread) << "tile " << k;
    }
  }
  EXPECT_GT(runs, 20u);
}

TEST(TileProfile, IntervalsOnOneThreadNeverOverlap) {
  const Profiled r = RenderProfiled(Busy(), 256, 256, 8, 2);
  std::map<int, std::vector<std::pair<std::int64_t, std::int64_t>>> by_thread;
  for (const TileRecord& t : r.profile->records())
    by_thread[t.thread].push_back({t.start_ns, t.end_ns});
  for (auto& [thread, v] : by_thread) {
    std::sort(v.begin(), v.end());
    for (std::size_t k = 1; k < v.size(); ++k)
      ASSERT_LE(v[k - 1].second, v[k].first) << "thread " << thread;
  }
  const ProfileSummary s = Summarize(*r.profile);
  EXPECT_EQ(s.tiles, r.plan.tiles.size());
  EXPECT_LE(s.min_ms, s.median_ms);
  EXPECT_LE(s.median_ms, s.p99_ms);
  EXPECT_LE(s.p99_ms, s.max_ms);
  EXPECT_GE(s.imbalance, 1.0);
  ASSERT_FALSE(s.slowest.empty());
  EXPECT_EQ(r.profile->records()[s.slowest[0]].ms(), s.max_ms);
}

class ProfileFiles : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ell_profile_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ProfileFiles, CsvHasAHeaderAndOneRowATile) {
  const Profiled r = RenderProfiled(test::Canonical(), 120, 90, 16, 2);
  const std::string path = (dir_ / "p.tiles.csv").string();
  WriteTilesCsv(*r.profile, path);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "tile,x0,y0,x1,y1,thread,start_ns,end_ns,ms,rays,candidates,tests,hits,target");
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 13) << line;
    ++rows;
  }
  EXPECT_EQ(rows, r.plan.tiles.size());
}

TEST_F(ProfileFiles, TraceIsJsonWithOneCompleteEventATile) {
  const Profiled r = RenderProfiled(test::Canonical(), 120, 90, 16, 2);
  const std::string path = (dir_ / "p.trace.json").string();
  WriteTrace(*r.profile, path);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  std::size_t complete = 0;
  for (const auto& e : j.at("traceEvents")) {
    if (e.at("ph") == "X" && e.at("cat") == "tile") {
      ++complete;
      EXPECT_GE(e.at("dur").get<double>(), 0.0);
      EXPECT_TRUE(e.at("args").contains("tests"));
    }
  }
  EXPECT_EQ(complete, r.plan.tiles.size());
}

TEST_F(ProfileFiles, HeatmapHasTheStatedSize) {
  for (auto [w, h] : {std::pair{120, 90}, {3000, 1000}}) {
    Profiled r = RenderProfiled(test::Canonical(), w, h, 32, 2);
    const std::string path = (dir_ / "p.heatmap.png").string();
    WriteHeatmap(*r.profile, path);
    auto in = OIIO::ImageInput::open(path);
    ASSERT_TRUE(in);
    const HeatmapSize want = HeatmapSizeFor(w, h);
    EXPECT_EQ(in->spec().width, want.width);
    EXPECT_EQ(in->spec().height, want.height);
    EXPECT_LE(std::max(want.width, want.map_height), 2048);
    EXPECT_EQ(want.width, std::min(w, 2048));
  }
}

// The colour scale spans the 1st to the 99th percentile of the tiles' times: one tile a
// hundred times slower than the rest is outlined in red and leaves the others' colours
// spread over the scale (the fastest and the slowest of them far apart), where a scale to
// the maximum made them one colour.
TEST_F(ProfileFiles, HeatmapScaleLeavesOutOutliersAndMarksThem) {
  Profiled r = RenderProfiled(test::Canonical(), 256, 256, 16, 2);
  TileProfiler& p = *r.profile;
  const std::size_t n = p.records().size(), slow = n / 2;
  for (std::size_t k = 0; k < n; ++k) {
    p[k].start_ns = 0;
    p[k].end_ns = std::int64_t(k == slow ? 100 * n : k + 1) * 1000;
  }
  const std::string path = (dir_ / "o.heatmap.png").string();
  WriteHeatmap(p, path);
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  const int w = in->spec().width, h = in->spec().height;
  std::vector<std::uint8_t> px(std::size_t(w) * h * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  const auto at = [&](int x, int y) {
    const std::uint8_t* q = &px[(std::size_t(y) * w + x) * 3];
    return std::array<int, 3>{q[0], q[1], q[2]};
  };
  const TileRecord& s = p.records()[slow];
  EXPECT_EQ(at(s.x0, s.y0), (std::array<int, 3>{255, 0, 0}));  // its outline
  // The fastest tile and the slowest but one, each at its centre: far apart on the scale.
  const TileRecord& first = p.records()[0];
  const TileRecord& last = p.records()[n - 1];
  const auto a = at((first.x0 + first.x1) / 2, (first.y0 + first.y1) / 2);
  const auto b = at((last.x0 + last.x1) / 2, (last.y0 + last.y1) / 2);
  EXPECT_GT(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]), 200);
}

}  // namespace
}  // namespace ell
