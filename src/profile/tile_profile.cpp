#include "src/profile/tile_profile.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "src/plan/frame_plan.h"
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

namespace ell {

TileProfiler::TileProfiler(const FramePlan& plan, std::string target)
    : records_(plan.tiles.size()),
      tiles_x_((plan.frame.width + plan.tile_size - 1) / plan.tile_size),
      width_(plan.frame.width),
      height_(plan.frame.height),
      target_(std::move(target)) {
  for (std::size_t k = 0; k < records_.size(); ++k) {
    const Tile t = plan.tiles[k];
    TileRecord& r = records_[k];
    r.x0 = t.x0, r.y0 = t.y0, r.x1 = t.x1, r.y1 = t.y1;
    r.rays = std::uint64_t(t.x1 - t.x0) * std::uint64_t(t.y1 - t.y0);
    r.candidates = plan.NumCandidates(k);
    r.hits = plan.TileCover(k) >= 0 ? r.rays : 0;  // filled by the band (render_frame.cpp)
  }
  bands_.resize((plan.frame.height + plan.tile_size - 1) / plan.tile_size);
}

void TileProfiler::Finish() {
  for (std::size_t k = 0; k < records_.size(); ++k) {
    TileRecord& r = records_[k];
    if (r.thread >= 0) continue;
    const Band& b = bands_[k / std::size_t(tiles_x_)];
    r.thread = b.thread;
    r.start_ns = r.end_ns = b.end_ns;
    r.tests = 0;
  }
}

namespace {

std::ofstream OpenOrThrow(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
  return out;
}

void CloseOrThrow(std::ofstream& out, const std::string& path) {
  out.close();
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
}

}  // namespace

void WriteTilesCsv(const TileProfiler& p, const std::string& path) {
  std::ofstream out = OpenOrThrow(path);
  out << "tile,x0,y0,x1,y1,thread,start_ns,end_ns,ms,rays,candidates,tests,hits,target\n";
  const auto& r = p.records();
  for (std::size_t k = 0; k < r.size(); ++k) {
    const TileRecord& t = r[k];
    out << k << ',' << t.x0 << ',' << t.y0 << ',' << t.x1 << ',' << t.y1 << ',' << t.thread
        << ',' << t.start_ns << ',' << t.end_ns << ',' << t.ms() << ',' << t.rays << ','
        << t.candidates << ',' << t.tests << ',' << t.hits << ',' << p.target() << '\n';
  }
  CloseOrThrow(out, path);
}

void WriteTrace(const TileProfiler& p, const std::string& path) {
  using nlohmann::json;
  json events = json::array();
  int max_thread = -1;
  const auto& r = p.records();
  for (std::size_t k = 0; k < r.size(); ++k) {
    const TileRecord& t = r[k];
    max_thread = std::max(max_thread, t.thread);
    events.push_back({{"name", "tile " + std::to_string(k)},
                      {"cat", "tile"},
                      {"ph", "X"},
                      {"pid", 1},
                      {"tid", t.thread},
                      {"ts", double(t.start_ns) * 1e-3},  // microseconds
                      {"dur", double(t.end_ns - t.start_ns) * 1e-3},
                      {"args",
                       {{"x0", t.x0}, {"y0", t.y0}, {"x1", t.x1}, {"y1", t.y1},
                        {"rays", t.rays}, {"candidates", t.candidates}, {"tests", t.tests},
                        {"hits", t.hits}, {"target", p.target()}}}});
  }
  // Band fills (background, covered tiles): one event a band, on the thread that filled it.
  for (std::size_t b = 0; b < p.bands().size(); ++b) {
    const TileProfiler::Band& band = p.bands()[b];
    if (band.thread < 0) continue;
    events.push_back({{"name", "clear band " + std::to_string(b)},
                      {"cat", "clear"},
                      {"ph", "X"},
                      {"pid", 1},
                      {"tid", band.thread},
                      {"ts", double(band.end_ns - band.clear_ns) * 1e-3},
                      {"dur", double(band.clear_ns) * 1e-3}});
  }
  for (int th = 0; th <= max_thread; ++th)
    events.push_back({{"name", "thread_name"}, {"ph", "M"}, {"pid", 1}, {"tid", th},
                      {"args", {{"name", "worker " + std::to_string(th)}}}});
  std::ofstream out = OpenOrThrow(path);
  out << json{{"traceEvents", events}, {"displayTimeUnit", "ms"}}.dump() << '\n';
  CloseOrThrow(out, path);
}

HeatmapSize HeatmapSizeFor(int frame_width, int frame_height) {
  const double scale = std::min(1.0, 2048.0 / std::max(frame_width, frame_height));
  const int w = std::max(1, int(std::lround(frame_width * scale)));
  const int h = std::max(1, int(std::lround(frame_height * scale)));
  return {w, h + std::max(24, h / 16), h};
}

void WriteHeatmap(const TileProfiler& p, const std::string& path) {
  // Scale so the long side is at most 2048 px.
  const double scale = std::min(1.0, 2048.0 / std::max(p.width(), p.height()));
  const HeatmapSize size = HeatmapSizeFor(p.width(), p.height());
  const int w = size.width, h = size.map_height, legend = size.height - size.map_height;
  const auto& r = p.records();
  // The colour scale spans the 1st to the 99th percentile of the tiles' times, so that a
  // few slow tiles (first-touch page faults, a thread descheduled) do not crush every other
  // tile into one colour; the tiles beyond it are outlined in red.
  std::vector<double> times;
  times.reserve(r.size());
  for (const TileRecord& t : r) times.push_back(t.ms());
  std::sort(times.begin(), times.end());
  const auto percentile = [&](double q) {
    return times.empty() ? 0.0 : times[std::size_t(q * double(times.size() - 1) + 0.5)];
  };
  const double lo = percentile(0.01), hi = percentile(0.99);
  const double span = hi > lo ? hi - lo : 1.0;

  // One channel of normalised time, then OIIO's perceptual colour map.
  OIIO::ImageBuf value(OIIO::ImageSpec(w, h + legend, 1, OIIO::TypeDesc::FLOAT));
  OIIO::ImageBufAlgo::zero(value);
  const auto rect = [&](const TileRecord& t) {
    return OIIO::ROI(int(t.x0 * scale), std::max(int(t.x1 * scale), int(t.x0 * scale) + 1),
                     int(t.y0 * scale), std::max(int(t.y1 * scale), int(t.y0 * scale) + 1));
  };
  for (const TileRecord& t : r) {
    const float v = float(std::clamp((t.ms() - lo) / span, 0.0, 1.0));
    OIIO::ImageBufAlgo::fill(value, {v}, rect(t));
  }
  // Legend strip: a left-to-right ramp from the 1st to the 99th percentile.
  for (int x = 0; x < w; ++x)
    OIIO::ImageBufAlgo::fill(value, {float(x) / std::max(1, w - 1)},
                             OIIO::ROI(x, x + 1, h + legend / 3, h + legend));
  OIIO::ImageBuf rgb = OIIO::ImageBufAlgo::color_map(value, 0, "viridis");
  OIIO::ImageBufAlgo::fill(rgb, {0.f, 0.f, 0.f}, OIIO::ROI(0, w, h, h + legend / 3));
  const float red[3] = {1, 0, 0};
  std::size_t outliers = 0;
  for (const TileRecord& t : r) {
    if (!(t.ms() > hi)) continue;
    const OIIO::ROI b = rect(t);
    OIIO::ImageBufAlgo::render_box(rgb, b.xbegin, b.ybegin, b.xend - 1, b.yend - 1, red);
    ++outliers;
  }
  char text[160];
  std::snprintf(text, sizeof text, "%.3f ms (1st percentile)", lo);
  const int font_size = std::max(10, legend / 2);
  const float white[3] = {1, 1, 1};
  // Text needs a font; a machine without one still gets the ramp (the summary has the values).
  OIIO::ImageBufAlgo::render_text(rgb, 4, h + legend - 4, text, font_size, "DejaVuSans", white,
                                  OIIO::ImageBufAlgo::TextAlignX::Left,
                                  OIIO::ImageBufAlgo::TextAlignY::Baseline, 2);
  std::snprintf(text, sizeof text, "%.3f ms per tile (99th; %zu slower, outlined red)", hi,
                outliers);
  OIIO::ImageBufAlgo::render_text(rgb, w - 4, h + legend - 4, text, font_size, "DejaVuSans", white,
                                  OIIO::ImageBufAlgo::TextAlignX::Right,
                                  OIIO::ImageBufAlgo::TextAlignY::Baseline, 2);
  rgb.geterror();  // a missing font is not a failure
  if (!rgb.write(path, OIIO::TypeDesc::UINT8))
    throw std::runtime_error("cannot write '" + path + "': " + rgb.geterror());
}

ProfileSummary Summarize(const TileProfiler& p) {
  ProfileSummary s;
  const auto& r = p.records();
  s.tiles = r.size();
  if (r.empty()) return s;
  std::vector<std::size_t> order(r.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return r[a].ms() > r[b].ms() || (r[a].ms() == r[b].ms() && a < b);
  });
  auto at = [&](double q) { return r[order[std::size_t(q * double(r.size() - 1))]].ms(); };
  s.max_ms = r[order.front()].ms();
  s.min_ms = r[order.back()].ms();
  s.median_ms = at(0.5);
  s.p99_ms = at(0.01);  // order is slowest first
  s.slowest.assign(order.begin(), order.begin() + std::min<std::size_t>(5, order.size()));
  auto add_busy = [&](int thread, double ms) {
    if (thread < 0) return;
    if (std::size_t(thread) >= s.busy_ms.size()) s.busy_ms.resize(thread + 1, 0.0);
    s.busy_ms[thread] += ms;
  };
  for (const TileRecord& t : r) add_busy(t.thread, t.ms());
  for (const TileProfiler::Band& b : p.bands()) add_busy(b.thread, double(b.clear_ns) * 1e-6);
  const double total = std::accumulate(s.busy_ms.begin(), s.busy_ms.end(), 0.0);
  const double mean = s.busy_ms.empty() ? 0 : total / double(s.busy_ms.size());
  s.imbalance = mean > 0 ? *std::max_element(s.busy_ms.begin(), s.busy_ms.end()) / mean : 1.0;
  return s;
}

