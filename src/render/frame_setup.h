// The kernel and plan a render uses, chosen the one way for the program, `verify` and the
// tests: what `render` ships is what they check.
#pragma once

#include <string>

#include "kernels/trace_tile.h"
#include "src/plan/frame_plan.h"
#include "src/scene/scene.h"

namespace ell {

// The path as --stats and `verify` name it: the kernel, and for SIMD kernels the formula.
std::string PathName(const Kernel& kernel, Formula formula);

struct FrameSetup {
  Kernel kernel;
  FramePlan plan;
  // The path as --stats and `verify` name it: the kernel, and for SIMD kernels the formula.
  std::string path_name;
};

// Selects `simd` (SelectKernel: throws std::invalid_argument for an unknown or unsupported
// path) and plans the frame for it: `options` less what the path decides (the double
// records, the kernel family). Ellipsoids the path's float arithmetic cannot render within
// the stated precision, and those beyond its range, are routed to the double path
// (FramePlan::double_path).
FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const std::string& simd);
// The same for a kernel chosen already.
FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const Kernel& kernel);

}  // namespace ell
