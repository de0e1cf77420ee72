// The `ellipsoids` program: `render` and `info`. Errors print one line on stderr; exit codes
// are 0 ok, 1 failure (bad scene, unwritable output, ...), 2 usage.
#include <pthread.h>
#include <sys/resource.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <exception>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/geometric.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "kernels/trace_tile.h"
#include "src/cli/options.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/profile/tile_profile.h"
#include "src/render/fill_policy.h"
#include "src/render/frame_size.h"
#include "src/render/progress.h"
#include "src/render/render.h"
#include "src/render/stream_frame.h"
#include "src/scene/camera_path.h"
#include "src/scene/scene_json.h"
#include "src/verify/verify.h"

#ifndef ELL_VERSION
#define ELL_VERSION "0.0.0"
#endif

namespace ell {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// Usage errors found after parsing (e.g. an unknown --simd name).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using Clock = std::chrono::steady_clock;

// Set by SIGINT/SIGTERM; the renderer checks it between bands and unwinds, so the sink
// removes its temporary and the target stays as it was. Lock-free: async-signal-safe.
std::atomic<bool> g_cancel{false};
extern "C" void OnSignal(int) { g_cancel.store(true, std::memory_order_relaxed); }

void InstallSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, as shells report it
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

Scene LoadAndWarn(const std::string& path) {
  Scene scene = LoadScene(path);
  for (const std::string& w : scene.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  return scene;
}

// Image size: the command line overrides the scene's "image", which overrides 512x512.
void ImageSize(const Options& o, const Scene& scene, int& width, int& height) {
  const FrameSize size = ResolveFrameSize(o.width, o.height, scene);
  width = size.width, height = size.height;
}

// --threads for the rest of a command: oneTBB's parallelism limited to `threads` (0: every
// core), and the count in force.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads) {
    if (threads > 0)
      limit_ = std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism, threads);
  }
  int threads() const {
    return static_cast<int>(
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  }

 private:
  std::unique_ptr<tbb::global_control> limit_;
};

// oneTBB starts at a process's first parallel call: it loads its allocator and starts its
// worker threads, which a small frame's plan would otherwise wait on. Started on a thread of
// its own as the program begins, that overlaps parsing the command line, loading the scene
// and opening the output; the destructor waits for it.
class StartThreads {
 public:
  StartThreads()
      : thread_([] {
          tbb::parallel_for(0, 2 * tbb::info::default_concurrency(), [](int) {});
        }) {}
  ~StartThreads() { thread_.join(); }

 private:
  std::thread thread_;
};

// What every frame of a render command shares: the options checked once, the thread limit,
// the kernel, and the fill policy kept across the frames (a batch's frames share threads
// and fill timings).
struct RenderContext {
  const Options& o;
  int threads;
  bool batch;  // more than one frame: no per-frame start line or bar
  Kernel kernel{};
  FillPolicy fills{};
};

