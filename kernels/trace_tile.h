// The plain (SIMD-free) interface to the tile kernels. The renderer picks one kernel at
// start-up and calls it once per tile; nothing here changes during a frame.
#pragma once

#include <string>
#include <vector>

#include "src/base/pixel_buffer.h"
#include "src/plan/frame_constants.h"
#include "src/plan/precision.h"

namespace ell {

// What a tile kernel reports: ray-ellipsoid tests made (lanes x packet tests for SIMD) and
// pixels that hit something.
struct TileCounts {
  std::uint64_t tests = 0;
  std::uint64_t hits = 0;
  TileCounts& operator+=(const TileCounts& o) {
    tests += o.tests, hits += o.hits;
    return *this;
  }
};

// A lit covered tile's rows in a non-temporal RGB8 frame are staged in the caches up to this
// many pixels of a row at a time, then streamed into the frame (ShadeCoveredRows).
inline constexpr int kStagedRowPixels = 512;

// One tile: pixels [x0, x1) x [y0, y1), the ellipsoids that may cover it sorted by
// ascending bounds.t_min (kernels stop a packet once every lane's hit is nearer than the
// next candidate's t_min and skip candidates whose rectangle misses the packet; equal t
// goes to the lower scene index whatever the order), and where the pixels go.
//
// `path`: how the plan says the tile is rendered (TilePath; kCovered and kLone name
// candidates[0], the only one).
struct TileJob {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  const std::uint32_t* candidates = nullptr;
  std::size_t num_candidates = 0;
  TilePath path = TilePath::kGeneral;
  PixelBuffer out;
  AuxBuffer aux;
  // The reference mode: every packet takes the general path (the candidate scan, roots,
  // merge and FinishPacket), no shortcut, which is what writes each pixel's winner into
  // `aux` (the shortcuts do not know it); required with aux.id. The scalar paths have no
  // shortcuts.
  bool reference = false;
};

using TileKernel = TileCounts (*)(const FrameConstants&, const TileJob&);

// Background (zero bytes) for columns [x0, x1) of rows [y0, y1) of `out`, with
// non-temporal stores when out.non_temporal: what a tile kernel writes where nothing can
// hit, for the renderer's tiles that have no candidates. `stream_runs` false: rows of at
// least kStreamRunBytes go through ordinary vector stores instead (the same bytes), where
// the renderer measures them faster (FillPolicy).
using ClearRectFn = void (*)(const PixelBuffer& out, int x0, int x1, int y0, int y1,
                             bool stream_runs);
// Columns [x0, x1) of rows [y0, y1) of `out` all the unlit colour of the plan's ellipsoid
// `id` (alpha 1), the same way: the renderer's unlit covered tiles (TilePath::kCovered).
using FillUnlitRectFn = void (*)(const FrameConstants& f, const PixelBuffer& out, int x0,
                                 int x1, int y0, int y1, std::uint32_t id, bool stream_runs);

// A render path: the tile kernel and the fills of one target, a value that changes nothing
// else in the process, so renders on different paths can run side by side.
struct Kernel {
  TileKernel trace = nullptr;
  ClearRectFn clear = nullptr;  // the SIMD target's; the scalar paths take the best one's
  FillUnlitRectFn fill_unlit = nullptr;
  KernelFamily family = KernelFamily::kSimd;
  std::int64_t target = 0;  // the Highway target of trace (SIMD) or of the fills (scalar)
  // The largest relative error of the SIMD target's approximate 1/sqrt (0: not known, and
  // for the scalar paths), for UseApproxRsqrt: which shading variant `trace` runs.
  double approx_rsqrt_error = 0.0;
  std::string name;  // "scalar-double", "scalar-float", or the SIMD target's, lower case
};

// `simd`: "auto" (the best SIMD target this CPU supports), "scalar" (the double-precision
// reference path), "scalar-float", or a compiled Highway target ("avx3" alias "avx512",
// "avx2", "sse4", "ssse3", "emu128"). Throws std::invalid_argument for an unknown name or a
// target this CPU lacks.
Kernel SelectKernel(const std::string& simd);

// The SIMD kernel of the compiled Highway target `target` (its bit, HWY_AVX2, ...; 0: the
// best this CPU supports). Throws std::invalid_argument if it was not compiled.
Kernel SimdKernel(std::int64_t target = 0);

// The names SelectKernel accepts, for --help and `info`.
std::vector<std::string> KernelNames();

// Highway targets compiled into this binary, and those of them this CPU supports, best
// first, lower case.
std::vector<std::string> CompiledTargetNames();
std::vector<std::string> SupportedTargetNames();

}  // namespace ell
