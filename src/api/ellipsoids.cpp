// The public interface (include/ellipsoids/ellipsoids.h) over the renderer's own: scenes are
// ell::Scene, a render is one ell::Render request, errors are mapped to ErrorKind with the
// program's messages.
#include "ellipsoids/ellipsoids.h"

#include <chrono>
#include <exception>
#include <mutex>
#include <new>
#include <utility>

#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include "src/image/image_sink.h"
#include "src/render/fill_policy.h"
#include "src/render/frame_size.h"
#include "src/render/progress.h"
#include "src/render/render.h"
#include "src/scene/camera_path.h"
#include "src/scene/scene_json.h"

namespace ellipsoids {

namespace detail {
struct SceneData {
  ell::Scene scene;
};
}  // namespace detail

namespace {

using nlohmann::json;

// Runs `f`, rethrowing the renderer's errors as Error with the same messages.
template <class F>
auto Translated(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const ell::SceneReadError& e) {
    throw Error(ErrorKind::kIo, e.what());
  } catch (const ell::SceneError& e) {
    throw Error(ErrorKind::kScene, e.what());
  } catch (const ell::Interrupted&) {
    throw Error(ErrorKind::kInterrupted, "interrupted; no output written");
  } catch (const ell::ImageError& e) {
    throw Error(ErrorKind::kIo, e.what());  // the image writer's
  } catch (const std::logic_error& e) {
    // An unknown or unsupported kernel path, a frame whose tile lists would be too long.
    throw Error(ErrorKind::kOptions, e.what());
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ErrorKind::kIo, e.what());
  }
}

json ToJson(const Vec3& v) { return json::array({v[0], v[1], v[2]}); }
Vec3 FromGlm(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

json CameraJson(const Camera& c) {
  json j = {{"eye", ToJson(c.eye)},
            {"lookat", ToJson(c.lookat)},
            {"up", ToJson(c.up)},
            {"window_distance", c.window_distance}};
  if (c.window_width) j["window_width"] = *c.window_width;
  if (c.window_height) j["window_height"] = *c.window_height;
  return j;
}

Camera FromInternal(const ell::Camera& c) {
  return {FromGlm(c.eye), FromGlm(c.lookat), FromGlm(c.up), c.window_distance, c.window_width,
          c.window_height};
}

// A size the options give (0: none).
std::optional<int> Given(int v) { return v != 0 ? std::optional<int>(v) : std::nullopt; }

}  // namespace

const char* Version() { return ELLIPSOIDS_VERSION; }

Scene Scene::Load(const std::string& path) {
  return Translated(
      [&] { return Scene(std::make_shared<detail::SceneData>(detail::SceneData{ell::LoadScene(path)})); });
}

Scene Scene::Parse(std::string_view text, const std::string& source) {
  return Translated([&] {
    return Scene(std::make_shared<detail::SceneData>(detail::SceneData{ell::ParseScene(text, source)}));
  });
}

Scene Scene::FromDescription(const SceneDescription& d, const std::string& source) {
  // As a JSON value through the loader's reader: every check and message is the file's.
  json list = json::array();
  for (const Ellipsoid& e : d.ellipsoids)
    list.push_back({{"x", e.centre[0]}, {"y", e.centre[1]}, {"z", e.centre[2]},
                    {"a", e.axes[0]}, {"b", e.axes[1]}, {"c", e.axes[2]},
                    {"ambient", ToJson(e.material.ambient)},
                    {"diffuse", ToJson(e.material.diffuse)},
                    {"specular", ToJson(e.material.specular)},
                    {"n", e.material.n}});
  json root = {{"ellipsoids", std::move(list)}};
  if (d.camera) root["camera"] = CameraJson(*d.camera);
  if (d.lights) {
    json lights = json::array();
    for (const Light& l : *d.lights)
      lights.push_back({{"x", l.position[0]}, {"y", l.position[1]}, {"z", l.position[2]},
                        {"ambient", ToJson(l.ambient)},
                        {"diffuse", ToJson(l.diffuse)},
                        {"specular", ToJson(l.specular)}});
    root["lights"] = std::move(lights);
  }
  if (d.width || d.height) {
    json image = json::object();
    if (d.width) image["width"] = *d.width;
    if (d.height) image["height"] = *d.height;
    root["image"] = std::move(image);
  }
  return Translated([&] {
    return Scene(std::make_shared<detail::SceneData>(detail::SceneData{ell::ReadSceneJson(root, source)}));
  });
}

