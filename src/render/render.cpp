#include "src/render/render.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <utility>

#include "src/render/frame_setup.h"
#include "src/render/render_frame.h"
#include "src/render/stream_frame.h"

namespace ell {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace

RenderResult Render(const RenderRequest& request) {
  RenderResult r;
  r.kernel = request.kernel.trace ? request.kernel : SimdKernel();
  if (request.plan) {
    r.plan = request.plan;
    r.path_name = PathName(r.kernel, r.plan->frame.formula);
  } else {
    if (!request.scene) throw std::invalid_argument("a render needs a scene or a plan");
    const auto t_plan = Clock::now();
    FrameSetup setup = SetUpFrame(*request.scene, request.plan_options, r.kernel);
    r.stats.plan_s = Since(t_plan);
    r.path_name = std::move(setup.path_name);
    r.own_plan = std::make_unique<FramePlan>(std::move(setup.plan));
    r.plan = r.own_plan.get();
  }
  const FramePlan& plan = *r.plan;
  if (request.profile) r.profile = std::make_unique<TileProfiler>(plan, r.kernel.name);

  if (request.buffer.data) {
    const auto t = Clock::now();
    FillPolicy own;
    FillPolicy& fills = request.fills ? *request.fills : own;
    const std::uint64_t streamed = fills.streamed_bytes(), plain = fills.plain_bytes();
    if (!request.cancel) {
      r.stats.counts = RenderFrame(plan, r.kernel, request.buffer, request.progress,
                                   r.profile.get(), &fills);
    } else {
      // In bands of whole tiles, the cancel flag read before each (the same pixels).
      const OutputSpec spec{plan.frame.width, plan.frame.height, request.buffer.channels,
                            request.buffer.type};
      const int ts = plan.tile_size;
      const int rows = (ChooseBandRows(spec, ts) + ts - 1) / ts * ts;
      if (r.profile) r.profile->StartFrame();
      for (int y0 = 0; y0 < plan.frame.height; y0 += rows) {
        if (request.cancel->load(std::memory_order_relaxed)) throw Interrupted();
        r.stats.counts += RenderRows(plan, r.kernel, request.buffer, y0,
                                     std::min(plan.frame.height, y0 + rows), request.progress,
                                     r.profile.get(), &fills);
      }
    }
    r.stats.render_s = Since(t);
    r.stats.fill_streamed_bytes = fills.streamed_bytes() - streamed;
    r.stats.fill_plain_bytes = fills.plain_bytes() - plain;
  } else {
    // Bands: a whole number of tiles with a profiler (a tile is one record).
    int band_rows = request.band_rows > 0 ? request.band_rows
                                          : ChooseBandRows(request.spec, plan.tile_size);
    if (request.profile)
      band_rows = (band_rows + plan.tile_size - 1) / plan.tile_size * plan.tile_size;
    static_cast<StreamStats&>(r.stats) =
        StreamFrame(plan, r.kernel, request.sink, request.spec, band_rows, request.progress,
                    r.profile.get(), request.cancel, request.fills);
    r.stats.band_rows = band_rows;
  }
  if (r.profile) r.profile->Finish();
  return r;
}

}  // namespace ell
