// Frame time, render only (no encode, no page faults: the frame buffer is allocated and
// touched before timing), for the scalar paths and every SIMD target, 1 and 2 threads.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <memory>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "bench/bench_util.h"
#include "bench/fma_peak.h"
#include "bench/store_probe.h"
#include "src/image/image_sink.h"
#include "src/profile/tile_profile.h"
#include "src/render/fill_policy.h"
#include "src/render/render_frame.h"

namespace ell::bench {
namespace {

struct FrameCase {
  std::string name;
  int size;
  bool random1000;
  ShadeMode mode = ShadeMode::kLit;
};

const Scene& SceneFor(bool random1000) {
  static const Scene canonical = Canonical();
  static const Scene random = RandomUnitBox(1000);
  return random1000 ? random : canonical;
}

void BM_Frame(benchmark::State& state, const std::string& path, const FrameCase& c,
              int threads) {
  const Kernel kernel = SelectKernel(path);
  const bool scalar_path = path.rfind("scalar", 0) == 0;
  const FramePlan plan = Plan(SceneFor(c.random1000), c.size, c.size, c.mode, threads,
                              Formula::kPixel, RsqrtMode::kAuto, scalar_path);
  Framebuffer& frame = TouchedFrame(c.size, c.size);
  tbb::task_arena arena(threads);
  for (auto _ : state) {
    arena.execute([&] { RenderPlan(plan, kernel, frame.View()); });
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(c.size) * c.size);
  state.SetLabel(kernel.name);
}

// The SIMD formulas (ell::Formula) on the best target, 2 threads: what accuracy costs.
void BM_Formula(benchmark::State& state, Formula formula, RsqrtMode rsqrt, const FrameCase& c) {
  const Kernel kernel = SelectKernel("auto");
  const FramePlan plan = Plan(SceneFor(c.random1000), c.size, c.size, c.mode, 2, formula, rsqrt);
  Framebuffer& frame = TouchedFrame(c.size, c.size);
  tbb::task_arena arena(2);
  for (auto _ : state) {
    arena.execute([&] { RenderPlan(plan, kernel, frame.View()); });
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(c.size) * c.size);
  state.SetLabel(kernel.name);
}

// Wall-clock seconds of `work`, its memory writes done (benchmark::ClobberMemory).
template <class Work>
double Seconds(const Work& work) {
  const auto start = std::chrono::steady_clock::now();
  work();
  benchmark::ClobberMemory();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The memory-write floor: the same bytes into the same already-touched buffer, in row bands
// over the arena's threads, each way of writing them that
// can be the fastest: memset (`MemsetZeros`; glibc's, rep stosb at this size), the renderer's
// streamed stores (`StreamZeros`: Kernel::clear, as a run of empty tiles is written) and ordinary
// vector stores (`PlainZeros`, which read each line before writing it; on some machines
// the faster of the three in some of their phases). Zero bytes are the background's, most
// of a sparse frame; some machines write zero bytes faster than others, so
// BM_WriteFloorPattern memsets 0x5A for comparison. TouchedFrame's 8-bit frames: a row's
// stride is its bytes.
//
// `write(first_byte, bytes, y0, y1)` for each band of 32 rows, over the arena's threads.
template <class Write>
void InRowBands(Framebuffer& frame, const Write& write) {
  auto* bytes = static_cast<std::uint8_t*>(frame.View().data);
  const std::size_t row = std::size_t(frame.View().row_stride);
  tbb::parallel_for(tbb::blocked_range<int>(0, int(frame.bytes() / row), 32), [&](const auto& r) {
    write(bytes + row * r.begin(), row * (r.end() - r.begin()), r.begin(), r.end());
  });
}
void MemsetFrame(Framebuffer& frame, std::uint8_t value) {
  InRowBands(frame, [&](std::uint8_t* first, std::size_t n, int, int) { std::memset(first, value, n); });
}
void MemsetZeros(Framebuffer& frame) { MemsetFrame(frame, 0); }
void MemsetPattern(Framebuffer& frame) { MemsetFrame(frame, 0x5A); }
void StreamZeros(Framebuffer& frame) {
  const PixelBuffer view = frame.View();
  const int width = int(view.row_stride / view.channels);
  const ClearRectFn clear = SimdKernel().clear;
  InRowBands(frame, [&](std::uint8_t*, std::size_t, int y0, int y1) {
    clear(view, 0, width, y0, y1, true);
  });
}
void PlainZeros(Framebuffer& frame) {
  InRowBands(frame, [](std::uint8_t* first, std::size_t n, int, int) {
    StoreZeros(first, n, StoreKind::kPlain, nullptr);
  });
}
// BM_WriteFloorMixed: the bands streamed as StreamZeros, but one in 16 written with ordinary
// stores (Kernel::clear's other way), as a policy that tries the other way run by run writes a
// frame: what mixing the two costs against either alone (src/render/fill_policy.h).
void MixedZeros(Framebuffer& frame) {
  const PixelBuffer view = frame.View();
  const int width = int(view.row_stride / view.channels);
  const ClearRectFn clear = SimdKernel().clear;
  InRowBands(frame, [&](std::uint8_t*, std::size_t, int y0, int y1) {
    clear(view, 0, width, y0, y1, (y0 / 32) % 16 != 0);
  });
}
using FloorWriter = void (*)(Framebuffer&);

void BM_WriteFloor(benchmark::State& state, int size, int threads, FloorWriter write) {
  Framebuffer& frame = TouchedFrame(size, size);
  tbb::task_arena arena(threads);
  for (auto _ : state) {
    arena.execute([&] { write(frame); });
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(size) * size);
  state.SetBytesProcessed(state.iterations() * std::int64_t(frame.bytes()));
}

// The 16384^2 canonical frame against its floor, measured together: each iteration renders
// the frame, then writes its bytes as zeros with memset, streamed stores and ordinary stores
// (the floors above), all on the same threads, so the memory's swings (a VM's write speed
// can change severalfold within minutes) move both sides of each ratio alike. Reported: the
// frame's time (the iteration time), each floor's, the fastest one's, and the mean
// per-iteration ratio of the frame to that fastest floor.
// The frame's anatomy, timed in the same iterations: `kernel_ms`, the kernel alone over the
// jobs it renders (KernelJobs), the fills left out; `fills_ms`, the frame with a kernel that
// writes nothing, the band fills alone; `streamed_share`, the share of the fills' whole
// rows the benchmarks' FillPolicy (BenchFills) streamed over the benchmark; `fill_share`,
// the pixels the band fills write; `kernel_over_floor`, the mean ratio of the kernel alone
// to the floor.
// A core's streamed fills and its kernel do not overlap, so the ratio is about
// fills_ms / floor + kernel_over_floor: the kernel's part is what a faster kernel can win.
void BM_FrameOverFloor(benchmark::State& state, ShadeMode mode, int threads) {
  constexpr int kSize = 16384;
  const Kernel kernel = SelectKernel("auto");
  const FramePlan plan = Plan(SceneFor(false), kSize, kSize, mode, threads);
  Framebuffer& frame = TouchedFrame(kSize, kSize);
  const std::vector<TileRun> traced = KernelJobs(plan);  // as RenderRows's calls
  std::uint64_t traced_pixels = 0;
  for (const TileRun& run : traced) {
    const Tile a = plan.tiles[run.first], b = plan.tiles[run.end - 1];
    traced_pixels += std::uint64_t(b.x1 - a.x0) * std::uint64_t(a.y1 - a.y0);
  }
  tbb::task_arena arena(threads);
  // Each timed step starts after an untimed streamed write of the whole frame, so that none
  // pays for the state the one before left: PlainZeros's ordinary stores leave the caches
  // full of the frame's dirty lines, which slow the streamed writes after them, and the
  // frame timed after them took more than fills_ms + kernel_ms. It is also a frame's state
  // in the CLI, after the plan.
  const auto timed = [&](const auto& work) {
    arena.execute([&] { StreamZeros(frame); });
    benchmark::ClobberMemory();
    return Seconds([&] { arena.execute(work); });
  };
  const auto kernel_alone = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, traced.size(), 1), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        kernel.trace(plan.frame,
                      MakeRunJob(plan, traced[i].first, traced[i].end, frame.View(), 0, kSize));
    });
  };
  double memset_sum = 0, stream_sum = 0, plain_sum = 0, floor_sum = 0, ratio_sum = 0;
  double kernel_sum = 0, kernel_ratio_sum = 0, fills_sum = 0;
  Kernel no_kernel = kernel;
  no_kernel.trace = [](const FrameConstants&, const TileJob&) { return TileCounts{}; };
  FillPolicy& policy = *BenchFills();
  const std::uint64_t streamed_before = policy.streamed_bytes();
  const std::uint64_t plain_before = policy.plain_bytes();
  for (auto _ : state) {
    const double render = timed([&] { RenderPlan(plan, kernel, frame.View()); });
    const double fills = timed([&] { RenderPlan(plan, no_kernel, frame.View()); });
    const double memset = timed([&] { MemsetZeros(frame); });
    const double stream = timed([&] { StreamZeros(frame); });
    const double plain = timed([&] { PlainZeros(frame); });
    const double alone = timed(kernel_alone);
    state.SetIterationTime(render);
    const double floor = std::min({memset, stream, plain});
    memset_sum += memset, stream_sum += stream, plain_sum += plain, floor_sum += floor;
    ratio_sum += render / floor;
    kernel_sum += alone, kernel_ratio_sum += alone / floor, fills_sum += fills;
  }
  const double n = double(state.iterations());
  state.counters["memset_ms"] = 1e3 * memset_sum / n;
  state.counters["stream_ms"] = 1e3 * stream_sum / n;
  state.counters["plain_ms"] = 1e3 * plain_sum / n;
  state.counters["floor_ms"] = 1e3 * floor_sum / n;
  state.counters["ratio"] = ratio_sum / n;
  state.counters["kernel_ms"] = 1e3 * kernel_sum / n;
  state.counters["fills_ms"] = 1e3 * fills_sum / n;
  const double streamed = double(policy.streamed_bytes() - streamed_before);
  const double plain = double(policy.plain_bytes() - plain_before);
  state.counters["streamed_share"] = streamed + plain > 0 ? streamed / (streamed + plain) : 1.0;
  state.counters["kernel_over_floor"] = kernel_ratio_sum / n;
  state.counters["fill_share"] = 1.0 - double(traced_pixels) / (double(kSize) * kSize);
  state.SetLabel(kernel.name);
}

