#include "src/render/render_frame.h"

#include <algorithm>
#include <cstdint>

#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "src/profile/tile_profile.h"
#include "src/render/progress.h"

namespace ell {

TileJob MakeTileJob(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                    int y_begin, int y_end) {
  const Tile t = plan.tiles[k];
  TileJob job;
  job.x0 = t.x0, job.x1 = t.x1;
  job.y0 = std::max(t.y0, y_begin), job.y1 = std::min(t.y1, y_end);
  job.candidates = plan.Candidates(k);
  job.num_candidates = plan.NumCandidates(k);
  job.cover = plan.TileCover(k);
  job.out = out;
  return job;
}

namespace {

// What a tile's pixels are without a ray test: kBackground (no candidates), the plan's
// number of the ellipsoid that covers it (FramePlan::tile_cover, in an unlit frame), or
// kTraced (the kernel's work: a lit covered tile's too).
constexpr std::int64_t kBackground = -2, kTraced = -1;
std::int64_t PlainContent(const FramePlan& plan, std::size_t k) {
  if (plan.NumCandidates(k) == 0) return kBackground;
  return plan.frame.mode == ShadeMode::kUnlit ? plan.TileCover(k) : kTraced;
}

}  // namespace

bool NeedsKernel(const FramePlan& plan, std::size_t k) { return PlainContent(plan, k) == kTraced; }

namespace {

// The band's tiles that need no ray test, rows [y0, y1): one fill for each run of such
// tiles with the same content, so a long run's rows are whole cache lines, streamed into a
// non-temporal frame (ClearRect). The other tiles write every pixel of their own, so each
// byte of the frame is written once. Returns the covered pixels (hits).
std::uint64_t FillPlainTiles(const FramePlan& plan, const PixelBuffer& out,
                             std::size_t row_first, std::size_t tiles_x, int y0, int y1) {
  std::uint64_t hits = 0;
  for (std::size_t a = row_first, end = row_first + tiles_x; a < end;) {
    const std::int64_t content = PlainContent(plan, a);
    std::size_t b = a + 1;
    if (content != kTraced) {
      while (b < end && PlainContent(plan, b) == content) ++b;
      const int x0 = plan.tiles[a].x0, x1 = plan.tiles[b - 1].x1;
      if (content == kBackground) {
        ClearRect(out, x0, x1, y0, y1);
      } else {
        FillUnlitRect(plan.frame, out, x0, x1, y0, y1, std::uint32_t(content));
        hits += std::uint64_t(x1 - x0) * std::uint64_t(y1 - y0);
      }
    }
    a = b;
  }
  return hits;
}

// One tile that has candidates, with its measurements: thread, interval, tests, hits (the
// rest of its record was laid out from the plan). `clock` holds the time the previous tile
// of this run of tiles ended, or -1 before the first (then one read more): one clock read
// a tile, its end being the next one's start.
TileCounts RunProfiled(const FramePlan& plan, TileKernel kernel, const TileJob& job,
                       std::size_t k, int thread, std::int64_t& clock, TileProfiler& profile) {
  TileRecord& r = profile[k];
  r.thread = thread;
  r.start_ns = clock >= 0 ? clock : profile.Now();
  const TileCounts c = kernel(plan.frame, job);
  r.end_ns = clock = profile.Now();
  r.tests = c.tests, r.hits = c.hits;
  return c;
}

}  // namespace

TileCounts RenderRows(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out,
                      int y_begin, int y_end, Progress* progress, TileProfiler* profile) {
  // Tiles are row-major; a band is one row of tiles. A band's tiles that need no ray test
  // are filled first, then the others run.
  const int ts = plan.tile_size;
  const std::size_t tiles_x = std::size_t(plan.frame.width + ts - 1) / ts;
  const int band_begin = y_begin / ts, band_end = (y_end + ts - 1) / ts;
  // Counts per thread, summed at the end: integer sums, the same totals every run, and no
  // per-frame allocation (a fresh buffer would page-fault every frame).
  tbb::combinable<TileCounts> counts;
  tbb::parallel_for(tbb::blocked_range<int>(band_begin, band_end, 1), [&](const auto& bands) {
    for (int band = bands.begin(); band != bands.end(); ++band) {
      const int y0 = std::max(band * ts, y_begin);
      const int y1 = std::min(std::min((band + 1) * ts, plan.frame.height), y_end);
      const std::int64_t clear_start = profile ? profile->Now() : 0;
      counts.local().hits +=
          FillPlainTiles(plan, out, std::size_t(band) * tiles_x, tiles_x, y0, y1);
      if (profile) {
        const std::int64_t cleared = profile->Now();
        profile->SetBand(std::size_t(band), cleared - clear_start, cleared,
                         tbb::this_task_arena::current_thread_index());
      }
      const std::size_t row_first = std::size_t(band) * tiles_x;
      // Nested: a frame only a band or two high still spreads over every thread.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(row_first, row_first + tiles_x, 1),
                        [&](const auto& range) {
                          const int thread = profile ? tbb::this_task_arena::current_thread_index() : -1;
                          std::int64_t clock = -1;
                          for (std::size_t k = range.begin(); k != range.end(); ++k) {
                            if (!NeedsKernel(plan, k)) continue;
                            const TileJob job = MakeTileJob(plan, k, out, y_begin, y_end);
                            counts.local() +=
                                profile ? RunProfiled(plan, kernel, job, k, thread, clock, *profile)
                                        : kernel(plan.frame, job);
                          }
                        });
      if (progress) progress->Add(std::uint64_t(y1 - y0));  // rows
    }
  });
  TileCounts total;
  counts.combine_each([&](const TileCounts& c) { total += c; });
  return total;
}

TileCounts RenderFrame(const FramePlan& plan, TileKernel kernel, const PixelBuffer& out,
                       Progress* progress, TileProfiler* profile) {
  if (profile) profile->StartFrame();
  return RenderRows(plan, kernel, out, 0, plan.frame.height, progress, profile);
}

}  // namespace ell