std::size_t Scene::size() const { return data_->scene.ellipsoids.size(); }
const std::string& Scene::source() const { return data_->scene.source; }
const std::vector<std::string>& Scene::warnings() const { return data_->scene.warnings; }
std::optional<int> Scene::width() const { return data_->scene.width; }
std::optional<int> Scene::height() const { return data_->scene.height; }
Camera Scene::camera() const { return FromInternal(data_->scene.camera); }
std::size_t Scene::camera_keyframes() const { return data_->scene.camera_path.size(); }

void Scene::set_camera(const Camera& camera) {
  // Checked by the loader's reader, as a scene of no ellipsoids with this camera.
  const ell::Camera checked = Translated([&] {
    return ell::ReadSceneJson(json{{"ellipsoids", json::array()}, {"camera", CameraJson(camera)}},
                              data_->scene.source)
        .camera;
  });
  if (data_.use_count() > 1) data_ = std::make_shared<detail::SceneData>(*data_);  // copy on write
  data_->scene.camera = checked;
}

Camera Scene::CameraAt(int frame, int frames) const {
  return Translated([&] { return FromInternal(ell::CameraAt(data_->scene, frame, frames)); });
}

struct Renderer::State {
  explicit State(int threads)
      : arena(threads > 0 ? threads : tbb::task_arena::automatic) {}
  tbb::task_arena arena;
  ell::FillPolicy fills;  // kept across frames, as the program's batch keeps its own
  std::mutex mutex;       // one frame at a time
};

Renderer::Renderer(int threads) : state_(std::make_unique<State>(threads)) {
  state_->arena.initialize();
}
Renderer::~Renderer() = default;
int Renderer::threads() const { return state_->arena.max_concurrency(); }

namespace {

// One frame: into `buffer` when its data is set, else to `path`.
Stats RenderOne(Renderer::State& state, int threads, const Scene& scene,
                const RenderOptions& o, ell::PixelBuffer buffer, int buffer_width,
                int buffer_height, const std::string* path) {
  return Translated([&] {
    const ell::Scene& s = scene.data().scene;
    const auto t_frame = std::chrono::steady_clock::now();
    const FrameSize size = FrameSizeFor(scene, o);
    ell::OutputSpec spec{size.width, size.height, o.alpha ? 4 : 3,
                         o.float_pixels ? ell::PixelType::kF32 : ell::PixelType::kU8};
    if (path) {
      try {
        spec = ell::ChooseOutputSpec(*path, size.width, size.height, o.alpha, o.float_pixels,
                                     o.half);
      } catch (const ell::ImageError& e) {
        throw Error(ErrorKind::kOptions, e.what());
      }
    } else if (buffer_width != size.width || buffer_height != size.height ||
               buffer.channels != spec.channels || buffer.type != spec.type) {
      throw Error(ErrorKind::kOptions,
                  "the image buffer is " + std::to_string(buffer_width) + "x" +
                      std::to_string(buffer_height) + " with " + std::to_string(buffer.channels) +
                      (buffer.type == ell::PixelType::kF32 ? " float" : " 8-bit") +
                      " channels; the frame is " + std::to_string(size.width) + "x" +
                      std::to_string(size.height) + " with " + std::to_string(spec.channels) +
                      (spec.type == ell::PixelType::kF32 ? " float" : " 8-bit") + " channels");
    }
    ell::RenderRequest request;
    request.scene = &s;
    request.plan_options.width = size.width, request.plan_options.height = size.height;
    request.plan_options.mode = o.mode == Mode::kLit ? ell::ShadeMode::kLit : ell::ShadeMode::kUnlit;
    request.plan_options.tile_size = o.tile;
    request.plan_options.threads = threads;
    request.plan_options.cull = o.cull;
    request.kernel = ell::SelectKernel(o.simd);  // std::invalid_argument: kOptions
    request.profile = o.profile;
    request.cancel = o.cancel;
    request.fills = &state.fills;
    std::unique_ptr<ell::ImageSink> sink;
    if (path) {
      sink = std::make_unique<ell::ImageSink>(*path, spec, o.compression);
      request.sink = sink.get();
      request.spec = spec;
    } else {
      request.buffer = buffer;
    }
    ell::RenderResult result;
    {
      ell::Progress progress(std::uint64_t(size.height), std::uint64_t(size.width) * size.height,
                             false, o.progress);
      request.progress = &progress;
      state.arena.execute([&] { result = ell::Render(request); });
    }
    if (sink) sink->Commit();
    Stats st;
    const ell::RenderStats& rs = result.stats;
    const ell::FramePlan& plan = *result.plan;
    st.plan_ms = rs.plan_s * 1e3;
    st.render_ms = rs.render_s * 1e3;
    st.encode_ms = rs.encode_s * 1e3;
    st.frame_ms =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_frame).count() * 1e3;
    st.width = size.width, st.height = size.height;
    st.threads = threads;
    st.tile_size = plan.tile_size;
    st.tile_count = int(plan.tiles.size());
    st.path = result.path_name;
    st.tests = rs.counts.tests, st.hits = rs.counts.hits;
    st.double_path_ellipsoids = plan.double_path_count;
    if (const ell::TileProfiler* p = result.profile.get()) {
      st.tiles.reserve(p->records().size());
      for (const ell::TileRecord& t : p->records())
        st.tiles.push_back({t.x0, t.y0, t.x1, t.y1, t.thread, double(t.start_ns) * 1e-6, t.ms(),
                            t.candidates, t.tests, t.hits});
    }
    return st;
  });
}