// Whether a core hides its stores to memory behind arithmetic, as interleaving the
// renderer's fills with its kernel would need (BM_FrameOverFloor's frame is the two one
// after the other). One thread, the 16384^2 frame's bytes (touched before): `stores_ms`
// zeroes them by `kind` in chunks of kChunkBytes; `compute_ms` runs FmaPeak's register-only
// FMA chains as many times, sized once so that the two take about as long; `mixed_ms`
// (the iteration time) interleaves them, a chunk of each in turn. `hidden` = (compute +
// stores - mixed) / min(compute, stores), mean per iteration: 1 when one hides the other
// whole, 0 when their times add, below 0 when the mix is slower than both in a row.
// kCached writes every chunk into one 4 KiB buffer instead, which stays in L1: whether a
// store that never leaves the core (a spilled register) takes issue slots from the FMAs.
void BM_StoreOverlap(benchmark::State& state, StoreKind kind) {
  constexpr std::size_t kChunkBytes = 4096;
  Framebuffer& frame = TouchedFrame(16384, 16384);
  auto* bytes = static_cast<std::uint8_t*>(frame.View().data);
  const std::size_t chunks = frame.bytes() / kChunkBytes;
  const std::uint8_t* end = bytes + chunks * kChunkBytes;
  alignas(64) static std::uint8_t cached[kChunkBytes];
  const auto chunk = [&](std::size_t c) {
    return kind == StoreKind::kCached ? cached : bytes + c * kChunkBytes;
  };
  const auto stores = [&] {
    for (std::size_t c = 0; c < chunks; ++c) StoreZeros(chunk(c), kChunkBytes, kind, end);
    StoreFence();
  };
  constexpr std::size_t kProbe = std::size_t(1) << 20;
  const double fma_s = Seconds([] { FmaPeak(kProbe); }) / double(kProbe);
  const std::size_t rounds =
      std::max<std::size_t>(1, std::size_t(Seconds(stores) / fma_s / double(chunks)));
  const auto compute = [&] {
    for (std::size_t c = 0; c < chunks; ++c) FmaPeak(rounds);
  };
  const auto mixed = [&] {
    for (std::size_t c = 0; c < chunks; ++c) {
      FmaPeak(rounds);
      StoreZeros(chunk(c), kChunkBytes, kind, end);
    }
    StoreFence();
  };
  double compute_sum = 0, stores_sum = 0, mixed_sum = 0, hidden_sum = 0;
  for (auto _ : state) {
    const double c = Seconds(compute), s = Seconds(stores), m = Seconds(mixed);
    state.SetIterationTime(m);
    compute_sum += c, stores_sum += s, mixed_sum += m;
    hidden_sum += (c + s - m) / std::min(c, s);
  }
  const double n = double(state.iterations());
  state.counters["compute_ms"] = 1e3 * compute_sum / n;
  state.counters["stores_ms"] = 1e3 * stores_sum / n;
  state.counters["mixed_ms"] = 1e3 * mixed_sum / n;
  state.counters["hidden"] = hidden_sum / n;
  state.SetLabel(std::string(FmaTargetName()) + ", " + std::to_string(rounds) + " FMA rounds a chunk");
}

