#include "src/render/render_frame.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "src/render/progress.h"

namespace ell {

TileJob MakeTileJob(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                    int y_begin, int y_end) {
  const Tile& t = plan.tiles[k];
  TileJob job;
  job.x0 = t.x0, job.x1 = t.x1;
  job.y0 = std::max(t.y0, y_begin), job.y1 = std::min(t.y1, y_end);
  job.candidates = plan.Candidates(k);
  job.num_candidates = plan.NumCandidates(k);
  job.out = out;
  return job;
}

TileCounts RenderRows(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out,
                      int y_begin, int y_end, Progress* progress) {
  // Tiles are row-major, so the tiles overlapping [y_begin, y_end) are contiguous.
  const auto& tiles = plan.tiles;
  const auto first = std::lower_bound(tiles.begin(), tiles.end(), y_begin,
                                      [](const Tile& t, int y) { return t.y1 <= y; });
  const auto last = std::lower_bound(first, tiles.end(), y_end,
                                     [](const Tile& t, int y) { return t.y0 < y; });
  const std::size_t begin = first - tiles.begin(), end = last - tiles.begin();
  // Counts per tile, summed afterwards in tile order: no atomics, same totals every run.
  std::vector<TileCounts> counts(end - begin);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, 1),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t k = range.begin(); k != range.end(); ++k)
                        counts[k - begin] =
                            kernel(plan.frame, MakeTileJob(plan, k, out, y_begin, y_end));
                      if (progress) progress->Add(range.size());
                    });
  TileCounts total;
  for (const TileCounts& c : counts) total += c;
  return total;
}

}  // namespace ell
