#include "src/render/render_frame.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "src/render/progress.h"

namespace ell {

void RenderRows(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out, int y_begin,
                int y_end, Progress* progress) {
  // Tiles are row-major, so the tiles overlapping [y_begin, y_end) are contiguous.
  const auto& tiles = plan.tiles;
  const auto first = std::lower_bound(tiles.begin(), tiles.end(), y_begin,
                                      [](const Tile& t, int y) { return t.y1 <= y; });
  const auto last = std::lower_bound(first, tiles.end(), y_end,
                                     [](const Tile& t, int y) { return t.y0 < y; });
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(first - tiles.begin(), last - tiles.begin(), 1),
      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t k = range.begin(); k != range.end(); ++k) {
          const Tile& t = tiles[k];
          TileJob job;
          job.x0 = t.x0, job.x1 = t.x1;
          job.y0 = std::max(t.y0, y_begin), job.y1 = std::min(t.y1, y_end);
          job.candidates = plan.candidates.data();
          job.num_candidates = plan.candidates.size();
          job.out = out;
          kernel(plan.frame, job);
        }
        if (progress) progress->Add(range.size());
      });
}

}  // namespace ell