// One frame: `scene` (its camera that of the frame) to `output` (empty: --no-write),
// the profile to `profile_prefix`. Throws what the plan, the render or the sink throws.
void RenderFrameTo(RenderContext& ctx, const Scene& scene, double load_s,
                   const std::string& output, const std::string& profile_prefix) {
  const Options& o = ctx.o;
  const FrameSize size = ResolveFrameSize(o.width, o.height, scene);
  const int width = size.width, height = size.height;
  const OutputSpec spec = o.no_write ? OutputSpec{width, height, o.alpha ? 4 : 3,
                                            o.want_float ? PixelType::kF32 : PixelType::kU8}
                               : ChooseOutputSpec(output, width, height, o.alpha, o.want_float,
                                                  o.half);
  // The two band buffers the render holds (the default bands are tens of megabytes).
  if (o.band_rows > 0) {
    const int rows = std::min(o.band_rows, height);
    CheckMemoryFits(2 * FrameBytes(OutputSpec{width, rows, spec.channels, spec.type}),
                    "two bands of " + std::to_string(rows) + " rows of " +
                        std::to_string(width) + " pixels");
  }
  const int threads = ctx.threads;
  const Kernel& kernel = ctx.kernel;

  RenderRequest request;
  request.scene = &scene;
  request.plan_options.width = width, request.plan_options.height = height;
  request.plan_options.mode = o.mode;
  request.plan_options.tile_size = o.tile;
  request.plan_options.threads = threads;
  request.plan_options.cull = o.cull;
  request.plan_options.formula = o.formula;
  request.plan_options.rsqrt = o.rsqrt;
  request.kernel = kernel;
  request.fills = &ctx.fills;

  // Creates the temporary now: a bad path fails before rendering.
  std::unique_ptr<ImageSink> sink;
  if (!o.no_write) sink = std::make_unique<ImageSink>(output, spec, o.compression);
  if (!o.quiet && !ctx.batch)
    std::fprintf(stderr, "Rendering %dx%d, %zu ellipsoids, %d threads, target %s\n", width,
                 height, scene.ellipsoids.size(), threads, kernel.name.c_str());
  request.sink = sink.get();
  request.spec = spec;
  request.band_rows = o.band_rows;
  request.profile = !profile_prefix.empty();
  request.cancel = &g_cancel;
  const auto t_frame = Clock::now();
  RenderResult result;
  {
    Progress progress(std::uint64_t(height), std::uint64_t(width) * height,
                      !ctx.batch && (o.progress || (!o.quiet && StderrIsTerminal())));
    request.progress = &progress;
    result = Render(request);
  }
  if (sink) sink->Commit();
  const RenderStats& streamed = result.stats;
  const double plan_s = streamed.plan_s;
  const double frame_s = Seconds(t_frame) - plan_s;  // from the plan's end to the commit
  const FramePlan& plan = *result.plan;
  const TileCounts& counts = streamed.counts;
  const int band_rows = streamed.band_rows;
  std::string path_name = result.path_name;
  // Lit SIMD shading's 1/sqrt (RsqrtMode): which variant runs, and why.
  std::string rsqrt_note;
  if (kernel.family == KernelFamily::kSimd && o.mode == ShadeMode::kLit &&
      o.formula == Formula::kPixel) {
    const double error = kernel.approx_rsqrt_error;
    const bool approx = UseApproxRsqrt(plan.frame, error);
    const bool approx_all = UseApproxRsqrtAll(plan.frame, error);
    path_name += approx ? ", approximate 1/sqrt" : ", refined 1/sqrt";
    char buf[384];
    std::snprintf(buf, sizeof buf,
                  "stats: shading: %s (--rsqrt %s: the target's approximate 1/sqrt errs by up "
                  "to %.3g, the scene tolerates %.3g in 1/|N| and 1/|H| and %.3g in all four)\n",
                  approx_all ? "1/|N|, 1/|H|, 1/|L| and 1/|D| approximate, no Newton steps"
                  : approx   ? "1/|N| and 1/|H| approximate, no Newton step; 1/|L| and 1/|D| "
                               "refined"
                             : "1/|N| and 1/|H| refined by a Newton step",
                  RsqrtModeName(o.rsqrt), error, plan.frame.rsqrt_tolerance,
                  plan.frame.rsqrt_tolerance_all);
    rsqrt_note = buf;
    // One light: how many ellipsoids shade from its dot products (OneLightF).
    if (!plan.frame.one_light_f.empty()) {
      const std::size_t dots = OneLightCount(plan.frame);
      std::snprintf(buf, sizeof buf, "stats: shading: one light, from dot products at %zu of %zu "
                    "ellipsoids%s\n", dots, plan.frame.count(),
                    dots < plan.frame.count() ? " (the rest form L and H: the light too near "
                                                "them or their normal ill-conditioned)"
                                              : "");
      rsqrt_note += buf;
    }
    // The guards for L + V = 0 (FrameConstants::h_bounded).
    rsqrt_note += plan.frame.h_bounded
                      ? "stats: shading: every hit sees each light within 90 degrees of the "
                        "eye: no tests for L + V = 0\n"
                      : "stats: shading: a light may be behind a surface seen from the eye: "
                        "L + V = 0 tested\n";
  }

  if (o.stats) {
    if (ctx.batch) std::fprintf(stderr, "stats: frame %s\n", output.empty() ? scene.source.c_str() : output.c_str());
    const double pixels = double(width) * height;
    std::fprintf(stderr,
                 "stats: load %.2f ms, plan %.2f ms, render %.2f ms (%.1f Mpixel/s, %s, %d "
                 "threads, %zu tiles of %d px, bands of %d rows), encode %.2f ms, render "
                 "waited %.2f ms for the writer, frame %.2f ms end to end\n",
                 load_s * 1e3, plan_s * 1e3, streamed.render_s * 1e3,
                 pixels * 1e-6 / streamed.render_s, path_name.c_str(), threads,
                 plan.tiles.size(), plan.tile_size, band_rows, streamed.encode_s * 1e3,
                 streamed.wait_s * 1e3, frame_s * 1e3);
    std::fprintf(stderr,
                 "stats: plan: constants %.2f ms, screen bounds %.2f ms, occlusion %.2f ms, "
                 "tile lists %.2f ms, sorts %.2f ms\n",
                 plan.timings.constants_ms, plan.timings.bounds_ms, plan.timings.occlusion_ms,
                 plan.timings.lists_ms, plan.timings.sort_ms);
    std::fputs(rsqrt_note.c_str(), stderr);
    if (kernel.family != KernelFamily::kScalarDouble)
      std::fprintf(stderr,
                   "stats: precision: %zu of %zu ellipsoids on the float path (%zu of them "
                   "with the offset normal only), %zu on the double path, and the pixels "
                   "about %zu lights that may sit straight behind a hit (docs/accuracy.md, "
                   "which path an ellipsoid takes)\n",
                   plan.frame.count() - plan.double_path_count, plan.frame.count(),
                   plan.offset_normal_count, plan.double_path_count,
                   plan.double_path_rects.size());
    std::fprintf(stderr,
                 "stats: %s, %.4g ray-ellipsoid tests (%.3g per pixel; brute force %.4g, "
                 "%zu per pixel), %.1f%% of pixels hit\n",
                 plan.culled ? "culled" : "brute force (--no-cull)", double(counts.tests),
                 double(counts.tests) / pixels, plan.BruteForceTests(),
                 scene.ellipsoids.size(), 100.0 * double(counts.hits) / pixels);
    const std::uint64_t fill_bytes = streamed.fill_streamed_bytes + streamed.fill_plain_bytes;
    if (fill_bytes > 0)
      std::fprintf(stderr,
                   "stats: fills: %.1f MB of whole rows, %.0f%% streamed, the rest ordinary "
                   "stores (the faster of the two as timed)\n",
                   double(fill_bytes) * 1e-6,
                   100.0 * double(streamed.fill_streamed_bytes) / double(fill_bytes));
  }
  if (!o.quiet && sink && !ctx.batch) std::fprintf(stderr, "Wrote %s\n", output.c_str());
  if (const TileProfiler* profile = result.profile.get()) {
    const std::string& prefix = profile_prefix;
    WriteTilesCsv(*profile, prefix + ".tiles.csv");
    WriteTrace(*profile, prefix + ".trace.json");
    WriteHeatmap(*profile, prefix + ".heatmap.png");
    std::fputs(FormatSummary(*profile, Summarize(*profile)).c_str(), stderr);
    if (!o.quiet && !ctx.batch)
      std::fprintf(stderr, "Wrote %s.tiles.csv, %s.trace.json, %s.heatmap.png\n",
                   prefix.c_str(), prefix.c_str(), prefix.c_str());
  }
}

