// Error against the long-double oracle (src/verify/oracle.h), per pixel and summed over a frame:
// what tools/error_vs_time reports and what the stiff-scene tests assert. Free of gtest so
// the tool can use it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <vector>


#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/render/render_frame.h"
#include "src/verify/oracle.h"
#include "src/verify/verify.h"
#include "src/verify/tolerances.h"

namespace ell::accuracy {

// A frame in memory with, per pixel, the winning index (-1: miss) and its t.
struct FrameResult {
  std::vector<std::uint8_t> pixels;  // RGB8 or RGBA8
  std::vector<std::int32_t> ids;
  std::vector<float> ts;
};

inline FrameResult RenderWithIds(const FramePlan& plan, const Kernel& kernel, bool alpha) {
  const int w = plan.frame.width, h = plan.frame.height;
  FrameResult r;
  Framebuffer frame(OutputSpec{w, h, alpha ? 4 : 3, PixelType::kU8});
  r.ids.assign(std::size_t(w) * h, -2);
  r.ts.assign(std::size_t(w) * h, 0.0f);
  AuxBuffer aux;
  aux.id = r.ids.data();
  aux.t = r.ts.data();
  aux.row_stride = w;
  for (std::size_t k = 0; k < plan.tiles.size(); ++k) {
    TileJob job = MakeTileJob(plan, k, frame.View(), 0, h);
    job.aux = aux;
    job.reference = true;
    kernel.trace(plan.frame, job);
    if (plan.HasDoublePath(k)) TraceDoublePath(plan, k, frame.View(), 0, h, aux);
  }
  const auto* p = static_cast<const std::uint8_t*>(frame.data());
  r.pixels.assign(p, p + frame.bytes());
  return r;
}

// The oracle's sample of every pixel (src/verify/verify.h, what `verify` compares with).
using OracleFrame = OracleImage;
using ell::TraceOracle;

// The oracle frame of a scene file at the scene's own image size, computed once per
// process (tests run it for every SIMD target).
inline const OracleFrame& CachedOracle(const std::string& path, const Scene& scene) {
  static std::mutex mutex;
  static std::map<std::string, OracleFrame> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(path);
  if (it == cache.end())
    it = cache.emplace(path, TraceOracle(scene, scene.width.value_or(kDefaultImageSize),
                                         scene.height.value_or(kDefaultImageSize))).first;
  return it->second;
}

// A lit frame against the oracle. A hit flip is a pixel whose winner (or hit/miss) differs;
// it is near-tangent when the oracle's ray grazes some ellipsoid within kTangency, near a
// tie or the window when two depths are within kTie or a root within kWindow of t = 1 (the
// stated precision, src/verify/tolerances.h), and "other" otherwise: a real error. Colour and t
// errors are over the pixels with the oracle's winner.
struct ErrorStats {
  std::int64_t pixels = 0, hits = 0;
  std::int64_t flips_near_tangent = 0, flips_near_tie_or_window = 0, flips_other = 0;
  int max_lsb = 0;
  double sum_lsb = 0;
  std::int64_t same_winner = 0;
  double max_rel_t = 0;
  int worst_x = -1, worst_y = -1;  // a pixel with max_lsb (or the first "other" flip)
  int worst_t_x = -1, worst_t_y = -1;  // a pixel with max_rel_t
  double mean_lsb() const { return same_winner ? sum_lsb / double(same_winner) : 0.0; }
  std::int64_t flips() const {
    return flips_near_tangent + flips_near_tie_or_window + flips_other;
  }
};

inline ErrorStats CompareWithOracle(const FrameResult& r, const OracleFrame& o, int channels) {
  ErrorStats s;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      const std::size_t i = std::size_t(y) * o.width + x;
      const oracle::Sample& ref = o.samples[i];
      ++s.pixels;
      s.hits += ref.id >= 0;
      if (r.ids[i] != ref.id) {
        if (ref.tangency < tolerance::kTangency)
          ++s.flips_near_tangent;
        else if ((ref.id >= 0 && ref.tie < tolerance::kTie) || ref.window < tolerance::kWindow)
          ++s.flips_near_tie_or_window;
        else if (s.flips_other++ == 0 && s.max_lsb == 0)
          s.worst_x = x, s.worst_y = y;
        continue;
      }
      ++s.same_winner;
      const oracle::Real want[3] = {ref.colour.x, ref.colour.y, ref.colour.z};
      int lsb = 0;
      for (int k = 0; k < 3; ++k)
        lsb = std::max(lsb, std::abs(int(r.pixels[i * channels + k]) - int(oracle::Level(want[k]))));
      if (lsb > s.max_lsb) s.max_lsb = lsb, s.worst_x = x, s.worst_y = y;
      s.sum_lsb += lsb;
      const double rel_t = ref.id >= 0 ? double(std::fabs((r.ts[i] - ref.t) / ref.t)) : 0.0;
      if (rel_t > s.max_rel_t) s.max_rel_t = rel_t, s.worst_t_x = x, s.worst_t_y = y;
    }
  return s;
}

}  // namespace ell::accuracy
