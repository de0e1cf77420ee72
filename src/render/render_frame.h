// Renders a planned frame: tiles spread over oneTBB threads, one kernel call per tile.
// The image does not depend on the thread count or the tile size: every pixel is computed
// from its own ray alone.
#pragma once

#include "kernels/frame_constants.h"
#include "kernels/trace_tile.h"
#include "src/plan/frame_plan.h"

namespace ell {

class Progress;
class TileProfiler;

// The job for tile k, clipped to rows [y_begin, y_end).
TileJob MakeTileJob(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                    int y_begin, int y_end);

// Whether tile k is the kernel's work (a ray test per pixel), or else written by a band's
// fill without one: no candidates (background), or covered in an unlit frame (the cover's
// colour). A lit covered tile is the kernel's: its shading varies per pixel.
bool NeedsKernel(const FramePlan& plan, std::size_t k);

// Renders rows [y_begin, y_end) of the frame into `out` (whose y_origin is usually
// y_begin, or 0 for a whole frame). `progress` and `profile` may be null; without a
// profiler no clock is read (with one, its clock must have been started: StartFrame).
// Returns the kernels' counts.
TileCounts RenderRows(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out,
                      int y_begin, int y_end, Progress* progress,
                      TileProfiler* profile = nullptr);

// The whole frame into `out`; starts the profiler's clock.
TileCounts RenderFrame(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out,
                       Progress* progress, TileProfiler* profile = nullptr);

}  // namespace ell
