// Renders a planned frame: tiles spread over oneTBB threads, one kernel call per tile (or per
// run of covered tiles side by side: KernelJobEnd).
// The image does not depend on the thread count or the tile size: every pixel is computed
// from its own ray alone.
#pragma once

#include <cstddef>
#include <vector>

#include "kernels/trace_tile.h"
#include "src/plan/frame_constants.h"
#include "src/plan/frame_plan.h"

namespace ell {

class FillPolicy;
class Progress;
class TileProfiler;

// The job for tile k, clipped to rows [y_begin, y_end).
TileJob MakeTileJob(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                    int y_begin, int y_end);

// The job for tiles [k, end) of one row of tiles, side by side, clipped to rows
// [y_begin, y_end): columns from tile k's first to tile end - 1's last, tile k's candidates
// and cover (KernelJobEnd's runs share them).
TileJob MakeRunJob(const FramePlan& plan, std::size_t k, std::size_t end, const PixelBuffer& out,
                   int y_begin, int y_end);

// The pixels of tile k, rows [y_begin, y_end), within the screen rectangle of a candidate the
// plan routed to the double path (FramePlan::double_path) or one of its double_path_rects,
// traced again by that path with the tile's candidates, the routed ones included, that meet
// the rectangle: what the fills and the kernel wrote there is replaced (and in `aux`, if
// given, the ids and depths). A pixel in two such rectangles is traced twice, to the same
// bytes. Every pixel of such a rectangle is traced so whatever the tiles, so the image does
// not depend on them. Returns the tests made (the hits stay the kernel's count, which leaves
// out the routed ellipsoids). RenderRows calls it after each tile's fill or kernel.
std::uint64_t TraceDoublePath(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                              int y_begin, int y_end, const AuxBuffer& aux = {});

// Whether tile k is the kernel's work (a ray test per pixel), or else written by a band's
// fill without one: no candidates (background), or covered in an unlit frame (the cover's
// colour). A lit covered tile is the kernel's: its shading varies per pixel.
bool NeedsKernel(const FramePlan& plan, std::size_t k);

// Tiles the kernel renders in one call: in a lit frame (whose tile edge, a multiple of
// kMaxPacketLanes, makes the run's packets begin where its tiles' would), a run of tiles
// side by side in one row, covered by the same ellipsoid (FramePlan::TileCover), each with
// that one candidate, within one of the row's aligned blocks of kCoveredRunTiles tiles;
// else one tile. The
// run's pixels are those of its tiles rendered apart (every pixel is computed from its own
// ray alone). A covered tile's rows are shaded eight at a time, each group of eight rows
// first setting up its rows' terms (directions, the quadric's row coefficients, the
// light's linear forms): over a run that set-up is paid once for all of its tiles instead
// of once a tile (a 32 px tile has two packets a row). The blocks are RenderRows's units of
// work, so the jobs do not depend on how the threads share a band, and a band has enough
// of them to spread over the threads. PERF: BM_CanonicalTiles/avx3/lit
inline constexpr std::size_t kCoveredRunTiles = 16;

// The end of the kernel's job that begins at tile k (NeedsKernel): k + 1, or the end of the
// run of covered tiles that begins there.
std::size_t KernelJobEnd(const FramePlan& plan, std::size_t k);

// The frame's kernel jobs [first, end), in tile order, as RenderRows forms them: for
// benchmarks that time the kernel alone, and tests.
struct TileRun {
  std::size_t first, end;
};
std::vector<TileRun> KernelJobs(const FramePlan& plan);

// Renders rows [y_begin, y_end) of the frame into `out` (whose y_origin is usually
// y_begin, or 0 for a whole frame). `progress` and `profile` may be null; without a
// profiler no clock is read (with one, its clock must have been started: StartFrame).
// `fills`: how long fills are written, timed and decided by the caller's FillPolicy
// (which may serve many frames); null: always streamed. Returns the kernels' counts.
TileCounts RenderRows(const FramePlan& plan, const Kernel& kernel, const PixelBuffer& out,
                      int y_begin, int y_end, Progress* progress,
                      TileProfiler* profile = nullptr, FillPolicy* fills = nullptr);

// The whole frame into `out`; starts the profiler's clock.
TileCounts RenderFrame(const FramePlan& plan, const Kernel& kernel, const PixelBuffer& out,
                       Progress* progress, TileProfiler* profile = nullptr,
                       FillPolicy* fills = nullptr);

}  // namespace ell