// A batch's output name: `pattern` with {stem} (the scene file's name without its
// extension; "stdin" for -) and {frame} (zero-padded to 4 digits, more for 10,000 frames
// or more) replaced.
std::string ExpandPattern(const std::string& pattern, const std::string& scene_path, int frame,
                          int frames) {
  std::string stem = scene_path == "-" ? "stdin" : scene_path;
  if (const std::size_t slash = stem.find_last_of('/'); slash != std::string::npos)
    stem = stem.substr(slash + 1);
  if (const std::size_t dot = stem.find_last_of('.'); dot != std::string::npos && dot > 0)
    stem = stem.substr(0, dot);
  const int digits = std::max<int>(4, int(std::to_string(std::max(0, frames - 1)).size()));
  std::string number = std::to_string(frame);
  number.insert(0, std::size_t(std::max<int>(0, digits - int(number.size()))), '0');
  std::string out;
  for (std::size_t i = 0; i < pattern.size();) {
    if (pattern.compare(i, 6, "{stem}") == 0) {
      out += stem, i += 6;
    } else if (pattern.compare(i, 7, "{frame}") == 0) {
      out += number, i += 7;
    } else {
      out += pattern[i++];
    }
  }
  return out;
}

// `render`: one frame, or a batch (several scenes, --frames N of each scene's camera path)
// in one process. A batch's frame that fails is reported on its own line and leaves no file;
// the others go on, and the exit code is 1 if any failed.
int Render(const Options& o) {
  if (o.output.empty() && !o.no_write) throw UsageError("render: -o OUT is required (or --no-write)");
  if (o.rsqrt == RsqrtMode::kApprox && o.formula != Formula::kPixel)
    throw UsageError("--rsqrt approx goes with --formula pixel only");
  const int frames = std::max(1, o.frames);
  const bool batch = o.scenes.size() > 1 || o.frames > 0;
  // Every frame's output, and its profile prefix, before any work: two frames may not
  // share a file.
  struct Job {
    std::size_t scene;
    int frame;
    std::string output, profile;
  };
  std::vector<Job> jobs;
  std::map<std::string, std::size_t> outputs;
  for (std::size_t i = 0; i < o.scenes.size(); ++i)
    for (int f = 0; f < frames; ++f) {
      Job job{i, f, o.no_write ? "" : ExpandPattern(o.output, o.scenes[i], f, frames),
              o.profile.empty() ? "" : ExpandPattern(o.profile, o.scenes[i], f, frames)};
      for (const std::string* name : {&job.output, &job.profile})
        if (!name->empty() && !outputs.emplace(*name, jobs.size()).second)
          throw UsageError("render: frames " + std::to_string(outputs[*name] + 1) + " and " +
                           std::to_string(jobs.size() + 1) + " would both write '" + *name +
                           "': give -o (and --profile) a pattern with {stem} for several "
                           "scenes and {frame} for --frames");
      jobs.push_back(std::move(job));
    }

  const ThreadLimit limit(o.threads);
  RenderContext ctx{o, limit.threads(), batch};
  try {
    ctx.kernel = SelectKernel(o.simd);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!batch) {
    const auto t_load = Clock::now();
    const Scene scene = LoadAndWarn(o.scenes[0]);
    RenderFrameTo(ctx, scene, Seconds(t_load), jobs[0].output, jobs[0].profile);
    return 0;
  }

  if (!o.quiet)
    std::fprintf(stderr, "Rendering %zu frames (%zu scene%s x %d), %d threads, target %s\n",
                 jobs.size(), o.scenes.size(), o.scenes.size() == 1 ? "" : "s", frames,
                 ctx.threads, ctx.kernel.name.c_str());
  std::size_t failed = 0, written = 0;
  {
    Progress progress(jobs.size(), 0, o.progress || (!o.quiet && StderrIsTerminal()));
    // Runs `f`; an error is the frame's (or the scene's): one line, counted.
    auto attempt = [&](auto&& f) {
      try {
        f();
        return true;
      } catch (const Interrupted&) {
        throw;
      } catch (const SceneError& e) {
        std::fprintf(stderr, "%s\n", e.what());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "ellipsoids: %s\n", e.what());  // names the file
      }
      return false;
    };
    std::optional<Scene> scene;
    double load_s = 0;
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      const Job& job = jobs[j];
      if (g_cancel.load(std::memory_order_relaxed)) throw Interrupted();
      if (job.frame == 0 && !attempt([&] {
            scene.reset();
            const auto t_load = Clock::now();
            scene.emplace(LoadAndWarn(o.scenes[job.scene]));
            load_s = Seconds(t_load);
          })) {
        // A scene that does not load: one line for all of its frames.
        failed += std::size_t(frames), j += std::size_t(frames) - 1;
        progress.Add(std::uint64_t(frames));
        continue;
      }
      if (attempt([&] {
            if (o.frames > 0) scene->camera = CameraAt(*scene, job.frame, frames);
            RenderFrameTo(ctx, *scene, load_s, job.output, job.profile);
          }))
        ++written;
      else
        ++failed;
      progress.Add(1);
    }
  }
  if (!o.quiet)
    std::fprintf(stderr, "%s %zu of %zu frames%s%s\n", o.no_write ? "Rendered" : "Wrote",
                 written, jobs.size(), o.no_write ? "" : " to ", o.no_write ? "" : o.output.c_str());
  return failed > 0 ? kExitFailure : 0;
}

