// Streaming a frame to an image file in bands of rows: band k+1
// renders on the oneTBB threads while a writer thread hands band k to OpenImageIO's
// scanline writes. Two band buffers, reused band after band: memory is O(width x band)
// whatever the height, and encoding, the slow part for big PNGs, hides the rendering.
#pragma once

#include <atomic>

#include "kernels/trace_tile.h"
#include "src/plan/frame_plan.h"

namespace ell {

class ImageSink;
class Progress;
class FillPolicy;
class TileProfiler;
struct OutputSpec;

struct StreamStats {
  double render_s = 0;  // wall time the render threads spent rendering bands
  double encode_s = 0;  // wall time the writer spent in OpenImageIO
  double wait_s = 0;    // wall time rendering waited for a free band buffer
  TileCounts counts;
  // Bytes of the fills' whole-row runs streamed and written with ordinary stores
  // (FillPolicy; none in bands the caches hold).
  std::uint64_t fill_streamed_bytes = 0, fill_plain_bytes = 0;
};

// Raised when `cancel` is set (Ctrl-C): nothing was committed; the sink removes its file.
struct Interrupted : std::runtime_error {
  Interrupted() : std::runtime_error("interrupted") {}
};

// Rows per band: a whole number of tiles, about 32 MiB of pixels, at least one tile.
int ChooseBandRows(const OutputSpec& spec, int tile_size);

// Renders `plan` band by band into `sink` (not yet committed: the caller commits), or
// into nothing when `sink` is null (--no-write). `band_rows` >= 1 (any value works; a
// multiple of the tile size avoids re-running tiles, and is required with a profiler).
// `fills`: the caller's FillPolicy, kept across frames; null: one of the frame's own.
StreamStats StreamFrame(const FramePlan& plan, const Kernel& kernel, ImageSink* sink,
                        const OutputSpec& spec, int band_rows, Progress* progress,
                        TileProfiler* profile, const std::atomic<bool>* cancel,
                        FillPolicy* fills = nullptr);

}  // namespace ell