// The plan alone (per-ellipsoid records, screen bounds, tile lists) for the random
// scenes at 4096^2, as the CLI builds it for a SIMD kernel. Each iteration allocates its
// arrays afresh, so first-touch page faults are part of the time, as in a run of the CLI.
void BM_Plan(benchmark::State& state, std::size_t count, ShadeMode mode, int threads) {
  static std::map<std::size_t, std::unique_ptr<Scene>> scenes;
  auto& scene = scenes[count];
  if (!scene) scene = std::make_unique<Scene>(RandomUnitBox(count));
  tbb::task_arena arena(threads);
  PlanTimings sum;  // the plan's phases (--stats), mean over iterations
  for (auto _ : state) {
    FramePlan plan;
    arena.execute([&] { plan = Plan(*scene, 4096, 4096, mode, threads); });
    benchmark::DoNotOptimize(plan.candidates.data());
    sum.constants_ms += plan.timings.constants_ms, sum.bounds_ms += plan.timings.bounds_ms;
    sum.occlusion_ms += plan.timings.occlusion_ms;
    sum.lists_ms += plan.timings.lists_ms, sum.sort_ms += plan.timings.sort_ms;
  }
  const double n = double(state.iterations());
  state.counters["constants_ms"] = sum.constants_ms / n;
  state.counters["bounds_ms"] = sum.bounds_ms / n;
  state.counters["occlusion_ms"] = sum.occlusion_ms / n;
  state.counters["lists_ms"] = sum.lists_ms / n;
  state.counters["sort_ms"] = sum.sort_ms / n;
  state.SetItemsProcessed(state.iterations() * std::int64_t(count));
}

