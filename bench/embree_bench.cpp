// The same scenes, camera, tiles and visibility rule rendered with Embree 3 (user geometry:
// AABB bounds, an intersection callback applying the contract's rule, 16-ray packets through
// rtcIntersect16, the same oneTBB tiles), against this renderer. Render-only in the timed
// loop; our plan and Embree's BVH build are timed once and reported as counters.
// Shading of Embree's hits is the scalar float path (scalar::StorePixel<float>): the lit
// ratio therefore includes SIMD against scalar shading; the unlit ratio is intersection
// and stores alone. Built only when Debian's libembree-dev is installed.
#include <benchmark/benchmark.h>

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "bench/bench_util.h"
#include "kernels/scalar.h"
#include "src/image/image_sink.h"
#include "src/render/render.h"

namespace ell::bench {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

struct Geometry {
  const Scene* scene;
  const FrameConstants* frame;
};

void Bounds(const RTCBoundsFunctionArguments* args) {
  const auto* g = static_cast<const Geometry*>(args->geometryUserPtr);
  const Ellipsoids& e = g->scene->ellipsoids;
  const unsigned i = args->primID;
  RTCBounds* b = args->bounds_o;
  const glm::dvec3 &c = e.Centre(i), &a = e.Axes(i);
  b->lower_x = float(c.x - a.x), b->upper_x = float(c.x + a.x);
  b->lower_y = float(c.y - a.y), b->upper_y = float(c.y + a.y);
  b->lower_z = float(c.z - a.z), b->upper_z = float(c.z + a.z);
}

// the contract's visibility with the scalar float path's root: smallest t >= 1 (tnear = 1 keeps
// Embree from visiting boxes before the window), equal t to the lower index.
void Intersect(const RTCIntersectFunctionNArguments* args) {
  const auto* g = static_cast<const Geometry*>(args->geometryUserPtr);
  const unsigned N = args->N, id = args->primID;
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, N);
  const scalar::Vec3<float> inv = scalar::InvAxes<float>(*g->frame, id);
  const scalar::Vec3<float> o = scalar::OPrime<float>(*g->frame, id);
  const float c = float(g->frame->c[id]);
  for (unsigned i = 0; i < N; ++i) {
    if (!args->valid[i]) continue;
    const scalar::Vec3<float> dir(RTCRayN_dir_x(ray, N, i), RTCRayN_dir_y(ray, N, i),
                                  RTCRayN_dir_z(ray, N, i));
    const float t = scalar::VisibleRoot(dir * inv, o, c);
    float& t_far = RTCRayN_tfar(ray, N, i);
    const bool have = RTCHitN_geomID(hit, N, i) != RTC_INVALID_GEOMETRY_ID;
    if (t < t_far || (have && t == t_far && id < RTCHitN_primID(hit, N, i))) {
      t_far = t;
      RTCHitN_primID(hit, N, i) = id;
      RTCHitN_geomID(hit, N, i) = args->geomID;
    }
  }
}

struct EmbreeScene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::unique_ptr<Geometry> geometry;
  double build_ms = 0;
  ~EmbreeScene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

std::unique_ptr<EmbreeScene> Build(const Scene& s, const FramePlan& plan) {
  auto e = std::make_unique<EmbreeScene>();
  e->device = rtcNewDevice(nullptr);
  e->geometry = std::make_unique<Geometry>(Geometry{&s, &plan.frame});
  const auto t = Clock::now();
  e->scene = rtcNewScene(e->device);
  RTCGeometry geom = rtcNewGeometry(e->device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(geom, unsigned(s.ellipsoids.size()));
  rtcSetGeometryUserData(geom, e->geometry.get());
  rtcSetGeometryBoundsFunction(geom, Bounds, nullptr);
  rtcSetGeometryIntersectFunction(geom, Intersect);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(e->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(e->scene);
  e->build_ms = Ms(t);
  return e;
}

void RenderEmbree(const FramePlan& plan, RTCScene scene, const PixelBuffer& out) {
  const FrameConstants& f = plan.frame;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, plan.tiles.size(), 1), [&](const auto& r) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      const Tile tile = plan.tiles[k];
      for (int y = tile.y0; y < tile.y1; ++y)
        for (int x = tile.x0; x < tile.x1; x += 16) {
          for (int i = 0; i < 16; ++i) {
            const bool on = x + i < tile.x1;
            valid[i] = on ? -1 : 0;
            const auto d = scalar::PixelDirection<float>(f, on ? x + i : x, y);
            rh.ray.org_x[i] = float(f.eye.x), rh.ray.org_y[i] = float(f.eye.y);
            rh.ray.org_z[i] = float(f.eye.z);
            rh.ray.dir_x[i] = d.x, rh.ray.dir_y[i] = d.y, rh.ray.dir_z[i] = d.z;
            rh.ray.tnear[i] = 1.0f;
            rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
            rh.ray.mask[i] = ~0u, rh.ray.time[i] = 0, rh.ray.flags[i] = 0;
            rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcIntersect16(valid, scene, &context, &rh);
          for (int i = 0; i < 16 && x + i < tile.x1; ++i) {
            scalar::RayHit<float> hit;
            if (rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID)
              hit = {rh.ray.tfar[i], std::int32_t(rh.hit.primID[i])};
            const scalar::Vec3<float> d(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]);
            scalar::StorePixel(f, out, x + i, y, d, hit);
          }
        }
    }
  });
}

