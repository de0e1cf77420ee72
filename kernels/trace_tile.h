// The plain (SIMD-free) interface to the tile kernels. The renderer picks one kernel at
// start-up and calls it once per tile; nothing here changes during a frame.
#pragma once

#include <string>
#include <vector>

#include "src/base/pixel_buffer.h"
#include "src/plan/frame_constants.h"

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
// `cover` >= 0: the tile's only candidate, near-only, whose silhouette covers every pixel of
// the tile (FramePlan::tile_cover): an unlit kernel fills the tile with its colour, a lit
// one solves and shades every pixel without a scan, an early-exit test or a miss test.
struct TileJob {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  const std::uint32_t* candidates = nullptr;
  std::size_t num_candidates = 0;
  std::int32_t cover = -1;
  PixelBuffer out;
  AuxBuffer aux;
};


using TileKernel = TileCounts (*)(const FrameConstants&, const TileJob&);

struct KernelChoice {
  TileKernel kernel;
  std::string name;  // "scalar-double", "scalar-float", or a SIMD target name
};

// `simd`: "auto" (the best SIMD target this CPU supports), "scalar" (the double-precision
// reference path), "scalar-float", or a compiled Highway target ("avx3" alias "avx512",
// "avx2", "sse4", "ssse3", "hwy-scalar"), which is then forced for the whole process. Throws
// std::invalid_argument for an unknown name or a target this CPU lacks. Call at start-up.
KernelChoice SelectKernel(const std::string& simd);

// The names SelectKernel accepts, for --help and `info`.
std::vector<std::string> KernelNames();

// The SIMD tile kernel: dispatches once per call to the current Highway target.
TileCounts TraceTileSimd(const FrameConstants& f, const TileJob& job);

// Background (zero bytes) for columns [x0, x1) of rows [y0, y1) of `out`, with
// non-temporal stores when out.non_temporal: what a tile kernel writes where nothing can
// hit, for the renderer's tiles that have no candidates. `stream_runs` false: rows of at
// least kStreamRunBytes go through ordinary vector stores instead (the same bytes), where
// the renderer measures them faster (FillPolicy).
void ClearRect(const PixelBuffer& out, int x0, int x1, int y0, int y1, bool stream_runs = true);

// Columns [x0, x1) of rows [y0, y1) of `out` all the unlit colour of the plan's ellipsoid
// `id` (alpha 1), the same way: the renderer's covered tiles (TileJob::cover).
void FillUnlitRect(const FrameConstants& f, const PixelBuffer& out, int x0, int x1, int y0,
                   int y1, std::uint32_t id, bool stream_runs = true);

// Name of the Highway target TraceTileSimd runs now ("AVX3", "AVX2", ...).
const char* ActiveTargetName();

// The largest relative error of that target's approximate 1/sqrt (0: not known), for
// UseApproxRsqrt: which shading variant TraceTileSimd runs for a frame.
double ApproxRsqrtError();

// Highway targets compiled into this binary, and those of them this CPU supports, best
// first, lower case.
std::vector<std::string> CompiledTargetNames();
std::vector<std::string> SupportedTargetNames();

}  // namespace ell