std::string Vec(const glm::dvec3& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "(%g, %g, %g)", v.x, v.y, v.z);
  return buf;
}

std::string IndexList(const Scene& scene, bool (*pred)(const Scene&, std::size_t)) {
  std::string s;
  for (std::size_t i = 0; i < scene.ellipsoids.size(); ++i)
    if (pred(scene, i)) s += (s.empty() ? "" : ", ") + std::to_string(i);
  return s.empty() ? "none" : s;
}

int Info(const Options& o) {
  const Scene scene = LoadAndWarn(o.scene);
  int width, height;
  ImageSize(o, scene, width, height);
  const Ellipsoids& e = scene.ellipsoids;
  std::printf("scene: %s\n", scene.source.c_str());
  std::printf("ellipsoids: %zu\n", e.size());
  if (e.size() > 0) {
    glm::dvec3 lo(INFINITY), hi(-INFINITY);
    for (std::size_t i = 0; i < e.size(); ++i) {
      lo = glm::min(lo, e.Centre(i) - e.Axes(i));
      hi = glm::max(hi, e.Centre(i) + e.Axes(i));
    }
    std::printf("bounding box: %s .. %s\n", Vec(lo).c_str(), Vec(hi).c_str());
  }
  std::printf("cut by the window plane: %s\n", IndexList(scene, &WindowPlaneCuts).c_str());
  std::printf("containing the eye: %s\n", IndexList(scene, &ContainsEye).c_str());
  std::printf("lights: %zu\n", scene.lights.size());
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    const PointLight& l = scene.lights[i];
    std::printf("  [%zu] at %s, ambient %s, diffuse %s, specular %s\n", i,
                Vec(l.position).c_str(), Vec(l.ambient).c_str(), Vec(l.diffuse).c_str(),
                Vec(l.specular).c_str());
  }
  const Camera& c = scene.camera;
  const ViewBasis view = MakeViewBasis(c, width, height);
  std::printf("camera: eye %s, look %s, up %s, window at distance %g, %g x %g\n",
              Vec(c.eye).c_str(), Vec(view.look).c_str(), Vec(c.up).c_str(),
              c.window_distance, view.window_width, view.window_height);
  std::printf("image: %dx%d\n", width, height);
  auto join = [](const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
  };
  std::printf("simd targets compiled: %s\n", join(CompiledTargetNames()).c_str());
  std::printf("simd targets supported here: %s (auto picks %s)\n",
              join(SupportedTargetNames()).c_str(), SelectKernel("auto").name.c_str());
  return 0;
}