ell::PixelBuffer View(const ImageView& v) {
  ell::PixelBuffer b;
  b.data = v.data;
  b.type = v.type == PixelType::kF32 ? ell::PixelType::kF32 : ell::PixelType::kU8;
  b.channels = v.channels;
  const std::ptrdiff_t element = v.type == PixelType::kF32 ? 4 : 1;
  const std::ptrdiff_t packed = std::ptrdiff_t(v.width) * v.channels;
  b.row_stride = v.row_stride != 0 ? v.row_stride / element : packed;
  if (v.row_stride % element != 0 || b.row_stride < packed)
    throw Error(ErrorKind::kOptions, "the image buffer's row stride (" +
                                         std::to_string(v.row_stride) +
                                         " bytes) is not a whole number of its elements, at "
                                         "least a row of pixels");
  b.non_temporal = std::size_t(b.row_stride) * std::size_t(v.height) * std::size_t(element) >=
                   ell::kNonTemporalBytes;
  return b;
}

}  // namespace

Stats Renderer::Render(const Scene& scene, const RenderOptions& options, const ImageView& out) {
  if (!out.data) throw Error(ErrorKind::kOptions, "the image buffer is null");
  const ell::PixelBuffer buffer = View(out);
  std::lock_guard<std::mutex> lock(state_->mutex);
  return RenderOne(*state_, threads(), scene, options, buffer, out.width, out.height, nullptr);
}

FrameSize FrameSizeFor(const Scene& scene, const RenderOptions& options) {
  try {
    const ell::FrameSize size =
        ell::ResolveFrameSize(Given(options.width), Given(options.height), scene.data().scene);
    return {size.width, size.height};
  } catch (const ell::ImageError& e) {
    throw Error(ErrorKind::kOptions, e.what());
  }
}

Image Renderer::Render(const Scene& scene, const RenderOptions& options) {
  const FrameSize size = FrameSizeFor(scene, options);
  Image image;
  image.width = size.width, image.height = size.height;
  image.channels = options.alpha ? 4 : 3;
  image.type = options.float_pixels ? PixelType::kF32 : PixelType::kU8;
  const std::size_t elements = std::size_t(size.width) * size.height * image.channels;
  try {
    ell::CheckMemoryFits(elements * (options.float_pixels ? 4 : 1), "the image");
  } catch (const ell::ImageError& e) {
    throw Error(ErrorKind::kOptions, e.what());
  }
  ImageView view{nullptr, size.width, size.height, image.channels, image.type, 0};
  if (options.float_pixels) {
    image.f32.resize(elements);
    view.data = image.f32.data();
  } else {
    image.u8.resize(elements);
    view.data = image.u8.data();
  }
  image.stats = Render(scene, options, view);
  return image;
}

Stats Renderer::RenderToFile(const Scene& scene, const RenderOptions& options,
                             const std::string& path) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return RenderOne(*state_, threads(), scene, options, {}, 0, 0, &path);
}

}  // namespace ellipsoids
