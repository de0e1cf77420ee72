// Renders a scene with the SIMD kernel of the best supported target (in a per-target test,
// that test's: SimdKernel()) and with the scalar
// double reference, and classifies every pixel where they differ with the oracle.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tests/accuracy.h"
#include "src/verify/oracle.h"
#include "tests/test_util.h"
#include "src/verify/tolerances.h"

namespace ell::test {

struct PixelClasses {
  int pixels = 0;
  int agree = 0;         // same winner, colour within kMaxLsb
  int near_tangent = 0;  // excused: grazing ray
  int near_tie = 0;      // excused: two depths within kTie
  int near_window = 0;   // excused: a root at t = 1
  int wrong_hit = 0;     // winner differs with no excuse: a failure
  int wrong_colour = 0;  // same winner, colour off by more than kMaxLsb: a failure
  int max_lsb = 0;       // over the pixels with the same winner and no excuse

  std::string Summary() const {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%d px: %d agree, excused %d tangent / %d tie / %d window, wrong %d hit / "
                  "%d colour, max %d LSB",
                  pixels, agree, near_tangent, near_tie, near_window, wrong_hit, wrong_colour,
                  max_lsb);
    return buf;
  }
};

using accuracy::FrameResult;
using accuracy::RenderWithIds;

inline PixelClasses CompareSimdWithScalar(const Scene& scene, const RenderSettings& rs) {
  PlanOptions po;
  po.width = rs.width, po.height = rs.height, po.mode = rs.mode, po.tile_size = rs.tile;
  po.rsqrt = rs.rsqrt;
  const FramePlan plan = BuildFramePlan(scene, po);
  const FrameResult simd = RenderWithIds(plan, SimdKernel(), rs.alpha);
  const FrameResult ref = RenderWithIds(plan, SelectKernel("scalar"), rs.alpha);
  const std::vector<std::int32_t>& ref_ids = ref.ids;
  const int ch = rs.alpha ? 4 : 3;
  PixelClasses c;
  for (int y = 0; y < rs.height; ++y)
    for (int x = 0; x < rs.width; ++x) {
      const std::size_t i = std::size_t(y) * rs.width + x;
      ++c.pixels;
      int lsb = 0;
      for (int k = 0; k < ch; ++k)
        lsb = std::max(lsb, std::abs(int(simd.pixels[i * ch + k]) - int(ref.pixels[i * ch + k])));
      if (simd.ids[i] == ref_ids[i] && lsb <= tolerance::kMaxLsb) {
        ++c.agree;
        c.max_lsb = std::max(c.max_lsb, lsb);
        continue;
      }
      const oracle::Sample o = oracle::Trace(scene, rs.width, rs.height, x, y);
      if (o.tangency < tolerance::kTangency) {
        ++c.near_tangent;
      } else if (o.id >= 0 && o.tie < tolerance::kTie) {
        ++c.near_tie;
      } else if (o.window < tolerance::kWindow) {
        ++c.near_window;
      } else if (simd.ids[i] != ref_ids[i]) {
        ++c.wrong_hit;
      } else {
        ++c.wrong_colour;
        c.max_lsb = std::max(c.max_lsb, lsb);
      }
    }
  return c;
}

}  // namespace ell::test