// `verify`: the scene by each path against the long-double oracle; exit 1 when any pixel
// falls outside the stated precision.
int Verify(const Options& o) {
  const Scene scene = LoadAndWarn(o.scene);
  int width, height;
  ImageSize(o, scene, width, height);
  std::vector<std::string> paths;
  for (const std::string& p : o.verify_paths) {
    if (p == "all") {
      for (const std::string& q : DefaultVerifyPaths(true)) paths.push_back(q);
    } else {
      paths.push_back(p);
    }
  }
  if (paths.empty()) paths = DefaultVerifyPaths(false);
  const ThreadLimit limit(o.threads);
  const auto t_oracle = Clock::now();
  const OracleImage oracle = TraceOracle(scene, width, height);
  std::printf("verify %s: %dx%d %s, %zu ellipsoids; the long-double oracle took %.0f ms\n",
              scene.source.c_str(), width, height, o.mode == ShadeMode::kLit ? "lit" : "unlit",
              scene.ellipsoids.size(), Seconds(t_oracle) * 1e3);
  PlanOptions po;
  po.mode = o.mode;
  po.tile_size = o.tile;
  po.threads = limit.threads();
  std::vector<PathReport> reports;
  bool holds = true;
  for (const std::string& path : paths) {
    try {
      reports.push_back(VerifyPath(scene, oracle, po, path));
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    holds = holds && reports.back().Holds();
  }
  std::fputs(FormatReports(reports).c_str(), stdout);
  for (const PathReport& r : reports)
    if (!r.Holds())
      std::printf("%s: %lld pixels outside the stated precision, the first at (%d, %d) "
                  "(ellipsoids render --simd %s, then compare that pixel)\n",
                  r.path.c_str(), static_cast<long long>(r.wrong_hit + r.wrong_colour),
                  r.worst_x, r.worst_y, r.path.substr(0, r.path.find(',')).c_str());
  std::printf("%s\n", holds ? "every pixel within the stated precision"
                            : "FAILED: pixels outside the stated precision");
  return holds ? 0 : kExitFailure;
}

// An option taking one of a few names (case-insensitive), stored as the enum value.
template <class E>
void AddEnumOption(CLI::App& app, const std::string& name, E& target,
                   const std::map<std::string, E>& values, const std::string& help) {
  std::vector<std::string> names;
  std::string type;
  for (const auto& [n, v] : values) names.push_back(n), type += (type.empty() ? "" : "|") + n;
  app.add_option_function<std::string>(
         name,
         [&target, values](const std::string& s) {
           std::string lower = s;
           for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
           target = values.at(lower);
         },
         help)
      ->check(CLI::IsMember(names, CLI::ignore_case).description(""))
      ->type_name(type);
}

void AddSizeOptions(CLI::App& cmd, Options& o) {
  cmd.add_option("--width", o.width, "Image width in pixels (overrides the scene's image)")
      ->check(CLI::Range(1, kMaxImageSide));
  cmd.add_option("--height", o.height, "Image height in pixels (overrides the scene's image)")
      ->check(CLI::Range(1, kMaxImageSide));
}

void AddSceneOption(CLI::App& cmd, Options& o) {
  cmd.add_option("scene", o.scene,
                 "Scene file (JSON, class or extended format); - reads it from standard input")
      ->required();
  AddSizeOptions(cmd, o);
}

}  // namespace

