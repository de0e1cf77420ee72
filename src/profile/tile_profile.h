// Per-tile profiling (`--profile PREFIX`): what each tile cost, on which thread, and why.
// The renderer fills one record per tile into a vector sized before the frame, each record
// by the one thread that ran the tile: no locks, no atomics. Without a profiler the render
// loop reads no clock at all.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace ell {

struct FramePlan;

struct TileRecord {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int thread = -1;                  // TBB thread index within the arena
  std::int64_t start_ns = 0, end_ns = 0;  // steady clock, from the frame's start
  std::uint64_t rays = 0, candidates = 0, tests = 0, hits = 0;
  double ms() const { return double(end_ns - start_ns) * 1e-6; }
};

class TileProfiler {
 public:
  using Clock = std::chrono::steady_clock;
  struct Band {
    std::int64_t clear_ns = 0, end_ns = 0;
    int thread = -1;
  };

  // Records are laid out from the plan before the frame (rectangle, rays, candidates), so
  // the frame itself only writes what it measures, and only for tiles that run a kernel.
  TileProfiler(const FramePlan& plan, std::string target);

  void StartFrame() { start_ = Clock::now(); }
  std::int64_t Now() const {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start_).count();
  }
  TileRecord& operator[](std::size_t tile) { return records_[tile]; }
  // A band's fill of its tiles without ray tests (background, covered): how long it took,
  // when it ended, on which thread.
  void SetBand(std::size_t band, std::int64_t clear_ns, std::int64_t end_ns, int thread) {
    bands_[band] = {clear_ns, end_ns, thread};
  }
  // After the frame: tiles that ran no kernel (no candidates, or covered: their pixels came
  // with the band's fill) get a zero-length record at their band's end, on its thread.
  void Finish();
  std::int64_t band_clear_ns() const {
    std::int64_t sum = 0;
    for (const Band& b : bands_) sum += b.clear_ns;
    return sum;
  }

  const std::vector<TileRecord>& records() const { return records_; }
  const std::vector<Band>& bands() const { return bands_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const std::string& target() const { return target_; }

 private:
  std::vector<TileRecord> records_;
  std::vector<Band> bands_;
  int tiles_x_;
  int width_, height_;
  std::string target_;
  Clock::time_point start_;
};

// PREFIX.tiles.csv: one row a tile, with a header.
void WriteTilesCsv(const TileProfiler& p, const std::string& path);
// PREFIX.trace.json: Chrome trace-event format, one complete ("X") event a tile, one track
// a thread; opens in Perfetto or chrome://tracing.
void WriteTrace(const TileProfiler& p, const std::string& path);
// PREFIX.heatmap.png: the frame's tiles coloured by time (viridis) from the 1st to the 99th
// percentile, the slower ones outlined in red, scaled to at most 2048 px on the long side,
// with a legend strip giving the scale's ends in ms.
void WriteHeatmap(const TileProfiler& p, const std::string& path);
// The heatmap's size for a frame: the frame scaled to at most 2048 px on its long side,
// plus the legend strip below it.
struct HeatmapSize {
  int width, height, map_height;
};
HeatmapSize HeatmapSizeFor(int frame_width, int frame_height);

struct ProfileSummary {
  std::size_t tiles = 0;
  double min_ms = 0, median_ms = 0, p99_ms = 0, max_ms = 0;
  std::vector<std::size_t> slowest;   // up to five tile indices, slowest first
  std::vector<double> busy_ms;        // per thread: its tiles and its band clears
  double imbalance = 0;               // max busy / mean busy
};
ProfileSummary Summarize(const TileProfiler& p);
std::string FormatSummary(const TileProfiler& p, const ProfileSummary& s);

}  // namespace ell
