#include "src/verify/verify.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/render/frame_setup.h"
#include "src/render/render.h"
#include "src/render/render_frame.h"
#include "src/verify/tolerances.h"

namespace ell {

OracleImage TraceOracle(const Scene& scene, int width, int height) {
  OracleImage o{width, height, std::vector<oracle::Sample>(std::size_t(width) * height)};
  tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const auto& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < width; ++x)
        o.samples[std::size_t(y) * width + x] = oracle::Trace(scene, width, height, x, y);
  });
  return o;
}

PathReport VerifyPath(const Scene& scene, const OracleImage& oracle, const PlanOptions& options,
                      const std::string& simd) {
  PlanOptions po = options;
  po.width = oracle.width, po.height = oracle.height;
  // RGBA: the coverage channel tells a wrong hit or miss from a wrong colour.
  Framebuffer frame(OutputSpec{oracle.width, oracle.height, 4, PixelType::kU8});
  RenderRequest request;
  request.scene = &scene;
  request.plan_options = po;
  request.kernel = SelectKernel(simd);
  request.buffer = frame.View();
  const RenderResult result = Render(request);
  PathReport r;
  r.path = result.path_name;
  r.double_path = result.plan->double_path_count;
  r.render_ms = 1e3 * result.stats.render_s;
  const auto* px = static_cast<const std::uint8_t*>(frame.data());
  const bool lit = options.mode == ShadeMode::kLit;
  for (int y = 0; y < oracle.height; ++y)
    for (int x = 0; x < oracle.width; ++x) {
      const oracle::Sample& want = oracle.At(x, y);
      const std::uint8_t* got = px + (std::size_t(y) * oracle.width + x) * 4;
      ++r.pixels;
      const bool hit = want.id >= 0;
      oracle::V3 colour{0, 0, 0};
      if (hit)
        colour = lit ? want.colour
                     : oracle::FromGlm(scene.ellipsoids.material[std::size_t(want.id)].diffuse);
      const oracle::Real levels[3] = {colour.x, colour.y, colour.z};
      int lsb = 0;
      for (int k = 0; k < 3; ++k)
        lsb = std::max(lsb, std::abs(int(got[k]) - int(oracle::Level(levels[k]))));
      const bool coverage_ok = (got[3] == 255) == hit;
      if (coverage_ok && lsb <= tolerance::kMaxLsb) {
        ++r.agree;
        continue;
      }
      if (want.tangency < tolerance::kTangency) {
        ++r.near_tangent;
      } else if (hit && want.tie < tolerance::kTie) {
        ++r.near_tie;
      } else if (want.window < tolerance::kWindow) {
        ++r.near_window;
      } else {
        (coverage_ok ? r.wrong_colour : r.wrong_hit) += 1;
        if (coverage_ok) r.max_lsb = std::max(r.max_lsb, lsb);
        if (r.worst_x < 0) r.worst_x = x, r.worst_y = y;
      }
    }
  return r;
}

std::vector<std::string> DefaultVerifyPaths(bool all) {
  std::vector<std::string> paths = SupportedTargetNames();
  paths.push_back("scalar-float");
  if (all) paths.push_back("scalar");
  return paths;
}

std::string FormatReports(const std::vector<PathReport>& reports) {
  std::string s;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%-34s %9s %10s %9s %6s %7s %10s %13s %8s %s\n", "path",
                "render ms", "agree", "grazing", "tie", "window", "wrong hit", "wrong colour",
                "max LSB", "double-path ellipsoids");
  s += buf;
  for (const PathReport& r : reports) {
    std::snprintf(buf, sizeof buf,
                  "%-34s %9.2f %10lld %9lld %6lld %7lld %10lld %13lld %8d %zu%s\n",
                  r.path.c_str(), r.render_ms, static_cast<long long>(r.agree),
                  static_cast<long long>(r.near_tangent), static_cast<long long>(r.near_tie),
                  static_cast<long long>(r.near_window), static_cast<long long>(r.wrong_hit),
                  static_cast<long long>(r.wrong_colour), r.max_lsb, r.double_path,
                  r.Holds() ? "" : "  FAILS");
    s += buf;
  }
  return s;
}

}  // namespace ell
