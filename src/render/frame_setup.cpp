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
  const auto plan_for = [&](const KernelChoice& kernel) {
    options.family = FamilyOf(kernel);
    // The scalar paths read the double records; the SIMD kernels only the float ones.
    options.double_records = options.family != KernelFamily::kSimd;
    s.path_name = options.family == KernelFamily::kSimd
                      ? kernel.name + ", formula " + FormulaName(options.formula)
                      : kernel.name;
    return BuildFramePlan(scene, options);
  };
  s.plan = plan_for(s.kernel);
  // Magnitudes beyond float's reach (radii near 1e-30, or a tiny ellipsoid very far away):
  // the float kernels would overflow, so `auto` takes the double path, and a float path
  // asked for by name is warned about.
  if (const std::int64_t bad = s.plan.frame.first_float_overflow;
      bad >= 0 && s.kernel.name != "scalar-double") {
    const bool automatic = simd == "auto";
    if (automatic) {
      s.kernel = SelectKernel("scalar");
      s.plan = plan_for(s.kernel);
    }
    s.warning = scene.source + ": warning: ellipsoids[" + std::to_string(bad) +
                "]'s size or distance is beyond the float kernels' range; " +
                (automatic ? "rendering with the double-precision path (--simd scalar)"
                           : "the image may be wrong (use --simd auto or scalar)");
  }
  return s;
}

}  // namespace ell
