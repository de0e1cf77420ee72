// The plain (SIMD-free) interface to the tile kernels. The renderer picks one kernel at
// start-up and calls it once per tile; nothing here changes during a frame.
#pragma once

#include <string>
#include <vector>

#include "kernels/frame_constants.h"

namespace ell {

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
