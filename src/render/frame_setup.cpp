#include "src/render/frame_setup.h"

namespace ell {

std::string PathName(const Kernel& kernel, Formula formula) {
  return kernel.family == KernelFamily::kSimd ? kernel.name + ", formula " + FormulaName(formula)
                                              : kernel.name;
}

FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const std::string& simd) {
  return SetUpFrame(scene, options, SelectKernel(simd));
}

FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const Kernel& kernel) {
  FrameSetup s;
  s.kernel = kernel;
  options.family = s.kernel.family;
  // The scalar paths read the double records; the SIMD kernels only the float ones.
  options.double_records = options.family != KernelFamily::kSimd;
  s.path_name = PathName(s.kernel, options.formula);
  s.plan = BuildFramePlan(scene, options);
  return s;
}

}  // namespace ell
