// The same scenes, camera, tiles and visibility rule rendered with Embree 3 as a performance
// engineer would write the application: user geometry with AABB bounds, a 16-wide SIMD
// intersection callback applying the contract's rule (Highway over the packet's lanes),
// 16-ray packets through rtcIntersect16 over the same 32 px oneTBB tiles, and Blinn-Phong of
// the packet's hits in SIMD too (gathers of each lane's ellipsoid, pow as exp(n log x)).
// The file is compiled for AVX-512 (-march=skylake-avx512), Highway's static target AVX3. Render-only in the timed loop; our plan and Embree's BVH build are timed once and
// reported as counters. Built only when Debian's libembree-dev is installed.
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

#include "hwy/highway.h"
#include "hwy/contrib/math/math-inl.h"

#include "bench/bench_util.h"
#include "kernels/scalar.h"
#include "src/image/image_sink.h"
#include "src/render/render.h"

namespace ell::bench {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

namespace hn = hwy::HWY_NAMESPACE;
using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;
using VF = hn::Vec<DF>;

// Per ellipsoid, what the callback and the shading read, as float arrays (part of the build).
struct Records {
  std::vector<float> ox, oy, oz, ix, iy, iz, c, n;
  std::vector<float> ambient[3], diffuse[3], specular[3];  // ambient: times the lights' sum
  explicit Records(const FrameConstants& f) {
    const std::size_t count = f.count();
    for (auto* v : {&ox, &oy, &oz, &ix, &iy, &iz, &c, &n}) v->resize(count);
    for (int k = 0; k < 3; ++k) ambient[k].resize(count), diffuse[k].resize(count), specular[k].resize(count);
    glm::dvec3 ambient_light(0.0);
    for (const LightRecord& l : f.lights) ambient_light += l.ambient;
    for (std::size_t i = 0; i < count; ++i) {
      ox[i] = float(f.ox[i]), oy[i] = float(f.oy[i]), oz[i] = float(f.oz[i]);
      ix[i] = float(f.ix[i]), iy[i] = float(f.iy[i]), iz[i] = float(f.iz[i]);
      c[i] = float(f.c[i]), n[i] = float(f.material[i].n);
      for (int k = 0; k < 3; ++k) {
        ambient[k][i] = float(f.material[i].ambient[k] * ambient_light[k]);
        diffuse[k][i] = float(f.material[i].diffuse[k]);
        specular[k][i] = float(f.material[i].specular[k]);
      }
    }
  }
};

struct Geometry {
  const Scene* scene;
  const FrameConstants* frame;
  const Records* records;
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

// The contract's visibility with the scalar float path's root, a vector of rays at a time:
// smallest t >= 1 (tnear = 1 keeps Embree from visiting boxes before the window), equal t to
// the lower index.
void Intersect(const RTCIntersectFunctionNArguments* args) {
  const auto* g = static_cast<const Geometry*>(args->geometryUserPtr);
  const Records& r = *g->records;
  const unsigned N = args->N, id = args->primID;
  auto* ray = reinterpret_cast<float*>(RTCRayHitN_RayN(args->rayhit, N));
  auto* hit = reinterpret_cast<std::uint32_t*>(RTCRayHitN_HitN(args->rayhit, N));
  const DF d;
  const DI di;
  const DU du;
  const std::size_t lanes = hn::Lanes(d);
  const VF ix = hn::Set(d, r.ix[id]), iy = hn::Set(d, r.iy[id]), iz = hn::Set(d, r.iz[id]);
  const VF ox = hn::Set(d, r.ox[id]), oy = hn::Set(d, r.oy[id]), oz = hn::Set(d, r.oz[id]);
  const VF c = hn::Set(d, r.c[id]), one = hn::Set(d, 1.0f), zero = hn::Zero(d);
  const VF inf = hn::Set(d, std::numeric_limits<float>::infinity());
  const auto vid = hn::Set(du, id), invalid = hn::Set(du, RTC_INVALID_GEOMETRY_ID);
  const auto geom = hn::Set(du, args->geomID);
  for (std::size_t i = 0; i + lanes <= N; i += lanes) {
    const auto valid = hn::RebindMask(d, hn::Ne(hn::LoadU(di, args->valid + i), hn::Zero(di)));
    const VF dx = hn::Mul(hn::LoadU(d, ray + 4 * N + i), ix);
    const VF dy = hn::Mul(hn::LoadU(d, ray + 5 * N + i), iy);
    const VF dz = hn::Mul(hn::LoadU(d, ray + 6 * N + i), iz);
    const VF a = hn::MulAdd(dx, dx, hn::MulAdd(dy, dy, hn::Mul(dz, dz)));
    const VF b = hn::MulAdd(dx, ox, hn::MulAdd(dy, oy, hn::Mul(dz, oz)));
    const VF cx = hn::NegMulAdd(dz, oy, hn::Mul(dy, oz));
    const VF cy = hn::NegMulAdd(dx, oz, hn::Mul(dz, ox));
    const VF cz = hn::NegMulAdd(dy, ox, hn::Mul(dx, oy));
    const VF disc = hn::Sub(a, hn::MulAdd(cx, cx, hn::MulAdd(cy, cy, hn::Mul(cz, cz))));
    const auto may = hn::And(valid, hn::Ge(disc, zero));
    if (hn::AllFalse(d, may)) continue;
    const VF q = hn::Neg(hn::Add(b, hn::CopySign(hn::Sqrt(hn::Max(disc, zero)), b)));
    const VF r0 = hn::Div(q, a), r1 = hn::Div(c, q);
    const VF t_near = hn::Min(r0, r1), t_far = hn::Max(r0, r1);
    const VF t = hn::IfThenElse(hn::Ge(t_near, one), t_near,
                                hn::IfThenElse(hn::Ge(t_far, one), t_far, inf));
    const VF tfar = hn::LoadU(d, ray + 8 * N + i);
    const auto prim = hn::LoadU(du, hit + 5 * N + i);
    const auto have = hn::Ne(hn::LoadU(du, hit + 6 * N + i), invalid);
    const auto tie = hn::And(hn::And(hn::Eq(t, tfar), hn::Lt(t, inf)),
                             hn::RebindMask(d, hn::And(have, hn::Lt(vid, prim))));
    const auto better = hn::And(may, hn::Or(hn::Lt(t, tfar), tie));
    if (hn::AllFalse(d, better)) continue;
    const auto better_u = hn::RebindMask(du, better);
    hn::StoreU(hn::IfThenElse(better, t, tfar), d, ray + 8 * N + i);
    hn::StoreU(hn::IfThenElse(better_u, vid, prim), du, hit + 5 * N + i);
    hn::StoreU(hn::IfThenElse(better_u, geom, hn::LoadU(du, hit + 6 * N + i)), du, hit + 6 * N + i);
  }
}

struct EmbreeScene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::unique_ptr<Records> records;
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
  const auto t = Clock::now();
  e->records = std::make_unique<Records>(plan.frame);
  e->geometry = std::make_unique<Geometry>(Geometry{&s, &plan.frame, e->records.get()});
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

// Blinn-Phong of a vector of rays' hits (docs/contract.md "Colour"), into rgb.
void ShadeLanes(const FrameConstants& f, const Records& r, hn::Vec<DI> id, VF t, VF dx, VF dy,
                VF dz, VF rgb[3]) {
  const DF d;
  const VF zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  const auto gather = [&](const std::vector<float>& v) { return hn::GatherIndex(d, v.data(), id); };
  const VF ix = gather(r.ix), iy = gather(r.iy), iz = gather(r.iz);
  // Normal (o' + t d') / A, towards the eye; V = -D / |D|.
  VF nx = hn::Mul(hn::MulAdd(t, hn::Mul(dx, ix), gather(r.ox)), ix);
  VF ny = hn::Mul(hn::MulAdd(t, hn::Mul(dy, iy), gather(r.oy)), iy);
  VF nz = hn::Mul(hn::MulAdd(t, hn::Mul(dz, iz), gather(r.oz)), iz);
  const auto normalize = [&](VF& x, VF& y, VF& z) {
    const VF inv = hn::Div(one, hn::Sqrt(hn::MulAdd(x, x, hn::MulAdd(y, y, hn::Mul(z, z)))));
    x = hn::Mul(x, inv), y = hn::Mul(y, inv), z = hn::Mul(z, inv);
  };
  normalize(nx, ny, nz);
  VF vx = hn::Neg(dx), vy = hn::Neg(dy), vz = hn::Neg(dz);
  normalize(vx, vy, vz);
  const auto facing = hn::Lt(hn::MulAdd(nx, vx, hn::MulAdd(ny, vy, hn::Mul(nz, vz))), zero);
  nx = hn::IfThenElse(facing, hn::Neg(nx), nx), ny = hn::IfThenElse(facing, hn::Neg(ny), ny);
  nz = hn::IfThenElse(facing, hn::Neg(nz), nz);
  const VF sx = hn::MulAdd(t, dx, hn::Set(d, float(f.eye.x)));
  const VF sy = hn::MulAdd(t, dy, hn::Set(d, float(f.eye.y)));
  const VF sz = hn::MulAdd(t, dz, hn::Set(d, float(f.eye.z)));
  const VF n = gather(r.n);
  const auto n_zero = hn::Eq(n, zero);
  VF kd[3], ks[3];
  for (int k = 0; k < 3; ++k)
    rgb[k] = gather(r.ambient[k]), kd[k] = gather(r.diffuse[k]), ks[k] = gather(r.specular[k]);
  for (const LightRecord& l : f.lights) {
    VF lx = hn::Sub(hn::Set(d, float(l.position.x)), sx);
    VF ly = hn::Sub(hn::Set(d, float(l.position.y)), sy);
    VF lz = hn::Sub(hn::Set(d, float(l.position.z)), sz);
    normalize(lx, ly, lz);
    const VF n_dot_l = hn::Max(zero, hn::MulAdd(nx, lx, hn::MulAdd(ny, ly, hn::Mul(nz, lz))));
    VF hx = hn::Add(lx, vx), hy = hn::Add(ly, vy), hz = hn::Add(lz, vz);
    const auto h_zero = hn::Eq(hn::MulAdd(hx, hx, hn::MulAdd(hy, hy, hn::Mul(hz, hz))), zero);
    normalize(hx, hy, hz);
    const VF n_dot_h = hn::Max(zero, hn::MulAdd(nx, hx, hn::MulAdd(ny, hy, hn::Mul(nz, hz))));
    // pow(x, n) = exp(n log x): 0 at x = 0 (log is -inf), 1 at n = 0; no term where L + V = 0.
    VF spec = hn::IfThenElse(n_zero, one, hwy::HWY_NAMESPACE::Exp(d, hn::Mul(n, hwy::HWY_NAMESPACE::Log(d, n_dot_h))));
    spec = hn::IfThenZeroElse(h_zero, hn::IfThenZeroElse(hn::And(hn::Not(n_zero), hn::Eq(n_dot_h, zero)), spec));
    for (int k = 0; k < 3; ++k) {
      rgb[k] = hn::MulAdd(hn::Mul(kd[k], hn::Set(d, float(l.diffuse[k]))), n_dot_l, rgb[k]);
      rgb[k] = hn::MulAdd(hn::Mul(ks[k], hn::Set(d, float(l.specular[k]))), spec, rgb[k]);
    }
  }
  for (int k = 0; k < 3; ++k) rgb[k] = hn::Min(hn::Max(rgb[k], zero), one);
}

void RenderEmbree(const FramePlan& plan, const Records& records, RTCScene scene,
                  const PixelBuffer& out) {
  const FrameConstants& f = plan.frame;
  const bool lit = f.mode == ShadeMode::kLit;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, plan.tiles.size(), 1), [&](const auto& r) {
    const DF d;
    const DI di;
    const std::size_t lanes = hn::Lanes(d);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    alignas(64) float rgb_out[3][16];
    const glm::vec3 step(f.dir_dx);
    for (int i = 0; i < 16; ++i) {
      rh.ray.org_x[i] = float(f.eye.x), rh.ray.org_y[i] = float(f.eye.y);
      rh.ray.org_z[i] = float(f.eye.z);
      rh.ray.mask[i] = ~0u, rh.ray.time[i] = 0, rh.ray.flags[i] = 0;
    }
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      const Tile tile = plan.tiles[k];
      for (int y = tile.y0; y < tile.y1; ++y)
        for (int x = tile.x0; x < tile.x1; x += 16) {
          const glm::vec3 first(scalar::PixelDirection<double>(f, x, y));
          for (std::size_t i = 0; i < 16; i += lanes) {
            const VF lane = hn::Add(hn::Iota(d, float(i)), hn::Zero(d));
            hn::Store(hn::MulAdd(lane, hn::Set(d, step.x), hn::Set(d, first.x)), d, rh.ray.dir_x + i);
            hn::Store(hn::MulAdd(lane, hn::Set(d, step.y), hn::Set(d, first.y)), d, rh.ray.dir_y + i);
            hn::Store(hn::MulAdd(lane, hn::Set(d, step.z), hn::Set(d, first.z)), d, rh.ray.dir_z + i);
            const auto on = hn::Lt(hn::Add(hn::Iota(di, int(i)), hn::Set(di, x)), hn::Set(di, tile.x1));
            hn::Store(hn::VecFromMask(di, on), di, valid + i);
            hn::Store(hn::Set(d, 1.0f), d, rh.ray.tnear + i);
            hn::Store(hn::Set(d, std::numeric_limits<float>::infinity()), d, rh.ray.tfar + i);
            hn::Store(hn::Set(hn::RebindToUnsigned<DF>(), RTC_INVALID_GEOMETRY_ID),
                      hn::RebindToUnsigned<DF>(), rh.hit.geomID + i);
          }
          rtcIntersect16(valid, scene, &context, &rh);
          if (lit) {
            for (std::size_t i = 0; i < 16; i += lanes) {
              const auto have = hn::Ne(hn::Load(hn::RebindToUnsigned<DF>(), rh.hit.geomID + i),
                                       hn::Set(hn::RebindToUnsigned<DF>(), RTC_INVALID_GEOMETRY_ID));
              const auto id = hn::IfThenElseZero(hn::RebindMask(di, have),
                                                 hn::BitCast(di, hn::Load(hn::RebindToUnsigned<DF>(), rh.hit.primID + i)));
              VF rgb[3];
              ShadeLanes(f, records, id, hn::IfThenElse(hn::RebindMask(d, have), hn::Load(d, rh.ray.tfar + i), hn::Set(d, 1.0f)),
                         hn::Load(d, rh.ray.dir_x + i), hn::Load(d, rh.ray.dir_y + i),
                         hn::Load(d, rh.ray.dir_z + i), rgb);
              for (int c = 0; c < 3; ++c) hn::Store(hn::IfThenElseZero(hn::RebindMask(d, have), rgb[c]), d, rgb_out[c] + i);
            }
          }
          std::uint8_t* row = static_cast<std::uint8_t*>(out.data) +
                              (y - out.y_origin) * out.row_stride + std::ptrdiff_t(x) * out.channels;
          for (int i = 0; i < 16 && x + i < tile.x1; ++i) {
            std::uint8_t* p = row + i * out.channels;
            if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
              p[0] = p[1] = p[2] = 0;
            } else if (lit) {
              for (int c = 0; c < 3; ++c) p[c] = QuantizeUnorm8(rgb_out[c][i]);
            } else {
              const auto& u = f.material[rh.hit.primID[i]].unlit8;
              p[0] = u[0], p[1] = u[1], p[2] = u[2];
            }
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
    arena.execute([&] { RenderEmbree(plan, *e->records, e->scene, frame.View()); });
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