struct Case {
  std::string name;
  std::size_t count;  // 0: the canonical scene
  SceneFamily family = SceneFamily::kUniform;
};

const Scene& SceneFor(const Case& c) {
  static std::map<std::pair<SceneFamily, std::size_t>, std::unique_ptr<Scene>> scenes;
  auto& s = scenes[{c.family, c.count}];
  if (!s) s = std::make_unique<Scene>(c.count ? WorkloadScene(c.family, 1, c.count) : Canonical());
  return *s;
}

constexpr int kSize = 4096;

void BM_Ours(benchmark::State& state, const Case& c, ShadeMode mode, int threads) {
  const Scene& s = SceneFor(c);
  const Kernel kernel = SelectKernel("auto");
  tbb::task_arena arena(threads);
  const auto t = Clock::now();
  FramePlan plan;
  arena.execute([&] { plan = Plan(s, kSize, kSize, mode, threads); });
  const double plan_ms = Ms(t);
  Framebuffer& frame = TouchedFrame(kSize, kSize);
  TileCounts counts;
  for (auto _ : state) {
    arena.execute([&] { counts = RenderPlan(plan, kernel, frame.View()).stats.counts; });
    benchmark::ClobberMemory();
  }
  state.counters["plan_ms"] = plan_ms;
  state.counters["tests_per_px"] = double(counts.tests) / (double(kSize) * kSize);
  state.SetLabel(kernel.name);
}

void BM_Embree(benchmark::State& state, const Case& c, ShadeMode mode, int threads) {
  const Scene& s = SceneFor(c);
  tbb::task_arena arena(threads);
  PlanOptions po;
  po.width = po.height = kSize, po.mode = mode, po.tile_size = 32, po.cull = false;
  FramePlan plan;  // camera, constants and tiles only: brute-force lists are not used
  std::unique_ptr<EmbreeScene> e;
  arena.execute([&] {
    plan = BuildFramePlan(s, po);
    e = Build(s, plan);
  });
  Framebuffer& frame = TouchedFrame(kSize, kSize);
  for (auto _ : state) {
    arena.execute([&] { RenderEmbree(plan, e->scene, frame.View()); });
    benchmark::ClobberMemory();
  }
  state.counters["build_ms"] = e->build_ms;
  // Same image? Pixels more than 1 LSB from our renderer's (expected: a handful, at
  // silhouettes and depth ties where float decisions may differ).
  Framebuffer ours(OutputSpec{kSize, kSize, 3, PixelType::kU8});
  arena.execute([&] {
    RenderPlan(Plan(s, kSize, kSize, mode, threads), SelectKernel("auto"), ours.View());
  });
  const auto* a = static_cast<const std::uint8_t*>(frame.data());
  const auto* b = static_cast<const std::uint8_t*>(ours.data());
  std::int64_t off = 0;
  for (std::size_t p = 0; p < frame.bytes(); p += 3) {
    bool differs = false;
    for (int k = 0; k < 3; ++k) differs |= std::abs(int(a[p + k]) - int(b[p + k])) > 1;
    off += differs;
  }
  state.counters["pixels_off"] = double(off);
  state.SetLabel("embree3");
}

}  // namespace
}  // namespace ell::bench

int main(int argc, char** argv) {
  using namespace ell::bench;
  benchmark::Initialize(&argc, argv);
  using ell::SceneFamily;
  const Case cases[] = {{"canonical", 0},
                        {"random10", 10},
                        {"random1000", 1000},
                        {"random100000", 100000},
                        {"random1000000", 1000000},
                        {"deep100", 100, SceneFamily::kDeepOverlap},
                        {"deep1000", 1000, SceneFamily::kDeepOverlap},
                        {"deep10000", 10000, SceneFamily::kDeepOverlap},
                        {"needles10000", 10000, SceneFamily::kNeedles},
                        {"clustered100000", 100000, SceneFamily::kClustered}};
  for (const Case& c : cases)
    for (ell::ShadeMode mode : {ell::ShadeMode::kLit, ell::ShadeMode::kUnlit})
      for (int threads : {1, 2}) {
        const std::string suffix = c.name + "/" + (mode == ell::ShadeMode::kLit ? "lit" : "unlit") +
                                   "/threads:" + std::to_string(threads);
        for (bool embree : {false, true}) {
          auto* b = embree ? benchmark::RegisterBenchmark(("BM_Embree/" + suffix).c_str(), BM_Embree, c, mode, threads)
                           : benchmark::RegisterBenchmark(("BM_Ours/" + suffix).c_str(), BM_Ours, c, mode, threads);
          b->UseRealTime()->Unit(benchmark::kMillisecond);
        }
      }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
