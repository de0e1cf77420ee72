// `ellipsoids verify`: a scene rendered by a kernel path exactly as `render` renders it
// (SetUpFrame: the same plan, cover marks, fast paths and routing) and compared pixel by
// pixel with the long-double oracle (src/verify/oracle.h). Every pixel that differs by more
// than kMaxLsb is classified: within the stated precision (src/verify/tolerances.h: a grazing
// ray, a depth tie, a root at the window) or outside it (a wrong hit or miss, or a wrong
// colour by K levels, which includes a wrong winner).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/plan/frame_plan.h"
#include "src/scene/scene.h"
#include "src/verify/oracle.h"

namespace ell {

// The oracle's sample of every pixel of a width x height frame, rows in parallel.
struct OracleImage {
  int width = 0, height = 0;
  std::vector<oracle::Sample> samples;
  const oracle::Sample& At(int x, int y) const { return samples[std::size_t(y) * width + x]; }
};
OracleImage TraceOracle(const Scene& scene, int width, int height);

struct PathReport {
  std::string path;  // as --stats names it (FrameSetup::path_name)
  std::int64_t pixels = 0;
  std::int64_t agree = 0;  // within kMaxLsb of the oracle's level, hit or miss alike
  // Differing, excused by the stated precision.
  std::int64_t near_tangent = 0, near_tie = 0, near_window = 0;
  // Differing, outside it: hit where the oracle misses or the reverse, and a hit's colour
  // more than kMaxLsb off (a wrong winner shows as one).
  std::int64_t wrong_hit = 0, wrong_colour = 0;
  int max_lsb = 0;              // over the wrong colours
  int worst_x = -1, worst_y = -1;  // the first pixel outside the stated precision
  std::size_t double_path = 0;  // ellipsoids the plan routed to the double path
  double render_ms = 0;
  bool Holds() const { return wrong_hit == 0 && wrong_colour == 0; }
};

// Renders `scene` with `simd` (a SelectKernel name) and the plan options `options` (size,
// mode, tile, cull, formula, rsqrt, threads), as `render` would, and compares it with
// `oracle` (of the same size). Throws std::invalid_argument for an unknown path.
PathReport VerifyPath(const Scene& scene, const OracleImage& oracle, const PlanOptions& options,
                      const std::string& simd);

// The paths `verify` checks by default: every SIMD target this CPU supports and
// scalar-float; "all" adds scalar (the double path).
std::vector<std::string> DefaultVerifyPaths(bool all);

// The table `verify` prints: a header and one row per report.
std::string FormatReports(const std::vector<PathReport>& reports);

}  // namespace ell
