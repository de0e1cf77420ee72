// One render, request -> result: the interface the CLI, `verify`, the tools, the frame
// benchmarks and the tests share. A request names the frame (a scene to plan, or a plan
// already built), the kernel path (a Kernel value: SelectKernel, SimdKernel), where the
// pixels go and what to record; the result is the plan and path taken, the times and
// counts, and the profile. Nothing of it is process-wide: renders with different requests
// can run side by side.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "kernels/trace_tile.h"
#include "src/base/pixel_buffer.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/profile/tile_profile.h"
#include "src/render/fill_policy.h"
#include "src/render/progress.h"
#include "src/render/stream_frame.h"
#include "src/scene/scene.h"

namespace ell {

struct RenderRequest {
  // The frame: `scene` planned with `plan_options` for the kernel (SetUpFrame: the path
  // decides the double records, the family and the routing), or `plan`, built already for
  // a kernel of the same family (then `plan_options` and `scene` are not read).
  const Scene* scene = nullptr;
  PlanOptions plan_options;
  const FramePlan* plan = nullptr;
  // The kernel path; a null `trace`: the best SIMD target (SimdKernel()).
  Kernel kernel;
  // Where the pixels go: `buffer` (the whole frame at once, y_origin 0) when its data is
  // set; else `sink` (not committed: the caller commits), streamed in bands of `band_rows`
  // rows (0: ChooseBandRows) with `spec`'s layout; else nowhere (rendered, not written).
  PixelBuffer buffer;
  ImageSink* sink = nullptr;
  OutputSpec spec;
  int band_rows = 0;
  bool profile = false;  // record the per-tile profile (RenderResult::profile)
  Progress* progress = nullptr;
  // Set: the render throws Interrupted before its next band (a buffer's render then runs in
  // bands of about 32 MiB, whole tiles).
  const std::atomic<bool>* cancel = nullptr;
  FillPolicy* fills = nullptr;  // the caller's, kept across frames; null: the frame's own
};

// The frame's (StreamStats: render, encode and wait times, counts, fill bytes; a buffer's
// render fills only render_s, counts and the fill bytes), and the plan's.
struct RenderStats : StreamStats {
  double plan_s = 0;  // planning (0 for a request with a plan)
  int band_rows = 0;  // streamed: rows per band
};

struct RenderResult {
  Kernel kernel;
  // The path as --stats and `verify` name it: the kernel, and for SIMD kernels the formula.
  std::string path_name;
  RenderStats stats;
  std::unique_ptr<TileProfiler> profile;  // RenderRequest::profile: finished
  const FramePlan* plan = nullptr;        // the request's, or own_plan
  std::unique_ptr<FramePlan> own_plan;    // the plan this render built from the scene
};

// Renders the request. Throws std::invalid_argument for a request that names no frame, what
// the plan throws for a frame it refuses, and what the sink throws.
RenderResult Render(const RenderRequest& request);

}  // namespace ell