// The compiler that built the program, for --version: the kernels' speed depends on it
// (README, "Run the whole test suite").
#define ELL_STRING(x) #x
#define ELL_NUMBER(x) ELL_STRING(x)
#if defined(__clang__)
constexpr const char* kCompiler = "clang " ELL_NUMBER(__clang_major__) "." ELL_NUMBER(
    __clang_minor__) "." ELL_NUMBER(__clang_patchlevel__);
#elif defined(__GNUC__)
constexpr const char* kCompiler = "GCC " __VERSION__;
#else
constexpr const char* kCompiler = "an unknown compiler";
#endif

int Main(int argc, char** argv) {
  const StartThreads start_threads;
  Options o;
  CLI::App app{"ellipsoids: a SIMD, multithreaded ray caster for axis-aligned ellipsoids.\n"
               "Reads a JSON scene (docs/scene-format.md) and writes an image.\n"
               "Every option in detail: docs/usage.md. Exit codes: 0 ok, 1 failure, 2 usage, "
               "130 interrupted (no file is left behind)."};
  app.set_version_flag("--version", std::string("ellipsoids ") + ELL_VERSION + " (built by " +
                                        kCompiler + ")");
  app.require_subcommand(1);

  CLI::App* render = app.add_subcommand("render", "Render a scene to an image file");
  render->add_option("scenes", o.scenes,
                     "Scene files (JSON, class or extended format); - reads one from standard "
                     "input. Several: a batch in one process")
      ->required();
  AddSizeOptions(*render, o);
  render->add_option("-o,--output", o.output,
                     "Output image; the extension picks the format (png, jpg, tif, exr, ppm). "
                     "For a batch a pattern: {stem} is the scene file's name without its "
                     "extension, {frame} the frame number (0000, 0001, ...)")
      ->type_name("OUT");
  render->add_option("--frames", o.frames,
                     "Render N frames along the scene's camera_path (docs/scene-format.md)")
      ->check(CLI::Range(1, 1000000))
      ->type_name("N");
  AddEnumOption<ShadeMode>(*render, "--mode", o.mode,
                           {{"lit", ShadeMode::kLit}, {"unlit", ShadeMode::kUnlit}},
                           "lit (Blinn-Phong, the default) or unlit (diffuse colour)");
  render->add_option("--threads", o.threads, "Worker threads (default: every core)")
      ->check(CLI::Range(1, 1024));
  render->add_option("--tile", o.tile, "Tile edge in pixels (default: from the frame)")
      ->check(CLI::Range(1, 4096));
  render->add_flag("--alpha", o.alpha, "Add a coverage channel (1 on hits, 0 elsewhere)");
  render->add_flag("--float", o.want_float,
                   "Float pixels (tif; exr is always float, other formats 8-bit)");
  render->add_flag("--half", o.half,
                   "exr: 16-bit float channels (half the file and the writing of float)");
  std::string simd_help = "Kernel path: auto (default), scalar, scalar-float or";
  for (const std::string& n : CompiledTargetNames()) simd_help += " " + n;
  render->add_option("--simd", o.simd, simd_help);
  AddEnumOption<Formula>(*render, "--formula", o.formula,
                         {{"pixel", Formula::kPixel},
                          {"lagrange", Formula::kLagrange},
                          {"textbook", Formula::kTextbook}},
                         "The SIMD kernels' quadratic: pixel (default), lagrange or textbook");
  AddEnumOption<RsqrtMode>(*render, "--rsqrt", o.rsqrt,
                           {{"auto", RsqrtMode::kAuto},
                            {"newton", RsqrtMode::kNewton},
                            {"approx", RsqrtMode::kApprox}},
                           "Shading's 1/sqrt: auto (default), newton or approx");
  render->add_flag("!--no-cull", o.cull,
                   "Test every ellipsoid at every pixel (brute force, for comparison)");
  render->add_option("--profile", o.profile,
                     "Per-tile profile: PREFIX.tiles.csv, .trace.json and .heatmap.png (a "
                     "pattern as -o's for a batch)")
      ->type_name("PREFIX");
  render->add_option("--compression", o.compression,
                     "The format's compression (png zip:0..9, default zip:4; tif; exr)");
  render->add_option("--band-rows", o.band_rows,
                     "Rows rendered and written per band (default: about 32 MiB)")
      ->check(CLI::Range(1, kMaxImageSide));
  render->add_flag("--no-write", o.no_write, "Render without writing a file (for timing)");
  render->add_flag("--progress", o.progress,
                   "Draw the progress bar even when stderr is not a terminal");
  render->add_flag("--stats", o.stats,
                   "Print times, the paths taken and the ray tests on stderr");
  render->add_flag("-q,--quiet", o.quiet, "No start line, progress bar or summary");

  CLI::App* info = app.add_subcommand("info", "Validate a scene and summarise it");
  AddSceneOption(*info, o);

  CLI::App* verify = app.add_subcommand(
      "verify",
      "Compare each kernel path's image with a long-double reference (exit 1: a pixel is "
      "outside the stated precision)");
  AddSceneOption(*verify, o);
  AddEnumOption<ShadeMode>(*verify, "--mode", o.mode,
                           {{"lit", ShadeMode::kLit}, {"unlit", ShadeMode::kUnlit}},
                           "lit (default) or unlit");
  verify->add_option("--simd", o.verify_paths,
                     "Paths to check (default: this CPU's targets and scalar-float; all)");
  verify->add_option("--threads", o.threads, "Worker threads (default: every core)")
      ->check(CLI::Range(1, 1024));
  verify->add_option("--tile", o.tile, "Tile edge in pixels (default: from the frame)")
      ->check(CLI::Range(1, 4096));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "ellipsoids: %s (see --help)\n", e.what());
    return kExitUsage;
  }

  try {
    if (render->parsed()) InstallSignalHandlers();
    if (verify->parsed()) return Verify(o);
    return render->parsed() ? Render(o) : Info(o);
  } catch (const Interrupted&) {
    std::fprintf(stderr, "ellipsoids: interrupted; no output written\n");
    return kExitInterrupted;
  } catch (const SceneError& e) {
    std::fprintf(stderr, "%s\n", e.what());  // already "file: path: message"
    return kExitFailure;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "ellipsoids: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ellipsoids: %s\n", e.what());
    return kExitFailure;
  }
}

}  // namespace ell

