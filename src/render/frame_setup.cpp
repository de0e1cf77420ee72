#include "src/render/frame_setup.h"

namespace ell {

KernelFamily FamilyOf(const KernelChoice& kernel) {
  if (kernel.name == "scalar-double") return KernelFamily::kScalarDouble;
  if (kernel.name == "scalar-float") return KernelFamily::kScalarFloat;
  return KernelFamily::kSimd;
}

FrameSetup SetUpFrame(const Scene& scene, PlanOptions options, const std::string& simd) {
  FrameSetup s;
  s.kernel = SelectKernel(simd);
  options.family = FamilyOf(s.kernel);
  // The scalar paths read the double records; the SIMD kernels only the float ones.
  options.double_records = options.family != KernelFamily::kSimd;
  s.path_name = options.family == KernelFamily::kSimd
                    ? s.kernel.name + ", formula " + FormulaName(options.formula)
                    : s.kernel.name;
  s.plan = BuildFramePlan(scene, options);
  return s;
}

}  // namespace ell
