// The ellipsoids library: load a scene, render it into your buffer or to an image file.
//
//   ellipsoids::Scene scene = ellipsoids::Scene::Load("scene.json");
//   ellipsoids::RenderOptions options;
//   options.width = 1024, options.height = 768;
//   ellipsoids::Renderer renderer;                  // threads and buffers, kept across frames
//   ellipsoids::Image image = renderer.Render(scene, options);      // pixels in memory
//   renderer.RenderToFile(scene, options, "frame.png");             // or an image file
//
// Every image is the one `ellipsoids render` writes for the same scene and options, byte for
// byte. Errors are thrown as ellipsoids::Error, whose what() is the one line the program
// prints. This header is the whole public interface (docs/library.md states its stability
// rules); nothing under src/ is.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ellipsoids/version.h"

// What the shared library exports (it is built with hidden visibility otherwise).
#define ELLIPSOIDS_API __attribute__((visibility("default")))

namespace ellipsoids {

// The library's version, "MAJOR.MINOR.PATCH" (the one ELLIPSOIDS_VERSION names at build time).
ELLIPSOIDS_API const char* Version();

// What went wrong, for callers that map errors (the Python module: ValueError or OSError).
enum class ErrorKind {
  kScene,        // the scene is invalid: "scene.json: ellipsoids[2].b: must be ..."
  kOptions,      // the options are: an unknown kernel path, a frame too large, ...
  kIo,           // a file could not be read or written
  kInterrupted,  // RenderOptions::cancel was set: nothing was written
};

class ELLIPSOIDS_API Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }

 private:
  ErrorKind kind_;
};

using Vec3 = std::array<double, 3>;

// A scene's parts, with the defaults and rules of docs/scene-format.md.
struct Material {
  Vec3 ambient{}, diffuse{}, specular{};  // reflectances in [0, 1]
  double n = 1;                           // specular exponent, >= 0
};
struct Ellipsoid {
  Vec3 centre{};         // x, y, z
  Vec3 axes{1, 1, 1};    // semi-axes a, b, c along x, y, z: lengths
  Material material;
};
struct Light {
  Vec3 position{0.5, 0.5, -2};
  Vec3 ambient{1, 1, 1}, diffuse{1, 1, 1}, specular{1, 1, 1};  // >= 0
};
struct Camera {
  Vec3 eye{0.5, 0.5, -0.5};
  Vec3 lookat{0, 0, 1};  // a direction, not a target point
  Vec3 up{0, -1, 0};
  double window_distance = 0.5;
  std::optional<double> window_width, window_height;  // absent: from the image's aspect
};

// A scene built in code: what a scene file holds. Absent parts take the file format's
// defaults (one default light, the default camera, a 512 x 512 image).
struct SceneDescription {
  std::vector<Ellipsoid> ellipsoids;
  std::optional<Camera> camera;
  std::optional<std::vector<Light>> lights;
  std::optional<int> width, height;
};

namespace detail { struct SceneData; }

// A validated scene: every value checked as the loader checks a file's (the same messages).
// Copies share the scene's data (cheap); set_camera gives the copy its own camera.
class ELLIPSOIDS_API Scene {
 public:
  // A scene file (class or extended format), or standard input for "-".
  static Scene Load(const std::string& path);
  // Scene text; `source` names it in messages.
  static Scene Parse(std::string_view json, const std::string& source = "<string>");
  // A scene built in code; `source` names it in messages.
  static Scene FromDescription(const SceneDescription& description,
                               const std::string& source = "<scene>");

  std::size_t size() const;  // ellipsoids
  const std::string& source() const;
  // Lines about the scene's unknown keys (what the program prints as warnings).
  const std::vector<std::string>& warnings() const;
  // The scene's "image" size, if it gives one.
  std::optional<int> width() const;
  std::optional<int> height() const;

  Camera camera() const;
  // Replaces the camera (checked as the loader checks "camera"; throws Error kScene).
  void set_camera(const Camera& camera);
  // The extended format's "camera_path" (docs/scene-format.md): its keyframes, and the
  // camera of frame `frame` of `frames` (keyframes spaced evenly over the frames, eye,
  // lookat and up interpolated linearly). Throws Error kOptions for a scene without a path
  // or a frame out of range, kScene when the interpolated camera is invalid (up parallel
  // to lookat).
  std::size_t camera_keyframes() const;
  Camera CameraAt(int frame, int frames) const;

