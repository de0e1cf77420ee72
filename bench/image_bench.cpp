// Output encoding alone, kept apart from rendering: the canonical frame rendered once
// (outside timing), then written whole through ImageSink with the renderer's default
// settings, per format. Compare with `ellipsoids render ... --stats` end to end.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <memory>

#include "bench/bench_util.h"
#include "src/image/image_sink.h"

namespace ell::bench {
namespace {

const Framebuffer& Frame(int size) {
  static std::map<int, std::unique_ptr<Framebuffer>> frames;
  auto& f = frames[size];
  if (!f) {
    f = std::make_unique<Framebuffer>(OutputSpec{size, size, 3, PixelType::kU8});
    const FramePlan plan = Plan(Canonical(), size, size, ShadeMode::kLit, 2);
    RenderPlan(plan, SelectKernel("auto"), f->View());
  }
  return *f;
}

void BM_Encode(benchmark::State& state, const std::string& ext, int size) {
  const Framebuffer& frame = Frame(size);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("ell_image_bench." + ext)).string();
  for (auto _ : state) {
    ImageSink sink(path, frame.spec());
    sink.Write(frame);
  }
  state.SetBytesProcessed(state.iterations() * std::int64_t(frame.bytes()));
  state.counters["file_MB"] = double(std::filesystem::file_size(path)) / 1e6;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ell::bench

int main(int argc, char** argv) {
  using namespace ell::bench;
  benchmark::Initialize(&argc, argv);
  for (int size : {1024, 16384})
    for (const char* ext : {"png", "tif", "ppm", "exr"}) {
      if (size > 1024 && std::string(ext) == "exr") continue;  // float: 3 GiB a frame
      auto* b = benchmark::RegisterBenchmark(
          ("BM_Encode/" + std::string(ext) + "/" + std::to_string(size)).c_str(), BM_Encode,
          std::string(ext), size);
      b->Unit(benchmark::kMillisecond)->UseRealTime();
      if (size > 1024) b->Iterations(1);
    }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
