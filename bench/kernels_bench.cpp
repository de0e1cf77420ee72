// Kernel throughput, one thread: ray-ellipsoid tests per second on a fixed candidate list
// (no culling can flatter it), for the scalar paths and every SIMD target; and the
// machine's FMA rate per target, the bound the intersection is measured against.
#include <benchmark/benchmark.h>

#include <cstring>
#include <vector>

#include "bench/bench_util.h"
#include "bench/fma_peak.h"
#include "src/image/image_sink.h"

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
  const KernelChoice kernel = SelectKernel(path);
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
    counts = kernel.kernel(plan.frame, job);
    benchmark::DoNotOptimize(frame.data());
    benchmark::ClobberMemory();
  }
  const double tests = double(kTileW) * kTileH * kCandidates;
  if (double(counts.tests) != tests) state.SkipWithError("the kernel skipped tests");
  state.SetItemsProcessed(std::int64_t(state.iterations() * tests));
  state.counters["tests/s"] = benchmark::Counter(tests, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(kernel.name);
}

void BM_FmaPeak(benchmark::State& state, const std::string& target) {
  SelectKernel(target);  // forces the target for FmaPeak's dispatch too
  const std::size_t iterations = 1 << 16;
  double flops = 0;
  for (auto _ : state) flops = FmaPeak(iterations);
  state.counters["flop/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["lanes"] = FmaLanes();
  state.SetLabel(FmaTargetName());
}

}  // namespace
}  // namespace ell::bench

int main(int argc, char** argv) {
  using namespace ell::bench;
  benchmark::Initialize(&argc, argv);
  for (const std::string& path : Paths())
    benchmark::RegisterBenchmark(("BM_Intersect/" + path).c_str(), BM_Intersect, path);
  for (const std::string& t : ell::SupportedTargetNames())
    benchmark::RegisterBenchmark(("BM_FmaPeak/" + t).c_str(), BM_FmaPeak, t);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