std::string FormatSummary(const TileProfiler& p, const ProfileSummary& s) {
  char line[256];
  std::string out;
  std::snprintf(line, sizeof line,
                "profile: %zu tiles, tile ms min %.4f / median %.4f / p99 %.4f / max %.4f\n",
                s.tiles, s.min_ms, s.median_ms, s.p99_ms, s.max_ms);
  out += line;
  for (std::size_t k : s.slowest) {
    const TileRecord& t = p.records()[k];
    std::snprintf(line, sizeof line,
                  "profile:   slow tile %zu [%d,%d)x[%d,%d) %.4f ms, thread %d, %llu "
                  "candidates, %llu tests, %llu hits\n",
                  k, t.x0, t.x1, t.y0, t.y1, t.ms(), t.thread,
                  (unsigned long long)t.candidates, (unsigned long long)t.tests,
                  (unsigned long long)t.hits);
    out += line;
  }
  out += "profile: busy ms per thread:";
  for (std::size_t th = 0; th < s.busy_ms.size(); ++th) {
    std::snprintf(line, sizeof line, " %zu=%.2f", th, s.busy_ms[th]);
    out += line;
  }
  std::snprintf(line, sizeof line,
                "; load imbalance (max/mean) %.3f; band fills (background, covered) %.2f ms "
                "outside tiles\n",
                s.imbalance, double(p.band_clear_ns()) * 1e-6);
  out += line;
  return out;
}

}  // namespace ell