  const detail::SceneData& data() const { return *data_; }

 private:
  explicit Scene(std::shared_ptr<detail::SceneData> data) : data_(std::move(data)) {}
  std::shared_ptr<detail::SceneData> data_;
};

enum class Mode { kLit, kUnlit };

// How a frame is rendered: `ellipsoids render`'s options, with its defaults.
struct RenderOptions {
  int width = 0, height = 0;  // 0: the scene's "image", else 512
  Mode mode = Mode::kLit;
  std::string simd = "auto";  // kernel path: auto, scalar, scalar-float, avx3, avx2, sse4, ...
  int tile = 0;               // tile edge in pixels; 0: chosen from the frame
  bool alpha = false;         // a fourth channel: coverage (1 on hits, 0 elsewhere)
  bool float_pixels = false;  // float32 pixels (files: tif; exr and hdr are always float)
  bool half = false;          // exr files: 16-bit float channels
  bool cull = true;           // false: brute force (every ellipsoid at every pixel)
  std::string compression;    // files: the format's compression (png zip:0..9, tif, exr)
  bool profile = false;       // record the per-tile profile (Stats::tiles)
  // Called from a thread of the renderer's about four times a second while a frame renders,
  // and once at its end: rows done and the frame's rows.
  std::function<void(std::uint64_t rows_done, std::uint64_t rows)> progress;
  // Set from any thread to stop the frame: the render throws Error kInterrupted and writes
  // no file (checked between bands of rows).
  const std::atomic<bool>* cancel = nullptr;
};

// One tile of the profile.
struct TileTime {
  int x0, y0, x1, y1;  // pixels [x0, x1) x [y0, y1)
  int thread;          // the worker that ran it (-1: filled without ray tests)
  double start_ms, ms;  // from the frame's start, and how long it took
  std::uint64_t candidates, tests, hits;
};

struct Stats {
  double plan_ms = 0, render_ms = 0;
  double encode_ms = 0;  // files: time in the image writer (overlapping the render)
  double frame_ms = 0;   // plan, render and write, end to end
  int width = 0, height = 0, threads = 0, tile_size = 0, tile_count = 0;
  std::string path;  // the kernel path taken, as --stats names it
  std::uint64_t tests = 0, hits = 0;  // ray-ellipsoid tests and hits of the float kernels
  std::size_t double_path_ellipsoids = 0;  // routed to the double-precision path
  std::vector<TileTime> tiles;             // RenderOptions::profile: one per tile
};

enum class PixelType { kU8, kF32 };

// Where a frame's pixels go: interleaved channels (RGB or RGBA), rows top to bottom,
// `row_stride` bytes apart (0: packed).
struct ImageView {
  void* data = nullptr;
  int width = 0, height = 0, channels = 3;
  PixelType type = PixelType::kU8;
  std::ptrdiff_t row_stride = 0;
};

// The frame's size for these options: theirs, else the scene's "image", else 512 x 512.
// Throws Error kOptions beyond the largest frame.
struct FrameSize {
  int width, height;
};
ELLIPSOIDS_API FrameSize FrameSizeFor(const Scene& scene, const RenderOptions& options);

// A frame the renderer allocated.
struct Image {
  int width = 0, height = 0, channels = 3;
  PixelType type = PixelType::kU8;
  std::vector<std::uint8_t> u8;  // type kU8: width * height * channels
  std::vector<float> f32;        // type kF32
  Stats stats;
};

// Renders frames. It owns its worker threads (at most `threads`; 0: every core) and the
// buffers it reuses from frame to frame; one Renderer renders one frame at a time (calls
// from several threads take turns), and several may run side by side.
class ELLIPSOIDS_API Renderer {
 public:
  explicit Renderer(int threads = 0);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int threads() const;

  // Into the caller's buffer, whose size must be the frame's (the options', else the
  // scene's) and whose type and channels must match options.float_pixels and alpha.
  Stats Render(const Scene& scene, const RenderOptions& options, const ImageView& out);
  // Into a new image.
  Image Render(const Scene& scene, const RenderOptions& options);
  // To an image file, the format from its extension; written to a temporary beside it and
  // renamed onto it when whole, so a failure leaves nothing.
  Stats RenderToFile(const Scene& scene, const RenderOptions& options, const std::string& path);

  struct State;  // the implementation's

 private:
  std::unique_ptr<State> state_;
};

}  // namespace ellipsoids