// The command runs on a thread of its own, not the process's main thread: oneTBB asks each
// thread that first calls it for its stack (pthread_getattr_np), and for the main thread
// glibc finds it by reading the process's memory map, which is long with the shared
// libraries OpenImageIO brings: a small frame's plan would wait on it. The
// thread's stack is as large as a main thread's usually is (8 MiB), or the limit's if that
// is larger and finite.
int main(int argc, char** argv) {
  struct Command {
    int argc;
    char** argv;
    int status = 1;
  } command{argc, argv};
  std::size_t stack = std::size_t(8) << 20;
  rlimit limit{};
  if (getrlimit(RLIMIT_STACK, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
    stack = std::max<std::size_t>(stack, limit.rlim_cur);
  pthread_attr_t attr;
  pthread_t thread;
  if (pthread_attr_init(&attr) != 0 || pthread_attr_setstacksize(&attr, stack) != 0 ||
      pthread_create(&thread, &attr, [](void* p) -> void* {
        auto* c = static_cast<Command*>(p);
        c->status = ell::Main(c->argc, c->argv);
        return nullptr;
      }, &command) != 0)
    return ell::Main(argc, argv);  // no thread to be had: the main thread runs it
  pthread_attr_destroy(&attr);
  pthread_join(thread, nullptr);
  return command.status;
}
