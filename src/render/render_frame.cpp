#include "src/render/render_frame.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "kernels/scalar.h"
#include "src/profile/tile_profile.h"
#include "src/render/fill_policy.h"
#include "src/render/progress.h"

namespace ell {

TileJob MakeTileJob(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                    int y_begin, int y_end) {
  return MakeRunJob(plan, k, k + 1, out, y_begin, y_end);
}

TileJob MakeRunJob(const FramePlan& plan, std::size_t k, std::size_t end, const PixelBuffer& out,
                   int y_begin, int y_end) {
  const Tile t = plan.tiles[k];
  TileJob job;
  job.x0 = t.x0, job.x1 = plan.tiles[end - 1].x1;
  job.y0 = std::max(t.y0, y_begin), job.y1 = std::min(t.y1, y_end);
  job.candidates = plan.Candidates(k);
  job.num_candidates = plan.NumCandidates(k);
  job.path = plan.Path(k);
  job.out = out;
  return job;
}

std::uint64_t TraceDoublePath(const FramePlan& plan, std::size_t k, const PixelBuffer& out,
                              int y_begin, int y_end, const AuxBuffer& aux) {
  TileJob tile = MakeTileJob(plan, k, out, y_begin, y_end);
  tile.aux = aux;
  tile.path = TilePath::kGeneral;
  // The rectangles, within the tile's rows in [y_begin, y_end), and the box about them.
  std::vector<PixelRect> rects;
  PixelRect box{tile.x1, tile.y1, tile.x0, tile.y0};
  plan.ForEachDoublePathRect(k, [&](int x0, int x1, int y0, int y1) {
    const PixelRect r{x0, std::max(tile.y0, y0), x1, std::min(tile.y1, y1)};
    if (r.empty()) return;
    rects.push_back(r);
    box = {std::min(box.x0, r.x0), std::min(box.y0, r.y0), std::max(box.x1, r.x1),
           std::max(box.y1, r.y1)};
  });
  if (rects.empty()) return 0;
  // The candidates that meet the box, nearest t_min first: each ray stops once its hit is
  // nearer than the next one can be. Those that meet the box but not a pixel's rectangle
  // cannot hit there (their screen rectangles bound their silhouettes), so a pixel's winner
  // is the one it has in its own rectangles' lists.
  std::vector<std::uint32_t> near;
  plan.DoublePathCandidates(k, box.x0, box.x1, box.y0, box.y1, near);
  const auto& bounds = plan.frame.bounds;
  std::sort(near.begin(), near.end(), [&](std::uint32_t a, std::uint32_t b) {
    return bounds[a].t_min < bounds[b].t_min || (bounds[a].t_min == bounds[b].t_min && a < b);
  });
  TileJob job = tile;
  job.candidates = near.data(), job.num_candidates = near.size();
  std::uint64_t tests = 0;
  const auto trace = [&](int x0, int x1, int y0, int y1) {
    job.x0 = x0, job.x1 = x1, job.y0 = y0, job.y1 = y1;
    tests += scalar::TraceTile<double, true>(plan.frame, job).tests;
  };
  // Every pixel once, where rectangles overlap: the box when one rectangle fills it, else
  // row by row, the runs of columns the row's rectangles cover.
  for (const PixelRect& r : rects)
    if (r.x0 == box.x0 && r.x1 == box.x1 && r.y0 == box.y0 && r.y1 == box.y1) {
      trace(box.x0, box.x1, box.y0, box.y1);
      return tests;
    }
  std::vector<std::pair<int, int>> runs;
  for (int y = box.y0; y < box.y1; ++y) {
    runs.clear();
    for (const PixelRect& r : rects)
      if (r.y0 <= y && y < r.y1) runs.push_back({r.x0, r.x1});
    std::sort(runs.begin(), runs.end());
    for (std::size_t i = 0; i < runs.size();) {
      int x1 = runs[i].second;
      std::size_t j = i + 1;
      for (; j < runs.size() && runs[j].first <= x1; ++j) x1 = std::max(x1, runs[j].second);
      trace(runs[i].first, x1, y, y + 1);
      i = j;
    }
  }
  return tests;
}

namespace {

// What a tile's pixels are without a ray test: kBackground (no candidates), the plan's
// number of the ellipsoid that covers it (FramePlan::tile_cover, in an unlit frame), or
// kTraced (the kernel's work: a lit covered tile's too).
constexpr std::int64_t kBackground = -2, kTraced = -1;
std::int64_t PlainContent(const FramePlan& plan, std::size_t k) {
  switch (plan.Path(k)) {
    case TilePath::kBackground:
      return kBackground;
    case TilePath::kCovered:
      return plan.frame.mode == ShadeMode::kUnlit ? plan.TileCover(k) : kTraced;
    case TilePath::kLone:
    case TilePath::kGeneral:
      break;
  }
  return kTraced;
}

}  // namespace

bool NeedsKernel(const FramePlan& plan, std::size_t k) { return PlainContent(plan, k) == kTraced; }

std::size_t KernelJobEnd(const FramePlan& plan, std::size_t k) {
  const std::int32_t cover = plan.TileCover(k);
  std::size_t b = k + 1;
  // (The plan's tile edge is a multiple of kMaxPacketLanes, so the run's packets begin
  // where its tiles' would.)
  if (cover < 0 || plan.frame.mode != ShadeMode::kLit) return b;
  // The end of k's block: kCoveredRunTiles columns, aligned, cut by the row's end.
  const std::size_t tiles_x = plan.tiles.tiles_x(), column = k % tiles_x;
  const std::size_t block_end = (column / kCoveredRunTiles + 1) * kCoveredRunTiles;
  const std::size_t end = k - column + std::min(tiles_x, block_end);
  while (b < end && plan.TileCover(b) == cover) ++b;
  return b;
}

namespace {

// fn(first, end) for each kernel job among tiles [first, end), which begin a job and end
// one (a block's edges, a row's, the frame's).
template <class Fn>
void ForEachKernelJob(const FramePlan& plan, std::size_t first, std::size_t end, Fn&& fn) {
  for (std::size_t k = first; k < end;) {
    if (!NeedsKernel(plan, k)) {
      ++k;
      continue;
    }
    const std::size_t job_end = KernelJobEnd(plan, k);
    fn(k, job_end);
    k = job_end;
  }
}

}  // namespace

std::vector<TileRun> KernelJobs(const FramePlan& plan) {
  std::vector<TileRun> jobs;
  ForEachKernelJob(plan, 0, plan.tiles.size(),
                   [&](std::size_t k, std::size_t end) { jobs.push_back({k, end}); });
  return jobs;
}

namespace {

// The band's tiles that need no ray test, rows [y0, y1): one fill for each run of such
// tiles with the same content, so a long run's rows are whole cache lines, streamed into a
// non-temporal frame (Kernel::clear). A run the frame's width (its rows one stretch of memory)
// is written the way `fills` finds faster, streamed or with ordinary stores; the others
// are streamed, which writes them faster than ordinary stores do. PERF:
// BM_FrameOverFloor/canonical*/16384. The other tiles write every pixel of their
// own, so each byte of the frame is written once. Returns the covered pixels (hits).
std::uint64_t FillPlainTiles(const FramePlan& plan, const Kernel& kernel, const PixelBuffer& out,
                             std::size_t row_first, std::size_t tiles_x, int y0, int y1,
                             FillPolicy* fills) {
  std::uint64_t hits = 0;
  for (std::size_t a = row_first, end = row_first + tiles_x; a < end;) {
    const std::int64_t content = PlainContent(plan, a);
    std::size_t b = a + 1;
    if (content != kTraced) {
      while (b < end && PlainContent(plan, b) == content) ++b;
      const int x0 = plan.tiles[a].x0, x1 = plan.tiles[b - 1].x1;
      const auto fill = [&](bool stream) {
        if (content == kBackground)
          kernel.clear(out, x0, x1, y0, y1, stream);
        else
          kernel.fill_unlit(plan.frame, out, x0, x1, y0, y1, std::uint32_t(content), stream);
      };
      if (fills && LongRun(out, x0, x1) && x1 - x0 == plan.frame.width) {
        const bool stream = fills->Stream();  // a long run the frame's width: timed
        const auto start = std::chrono::steady_clock::now();
        fill(stream);
        const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
            std::chrono::steady_clock::now() - start);
        const std::size_t row_bytes = std::size_t(x1 - x0) * std::size_t(out.channels) *
                                      out.ElementBytes();
        fills->Record(stream, row_bytes * std::uint64_t(y1 - y0), ns.count());
      } else {
        fill(true);
      }
      if (content != kBackground) hits += std::uint64_t(x1 - x0) * std::uint64_t(y1 - y0);
    }
    a = b;
  }
  return hits;
}

// One job of the kernel, tiles [k, end) (KernelJobEnd), with its measurements: thread,
// interval, tests, hits (the rest of each record was laid out from the plan). A run of
// covered tiles is one call: its interval is split over its tiles by their pixels, and
// each tile's tests and hits are its pixels (every one a hit of its cover). `clock` holds
// the time the previous job of this chunk of tiles ended, or -1 before the first (then one
// read more): one clock read a job, its end being the next one's start.
TileCounts RunProfiled(const FramePlan& plan, const Kernel& kernel, const TileJob& job,
                       std::size_t k, std::size_t end, int thread, std::int64_t& clock,
                       TileProfiler& profile) {
  const std::int64_t start = clock >= 0 ? clock : profile.Now();
  const TileCounts c = kernel.trace(plan.frame, job);
  clock = profile.Now();
  const auto pixels = [&](std::size_t i) {
    const Tile t = plan.tiles[i];
    return std::int64_t(t.x1 - t.x0) * std::int64_t(job.y1 - job.y0);
  };
  std::int64_t all = 0, before = 0;
  for (std::size_t i = k; i < end; ++i) all += pixels(i);
  for (std::size_t i = k; i < end; ++i) {
    TileRecord& r = profile[i];
    r.thread = thread;
    r.start_ns = start + (clock - start) * before / std::max<std::int64_t>(all, 1);
    before += pixels(i);
    r.end_ns = start + (clock - start) * before / std::max<std::int64_t>(all, 1);
    if (end == k + 1)
      r.tests = c.tests, r.hits = c.hits;
    else
      r.tests = r.hits = std::uint64_t(pixels(i));
  }
  return c;
}

}  // namespace

