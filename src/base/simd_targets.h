// One Highway target's version of a function, chosen per call by its target bit: the
// project never narrows the process's dispatch (hwy::DisableTargets), so a render, a plan or
// a test that wants a given target names it, and renders with different targets can run
// side by side in one process. Included after hwy/highway.h in a dispatching source's
// HWY_ONCE part, where every compiled target's namespace is defined.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hwy/highway.h"

namespace ell {

// A target's bit (HWY_AVX2, ...) and its version of a function; fn is null where the target
// was not compiled.
template <class Fn>
struct TargetFn {
  std::int64_t target;
  Fn fn;
};

// The braced list of every compiled target's version of FUNC (a function of the enclosing
// namespace's HWY_NAMESPACE), best first, for an array of TargetFn:
//   static const TargetFn<decltype(&HWY_STATIC_DISPATCH(F))> kTable[] = ELL_TARGET_TABLE(F);
#if HWY_ARCH_X86
#define ELL_TARGET_TABLE(FUNC)                                                             \
  {                                                                                        \
    {HWY_AVX3_DL, HWY_CHOOSE_AVX3_DL(FUNC)}, {HWY_AVX3, HWY_CHOOSE_AVX3(FUNC)},            \
        {HWY_AVX2, HWY_CHOOSE_AVX2(FUNC)}, {HWY_SSE4, HWY_CHOOSE_SSE4(FUNC)},              \
        {HWY_SSSE3, HWY_CHOOSE_SSSE3(FUNC)}, {HWY_STATIC_TARGET, &HWY_STATIC_DISPATCH(FUNC)} \
  }
#else
#define ELL_TARGET_TABLE(FUNC) \
  { {HWY_STATIC_TARGET, &HWY_STATIC_DISPATCH(FUNC)} }
#endif

// The compiled targets this CPU supports, as HWY_TARGETS bits; 0 is never one. Each call
// asks the CPU (CPUID, which traps to the hypervisor in a VM): callers resolve a target
// once (a kernel, a plan) and pass its bit on.
inline std::int64_t SupportedCompiledTargets() { return hwy::SupportedTargets() & HWY_TARGETS; }

// The best of them: what `target` 0 means everywhere.
inline std::int64_t BestTarget() {
  const std::int64_t t = SupportedCompiledTargets();
  return t & -t;  // Highway numbers better targets with lower bits
}

// `table`'s version for `target` (0: BestTarget(), which asks the CPU), or null where that
// target was not compiled.
template <class Fn, std::size_t N>
Fn ForTarget(const TargetFn<Fn> (&table)[N], std::int64_t target) {
  if (target == 0) target = BestTarget();
  for (const TargetFn<Fn>& e : table)
    if (e.target == target) return e.fn;
  return nullptr;
}

}  // namespace ell
