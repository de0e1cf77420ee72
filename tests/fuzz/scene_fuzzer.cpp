// libFuzzer target (-DELLIPSOIDS_FUZZ=ON, clang): arbitrary bytes into the scene loader;
// scenes that load are rendered at 16x16 with the scalar double reference and the SIMD
// kernel. Any crash, hang or sanitizer report is a finding; so is a winner that differs
// between the paths on a well-conditioned scene (coordinates and radii within a few decades
// of the unit box) at a pixel the long-double oracle does not put within src/verify/tolerances.h
// of a tangency, a depth tie or t = 1 (the classification the SIMD tests use).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/render/render_frame.h"
#include "src/scene/scene_json.h"
#include "src/verify/oracle.h"
#include "src/verify/tolerances.h"

namespace {

using namespace ell;

constexpr int kSize = 16;

std::vector<std::int32_t> Ids(const FramePlan& plan, const Kernel& kernel) {
  Framebuffer frame(OutputSpec{kSize, kSize, 4, PixelType::kU8});
  std::vector<std::int32_t> ids(kSize * kSize, -2);
  for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
    TileJob job = MakeTileJob(plan, k, frame.View(), 0, kSize);
    job.aux.id = ids.data();
    job.reference = true;
    job.aux.row_stride = kSize;
    kernel.trace(plan.frame, job);
    if (plan.HasDoublePath(k)) TraceDoublePath(plan, k, frame.View(), 0, kSize, job.aux);
  }
  return ids;
}

bool WellConditioned(const Scene& s) {
  auto ok = [](double v, double lo, double hi) { return std::abs(v) <= hi && std::abs(v) >= lo; };
  const Ellipsoids& e = s.ellipsoids;
  for (std::size_t i = 0; i < e.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      if (std::abs(e.Centre(i)[k]) > 10 || !ok(e.Axes(i)[k], 1e-3, 10)) return false;
  }
  return s.camera.eye == Camera{}.eye && s.camera.lookat == Camera{}.lookat &&
         s.camera.up == Camera{}.up && !s.camera.window_width && !s.camera.window_height;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Scene scene;
  try {
    scene = ParseScene(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const SceneError&) {
    return 0;  // a clear error is the expected outcome for most inputs
  }
  if (scene.ellipsoids.size() > 64) return 0;  // keep each run small
  for (ShadeMode mode : {ShadeMode::kLit, ShadeMode::kUnlit}) {
    PlanOptions po;
    po.width = po.height = kSize, po.mode = mode;
    FramePlan plan;
    try {
      plan = BuildFramePlan(scene, po);
    } catch (const std::length_error&) {
      return 0;
    }
    static const Kernel simd = SelectKernel("auto");
    static const Kernel reference = SelectKernel("scalar");
    const std::vector<std::int32_t> a = Ids(plan, simd), b = Ids(plan, reference);
    if (!WellConditioned(scene)) continue;
    for (int k = 0; k < kSize * kSize; ++k) {
      if (a[k] == b[k]) continue;
      const oracle::Sample o = oracle::Trace(scene, kSize, kSize, k % kSize, k / kSize);
      const bool excused = o.tangency < tolerance::kTangency ||
                           (o.id >= 0 && o.tie < tolerance::kTie) ||
                           o.window < tolerance::kWindow;
      if (!excused) {
        std::fprintf(stderr, "pixel %d,%d: SIMD winner %d, scalar %d, oracle %d\n", k % kSize,
                     k / kSize, a[k], b[k], o.id);
        std::abort();
      }
    }
  }
  return 0;
}