// Profiling overhead: the same frame with and without a TileProfiler recording every tile
// (one a frame, as `render --profile` makes it).
void BM_Profile(benchmark::State& state, bool random1000, int w, int h, bool on) {
  const Kernel kernel = SelectKernel("auto");
  const FramePlan plan = Plan(SceneFor(random1000), w, h, ShadeMode::kLit, 2);
  Framebuffer& buffer = TouchedFrame(w, h);
  tbb::task_arena arena(2);
  RenderResult last;
  for (auto _ : state) {
    arena.execute([&] { last = RenderPlan(plan, kernel, buffer.View(), on); });
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(w) * h);
  state.SetLabel(kernel.name);
  if (last.profile) state.counters["imbalance"] = Summarize(*last.profile).imbalance;
}

}  // namespace
}  // namespace ell::bench

int main(int argc, char** argv) {
  using namespace ell::bench;
  benchmark::Initialize(&argc, argv);
  const FrameCase cases[] = {{"canonical", 512, false},
                             {"canonical", 4096, false},
                             {"canonical", 16384, false},
                             {"canonical-unlit", 16384, false, ell::ShadeMode::kUnlit},
                             {"random1000", 1024, true}};
  for (const FrameCase& c : cases)
    for (const std::string& path : Paths())
      for (int threads : {1, 2}) {
        const std::string name = "BM_Frame/" + path + "/" + c.name + "/" +
                                 std::to_string(c.size) + "/threads:" + std::to_string(threads);
        auto* b = benchmark::RegisterBenchmark(name.c_str(), BM_Frame, path, c, threads);
        b->UseRealTime()->Unit(benchmark::kMillisecond);
        if (c.size >= 16384) b->Iterations(1);  // seconds per frame on the scalar paths
      }
  const std::pair<const char*, std::pair<ell::Formula, ell::RsqrtMode>> formulas[] = {
      {"pixel", {ell::Formula::kPixel, ell::RsqrtMode::kAuto}},
      {"pixel-newton", {ell::Formula::kPixel, ell::RsqrtMode::kNewton}},
      {"pixel-approx-rsqrt", {ell::Formula::kPixel, ell::RsqrtMode::kApprox}},
      {"lagrange", {ell::Formula::kLagrange, ell::RsqrtMode::kAuto}},
      {"textbook", {ell::Formula::kTextbook, ell::RsqrtMode::kAuto}}};
  for (const FrameCase& c : {cases[1], cases[2], cases[3], cases[4]})
    for (const auto& [label, formula] : formulas) {
      const std::string name = std::string("BM_Formula/") + label + "/" + c.name + "/" +
                               std::to_string(c.size) + "/threads:2";
      auto* b = benchmark::RegisterBenchmark(name.c_str(), BM_Formula, formula.first,
                                             formula.second, c);
      b->UseRealTime()->Unit(benchmark::kMillisecond);
    }
  for (int threads : {1, 2}) {
    const std::pair<const char*, FloorWriter> floors[] = {{"BM_WriteFloor", MemsetZeros},
                                                          {"BM_WriteFloorPattern", MemsetPattern},
                                                          {"BM_WriteFloorStream", StreamZeros},
                                                          {"BM_WriteFloorPlain", PlainZeros},
                                                          {"BM_WriteFloorMixed", MixedZeros}};
    for (const auto& [floor, write] : floors)
      benchmark::RegisterBenchmark(
          (std::string(floor) + "/16384/threads:" + std::to_string(threads)).c_str(),
          BM_WriteFloor, 16384, threads, write)
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
  }
  for (ell::ShadeMode mode : {ell::ShadeMode::kLit, ell::ShadeMode::kUnlit})
    for (int threads : {1, 2}) {
      const std::string name = std::string("BM_FrameOverFloor/canonical") +
                               (mode == ell::ShadeMode::kLit ? "" : "-unlit") +
                               "/16384/threads:" + std::to_string(threads);
      benchmark::RegisterBenchmark(name.c_str(), BM_FrameOverFloor, mode, threads)
          ->UseManualTime()
          ->Iterations(8)
          ->Unit(benchmark::kMillisecond);
    }
  for (StoreKind kind :
       {StoreKind::kStream, StoreKind::kPlain, StoreKind::kPlainPrefetch, StoreKind::kCached})
    benchmark::RegisterBenchmark(
        (std::string("BM_StoreOverlap/") + StoreKindName(kind) + "/16384/threads:1").c_str(),
        BM_StoreOverlap, kind)
        ->UseManualTime()
        ->Iterations(5)
        ->Unit(benchmark::kMillisecond);
  for (std::size_t count : {100000, 1000000})
    for (ell::ShadeMode mode : {ell::ShadeMode::kLit, ell::ShadeMode::kUnlit})
      for (int threads : {1, 2}) {
        const std::string name = "BM_Plan/random" + std::to_string(count) + "/" +
                                 (mode == ell::ShadeMode::kLit ? "lit" : "unlit") +
                                 "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(name.c_str(), BM_Plan, count, mode, threads)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
      }
  for (bool on : {false, true}) {
    const char* suffix = on ? "on" : "off";
    benchmark::RegisterBenchmark((std::string("BM_Profile/canonical/4096x4096/") + suffix).c_str(),
                                 BM_Profile, false, 4096, 4096, on)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("BM_Profile/random1000/3840x2160/") + suffix).c_str(),
                                 BM_Profile, true, 3840, 2160, on)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
