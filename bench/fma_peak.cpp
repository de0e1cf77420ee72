// Dispatching source for the FMA-rate probe (compiled once per target).
#include "bench/fma_peak.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "bench/fma_peak.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
// Must come after foreach_target.h.
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace ell::bench::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// 12 chains: FMA latency 4 cycles x 2 pipes needs at least 8 in flight.
constexpr int kChains = 12;

double FmaPeakImpl(std::size_t iterations) {
  const hn::ScalableTag<float> d;
  using V = hn::Vec<decltype(d)>;
  const V m = hn::Set(d, 0.999999f), a = hn::Set(d, 1e-7f);
  // Distinct starting values: identical chains would be merged into one by the compiler.
  V c0 = hn::Set(d, 1.00f), c1 = hn::Set(d, 1.01f), c2 = hn::Set(d, 1.02f),
    c3 = hn::Set(d, 1.03f), c4 = hn::Set(d, 1.04f), c5 = hn::Set(d, 1.05f),
    c6 = hn::Set(d, 1.06f), c7 = hn::Set(d, 1.07f), c8 = hn::Set(d, 1.08f),
    c9 = hn::Set(d, 1.09f), c10 = hn::Set(d, 1.10f), c11 = hn::Set(d, 1.11f);
  for (std::size_t i = 0; i < iterations; ++i) {
    c0 = hn::MulAdd(c0, m, a), c1 = hn::MulAdd(c1, m, a), c2 = hn::MulAdd(c2, m, a);
    c3 = hn::MulAdd(c3, m, a), c4 = hn::MulAdd(c4, m, a), c5 = hn::MulAdd(c5, m, a);
    c6 = hn::MulAdd(c6, m, a), c7 = hn::MulAdd(c7, m, a), c8 = hn::MulAdd(c8, m, a);
    c9 = hn::MulAdd(c9, m, a), c10 = hn::MulAdd(c10, m, a), c11 = hn::MulAdd(c11, m, a);
  }
  const V sum = hn::Add(hn::Add(hn::Add(c0, c1), hn::Add(c2, c3)),
                        hn::Add(hn::Add(hn::Add(c4, c5), hn::Add(c6, c7)),
                                hn::Add(hn::Add(c8, c9), hn::Add(c10, c11))));
  HWY_ALIGN float out[hn::MaxLanes(d)];
  hn::Store(sum, d, out);
  // Keep the result observable so the loop is not removed.
  volatile float sink = out[0];
  (void)sink;
  return 2.0 * double(hn::Lanes(d)) * kChains * double(iterations);
}

int LanesImpl() { return int(hn::Lanes(hn::ScalableTag<float>())); }
const char* NameImpl() { return hwy::TargetName(HWY_TARGET); }

}  // namespace ell::bench::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "src/base/simd_targets.h"

namespace ell::bench {
const TargetFn<double (*)(std::size_t)> kFmaPeak[] = ELL_TARGET_TABLE(FmaPeakImpl);
const TargetFn<int (*)()> kLanes[] = ELL_TARGET_TABLE(LanesImpl);
const TargetFn<const char* (*)()> kName[] = ELL_TARGET_TABLE(NameImpl);
double FmaPeak(std::size_t iterations, std::int64_t target) {
  return ForTarget(kFmaPeak, target)(iterations);
}
int FmaLanes(std::int64_t target) { return ForTarget(kLanes, target)(); }
const char* FmaTargetName(std::int64_t target) { return ForTarget(kName, target)(); }
}  // namespace ell::bench
#endif