TileCounts RenderRows(const FramePlan& plan, const Kernel& kernel, const PixelBuffer& out,
                      int y_begin, int y_end, Progress* progress, TileProfiler* profile,
                      FillPolicy* fills) {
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
          FillPlainTiles(plan, kernel, out, std::size_t(band) * tiles_x, tiles_x, y0, y1,
                         fills);
      if (profile) {
        const std::int64_t cleared = profile->Now();
        profile->SetBand(std::size_t(band), cleared - clear_start, cleared,
                         tbb::this_task_arena::current_thread_index());
      }
      const std::size_t row_first = std::size_t(band) * tiles_x;
      // Nested: a frame only a band or two high still spreads over every thread. A chunk is
      // whole blocks of kCoveredRunTiles tiles, which no kernel job crosses (KernelJobEnd),
      // so the jobs are the same however the chunks fall.
      const std::size_t row_end = row_first + tiles_x;
      const std::size_t blocks = (tiles_x + kCoveredRunTiles - 1) / kCoveredRunTiles;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
        const int thread = profile ? tbb::this_task_arena::current_thread_index() : -1;
        std::int64_t clock = -1;
        const std::size_t first = row_first + range.begin() * kCoveredRunTiles;
        const std::size_t end = std::min(row_end, row_first + range.end() * kCoveredRunTiles);
        ForEachKernelJob(plan, first, end, [&](std::size_t k, std::size_t job_end) {
          const TileJob job = MakeRunJob(plan, k, job_end, out, y_begin, y_end);
          counts.local() += profile ? RunProfiled(plan, kernel, job, k, job_end, thread, clock,
                                                  *profile)
                                    : kernel.trace(plan.frame, job);
        });
        // After the fills and the kernel: the pixels of the routed ellipsoids.
        if (plan.HasAnyDoublePath())
          for (std::size_t i = first; i < end; ++i)
            if (plan.HasDoublePath(i))
              counts.local().tests += TraceDoublePath(plan, i, out, y_begin, y_end);
      });
      if (progress) progress->Add(std::uint64_t(y1 - y0));  // rows
    }
  });
  TileCounts total;
  counts.combine_each([&](const TileCounts& c) { total += c; });
  return total;
}

TileCounts RenderFrame(const FramePlan& plan, const Kernel& kernel, const PixelBuffer& out,
                       Progress* progress, TileProfiler* profile, FillPolicy* fills) {
  if (profile) profile->StartFrame();
  return RenderRows(plan, kernel, out, 0, plan.frame.height, progress, profile, fills);
}

}  // namespace ell
