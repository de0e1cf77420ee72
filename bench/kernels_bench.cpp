// Kernel throughput, one thread: ray-ellipsoid tests per second on a fixed candidate list
// (no culling can flatter it), for the scalar paths and every SIMD target; and the
// machine's FMA rate per target, the bound the intersection is measured against.
#include <benchmark/benchmark.h>

#include <cstring>
#include <string>
#include <tuple>
#include <vector>

#include "bench/bench_util.h"
#include "bench/fma_peak.h"
#include "src/image/image_sink.h"
#include "src/render/render_frame.h"

namespace ell::bench {
namespace {

// 64 wide, flat ellipsoids stacked in depth across the whole view: every ray has a real
// root pair with every candidate, so every test runs the full quadratic (sqrt and both
// divisions); the nearest wins. Unlit, so shading costs one gather a pixel.
Scene Stack(int count) {
  Scene s;
  for (int k = 0; k < count; ++k)
    s.ellipsoids.Add({0.5, 0.5, 0.5 + 0.005 * k}, {4.0, 4.0, 0.25},
                     Material{{0.1, 0.1, 0.1}, {0.5, 0.5, 0.5}, {0.3, 0.3, 0.3}, 5});
  return s;
}

constexpr int kCandidates = 64;
constexpr int kTileW = 64, kTileH = 16;

void BM_Intersect(benchmark::State& state, const std::string& path) {
  const Kernel kernel = SelectKernel(path);
  // Brute force: every candidate tested by every ray (no rectangles, no early exit).
  PlanOptions po;
  po.width = kTileW, po.height = kTileH, po.mode = ShadeMode::kUnlit, po.cull = false;
  const FramePlan plan = BuildFramePlan(Stack(kCandidates), po);
  Framebuffer frame(OutputSpec{kTileW, kTileH, 3, PixelType::kU8});
  TileJob job;
  job.x1 = kTileW, job.y1 = kTileH;
  job.candidates = plan.Candidates(0);
  job.num_candidates = plan.NumCandidates(0);
  job.out = frame.View();
  TileCounts counts;
  for (auto _ : state) {
    counts = kernel.trace(plan.frame, job);
    benchmark::DoNotOptimize(frame.data());
    benchmark::ClobberMemory();
  }
  const double tests = double(kTileW) * kTileH * kCandidates;
  if (double(counts.tests) != tests) state.SkipWithError("the kernel skipped tests");
  state.SetItemsProcessed(std::int64_t(state.iterations() * tests));
  state.counters["tests/s"] = benchmark::Counter(tests, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(kernel.name);
}

// The kernel alone on the canonical 16384^2 frame's traced tiles (every tile with candidates
// but an unlit covered one: what the renderer hands the kernel, in its jobs: KernelJobs,
// a lit frame's runs of covered tiles one call each), one thread, each job's pixels
// written into one band-sized buffer that stays in the caches, RGB8 as that frame does: the
// compute part of BM_Frame/*/canonical*/16384 without the memory's noise (a VM's memory
// speed can swing within minutes), for A/B comparisons of kernel changes. Items: traced
// pixels.
void BM_CanonicalTiles(benchmark::State& state, const std::string& target, ShadeMode mode,
                       RsqrtMode rsqrt) {
  const Kernel kernel = SelectKernel(target);
  constexpr int kSize = 16384;
  PlanOptions po;
  po.width = po.height = kSize, po.mode = mode, po.threads = 2, po.rsqrt = rsqrt;
  po.double_records = false;  // as the CLI plans for a SIMD kernel (covered tiles marked)
  const FramePlan plan = BuildFramePlan(Canonical(), po);
  Framebuffer band(OutputSpec{kSize, plan.tile_size, 3, PixelType::kU8});
  const std::vector<TileRun> traced = KernelJobs(plan);  // as RenderRows's calls
  std::uint64_t pixels = 0;
  for (const TileRun& run : traced) {
    const Tile a = plan.tiles[run.first], b = plan.tiles[run.end - 1];
    pixels += std::uint64_t(b.x1 - a.x0) * std::uint64_t(a.y1 - a.y0);
  }
  std::uint64_t hits = 0;
  for (auto _ : state) {
    hits = 0;
    for (const TileRun& run : traced) {
      PixelBuffer out = band.View();
      out.y_origin = plan.tiles[run.first].y0;
      hits += kernel.trace(plan.frame, MakeRunJob(plan, run.first, run.end, out, 0, kSize)).hits;
    }
    benchmark::DoNotOptimize(band.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * pixels));  // traced pixels
  state.counters["jobs"] = double(traced.size());
  state.counters["hit_px"] = double(hits);
  const bool approx = mode == ShadeMode::kLit &&
                      UseApproxRsqrt(plan.frame, kernel.approx_rsqrt_error);
  state.SetLabel(kernel.name + (approx ? ", approximate 1/sqrt" : ""));
}

void BM_FmaPeak(benchmark::State& state, const std::string& target) {
  const std::int64_t t = SelectKernel(target).target;
  const std::size_t iterations = 1 << 16;
  double flops = 0;
  for (auto _ : state) flops = FmaPeak(iterations, t);
  state.counters["flop/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["lanes"] = FmaLanes(t);
  state.SetLabel(FmaTargetName(t));
}

}  // namespace
}  // namespace ell::bench

int main(int argc, char** argv) {
  using namespace ell::bench;
  benchmark::Initialize(&argc, argv);
  for (const std::string& path : Paths())
    benchmark::RegisterBenchmark(("BM_Intersect/" + path).c_str(), BM_Intersect, path);
  for (const std::string& path : ell::SupportedTargetNames())
    for (const auto& [name, mode, rsqrt] :
         {std::tuple{"lit", ell::ShadeMode::kLit, ell::RsqrtMode::kAuto},
          std::tuple{"lit-newton", ell::ShadeMode::kLit, ell::RsqrtMode::kNewton},
          std::tuple{"unlit", ell::ShadeMode::kUnlit, ell::RsqrtMode::kAuto}})
      benchmark::RegisterBenchmark(("BM_CanonicalTiles/" + path + "/" + name).c_str(),
                                   BM_CanonicalTiles, path, mode, rsqrt)
          ->Unit(benchmark::kMillisecond);
  for (const std::string& t : ell::SupportedTargetNames())
    benchmark::RegisterBenchmark(("BM_FmaPeak/" + t).c_str(), BM_FmaPeak, t);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
