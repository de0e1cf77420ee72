#include "src/render/stream_frame.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "src/image/image_sink.h"
#include "src/profile/tile_profile.h"
#include "src/render/fill_policy.h"
#include "src/render/render_frame.h"

namespace ell {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A band buffer and the rows it holds.
struct Band {
  explicit Band(const OutputSpec& spec) : frame(spec) {}
  Framebuffer frame;
  int y0 = 0, y1 = 0;
  bool full = false;  // rendered, waiting for (or being written by) the writer
};

}  // namespace

int ChooseBandRows(const OutputSpec& spec, int tile_size) {
  const std::uint64_t row_bytes = FrameBytes(OutputSpec{spec.width, 1, spec.channels, spec.type});
  const std::uint64_t target = 32ull << 20;
  const std::uint64_t tiles = std::max<std::uint64_t>(1, target / (row_bytes * tile_size));
  return int(std::min<std::uint64_t>(tiles * tile_size, std::uint64_t(spec.height)));
}

StreamStats StreamFrame(const FramePlan& plan, const Kernel& kernel, ImageSink* sink,
                        const OutputSpec& spec, int band_rows, Progress* progress,
                        TileProfiler* profile, const std::atomic<bool>* cancel,
                        FillPolicy* given_fills) {
  StreamStats stats;
  const int height = plan.frame.height;
  band_rows = std::max(1, std::min(band_rows, height));
  const OutputSpec band_spec{spec.width, band_rows, spec.channels, spec.type};
  Band bands[2] = {Band(band_spec), Band(band_spec)};

  std::mutex mutex;
  std::condition_variable changed;
  bool done = false;
  std::exception_ptr writer_error;

  // The writer: bands in order, each as one scanline write.
  std::thread writer([&] {
    for (int i = 0;; i ^= 1) {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait(lock, [&] { return bands[i].full || done || writer_error; });
      if (!bands[i].full) return;  // done, or an error elsewhere
      const Band& b = bands[i];
      lock.unlock();
      const auto t = Clock::now();
      try {
        if (sink) sink->WriteRows(b.y0, b.y1, b.frame.data());
      } catch (...) {
        std::lock_guard<std::mutex> relock(mutex);
        writer_error = std::current_exception();
        changed.notify_all();
        return;
      }
      lock.lock();
      stats.encode_s += Since(t);
      bands[i].full = false;
      changed.notify_all();
    }
  });

  auto finish = [&] {
    {
      std::lock_guard<std::mutex> lock(mutex);
      done = true;
    }
    changed.notify_all();
    writer.join();
  };

  try {
    FillPolicy own;  // the frame's own, when the caller keeps none across frames
    FillPolicy& fills = given_fills ? *given_fills : own;  // its bytes before, for the stats
    const std::uint64_t streamed_before = fills.streamed_bytes(),
                        plain_before = fills.plain_bytes();
    if (profile) profile->StartFrame();
    int i = 0;
    for (int y0 = 0; y0 < height; y0 += band_rows, i ^= 1) {
      if (cancel && cancel->load(std::memory_order_relaxed)) throw Interrupted();
      const int y1 = std::min(height, y0 + band_rows);
      {
        // Wait until the writer has finished with this buffer.
        const auto t = Clock::now();
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return !bands[i].full || writer_error; });
        if (writer_error) std::rethrow_exception(writer_error);
        stats.wait_s += Since(t);
      }
      PixelBuffer view = bands[i].frame.View();
      view.y_origin = y0;  // the band holds frame rows [y0, y1)
      const auto t = Clock::now();
      stats.counts += RenderRows(plan, kernel, view, y0, y1, progress, profile, &fills);
      stats.render_s += Since(t);
      {
        std::lock_guard<std::mutex> lock(mutex);
        bands[i].y0 = y0, bands[i].y1 = y1, bands[i].full = true;
      }
      changed.notify_all();
    }
    stats.fill_streamed_bytes = fills.streamed_bytes() - streamed_before;
    stats.fill_plain_bytes = fills.plain_bytes() - plain_before;
    // Wait for the last bands to be written.
    {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait(lock, [&] { return (!bands[0].full && !bands[1].full) || writer_error; });
      if (writer_error) std::rethrow_exception(writer_error);
    }
  } catch (...) {
    finish();
    throw;
  }
  finish();
  return stats;
}

}  // namespace ell
