// The library's interface (include/ellipsoids/ellipsoids.h), timed as a caller sees it: the
// frame into a buffer the caller keeps (what the Python module's call with out= does), and a
// batch of small frames to PNG files. tools/library_bench.py sets these beside the Python
// module's calls and the program's batch.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <vector>

#include "ellipsoids/ellipsoids.h"

namespace {

const std::string kCanonical = std::string(ELL_SOURCE_DIR) + "/scenes/ellipsoids.json";

// The canonical frame, SIDE x SIDE, into the caller's buffer.
void BM_ApiRender(benchmark::State& state, ellipsoids::Mode mode) {
  const int side = int(state.range(0));
  const ellipsoids::Scene scene = ellipsoids::Scene::Load(kCanonical);
  ellipsoids::Renderer renderer;
  ellipsoids::RenderOptions o;
  o.width = o.height = side;
  o.mode = mode;
  std::vector<std::uint8_t> pixels(std::size_t(side) * side * 3);
  const ellipsoids::ImageView view{pixels.data(), side, side, 3, ellipsoids::PixelType::kU8, 0};
  for (auto _ : state) benchmark::DoNotOptimize(renderer.Render(scene, o, view));
  state.counters["threads"] = renderer.threads();
}
BENCHMARK_CAPTURE(BM_ApiRender, lit, ellipsoids::Mode::kLit)
    ->Arg(512)->Arg(4096)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ApiRender, unlit, ellipsoids::Mode::kUnlit)
    ->Arg(512)->Arg(4096)->Unit(benchmark::kMillisecond)->UseRealTime();

// FRAMES canonical 512 x 512 frames to PNG files, one renderer for all.
void BM_ApiBatchPng(benchmark::State& state) {
  const int frames = int(state.range(0));
  const ellipsoids::Scene scene = ellipsoids::Scene::Load(kCanonical);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ell_api_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  ellipsoids::Renderer renderer;
  for (auto _ : state)
    for (int i = 0; i < frames; ++i)
      renderer.RenderToFile(scene, {}, (dir / ("f" + std::to_string(i) + ".png")).string());
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_ApiBatchPng)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
