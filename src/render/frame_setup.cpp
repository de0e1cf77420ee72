#include "src/render/frame_setup.h"

namespace ell {

FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const std::string& simd) {
  return SetUpFrame(scene, options, SelectKernel(simd));
}

FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const Kernel& kernel) {
  FrameSetup s;
  s.kernel = kernel;
  options.family = s.kernel.family;
  // The scalar paths read the double records; the SIMD kernels only the float ones.
  options.double_records = options.family != KernelFamily::kSimd;
  s.path_name = options.family == KernelFamily::kSimd
                    ? s.kernel.name + ", formula " + FormulaName(options.formula)
                    : s.kernel.name;
  s.plan = BuildFramePlan(scene, options);
  return s;
}

}  // namespace ell
