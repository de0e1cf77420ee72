// Shared set-up for the benchmark programs: scenes built outside the timed loops, the list
// of kernel paths (scalar baselines plus every SIMD target this CPU supports).
#pragma once

#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/render/fill_policy.h"
#include "src/render/render.h"
#include "src/scene/random_scene.h"
#include "src/scene/scene_json.h"

namespace ell::bench {

// Paths to measure: the scalar float path (the SIMD baseline), the double reference, and
// each supported Highway target, best first.
inline std::vector<std::string> Paths() {
  std::vector<std::string> paths{"scalar-float", "scalar"};
  for (const std::string& t : SupportedTargetNames()) paths.push_back(t);
  return paths;
}

inline Scene Canonical() { return LoadScene(std::string(ELL_SOURCE_DIR) + "/scenes/ellipsoids.json"); }

// The frame benchmarks' fill policy (FillPolicy): one for the whole process, as a batch of
// renders keeps one, so its windows span every frame benchmark's runs.
inline FillPolicy* BenchFills() {
  static FillPolicy policy;
  return &policy;
}

// The benchmarks' random scene: N ellipsoids uniform in the unit box, mean radius ~0.6/sqrt(N).
inline Scene RandomUnitBox(std::size_t n, std::uint32_t seed = 1) {
  return WorkloadScene(SceneFamily::kUniform, seed, n);
}

// A plan as the CLI builds it for a SIMD kernel (`double_records`: for a scalar path).
inline FramePlan Plan(const Scene& s, int w, int h, ShadeMode mode = ShadeMode::kLit,
                      int threads = 1, Formula formula = Formula::kPixel,
                      RsqrtMode rsqrt = RsqrtMode::kAuto, bool double_records = false) {
  PlanOptions o;
  o.width = w, o.height = h, o.mode = mode, o.threads = threads;
  o.formula = formula, o.rsqrt = rsqrt, o.double_records = double_records;
  return BuildFramePlan(s, o);
}

// Renders `plan` into `out` as every render goes (Render: a request with the plan, the kernel
// and the buffer), with the benchmarks' fill policy; `profile`: recording every tile.
inline RenderResult RenderPlan(const FramePlan& plan, const Kernel& kernel,
                               const PixelBuffer& out, bool profile = false) {
  RenderRequest request;
  request.plan = &plan;
  request.kernel = kernel;
  request.buffer = out;
  request.profile = profile;
  request.fills = BenchFills();
  return Render(request);
}

// An RGB8 frame buffer of w x h, allocated and touched once, then shared by every benchmark
// of that size: timed loops never page-fault a fresh frame.
inline Framebuffer& TouchedFrame(int w, int h) {
  static std::map<std::pair<int, int>, std::unique_ptr<Framebuffer>> frames;
  auto& f = frames[{w, h}];
  if (!f) {
    f = std::make_unique<Framebuffer>(OutputSpec{w, h, 3, PixelType::kU8});
    std::memset(f->View().data, 0, f->bytes());
  }
  return *f;
}

}  // namespace ell::bench
