// The Python module `ellipsoids`: the library's interface with numpy arrays.
//
//   import ellipsoids
//   img = ellipsoids.render("scene.json", width=1024, height=768, mode="lit")  # (H, W, 3) uint8
//
// A scene is a file path, an ellipsoids.Scene (loaded once, rendered many times) or a dict
// or list in either file format. Rendering releases the GIL; Ctrl-C stops a frame
// (KeyboardInterrupt, no file written). Errors raise ValueError (a bad scene or option) or
// OSError (a file not read or written) with the program's one-line messages.
#include <chrono>
#include <exception>
#include <optional>
#include <signal.h>
#include <map>
#include <memory>
#include <string>

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "ellipsoids/ellipsoids.h"

namespace py = pybind11;
using namespace ellipsoids;

namespace {

// Scene text of a dict or list (numpy numbers and arrays as their Python values).
std::string Dumps(const py::handle& obj) {
  const py::cpp_function plain([](const py::object& o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    throw py::type_error("scene values must be numbers, lists or dicts, got " +
                         std::string(py::str(py::type::of(o).attr("__name__"))));
  });
  return py::module_::import("json")
      .attr("dumps")(obj, py::arg("default") = plain, py::arg("allow_nan") = false)
      .cast<std::string>();
}

Scene ToScene(const py::handle& obj) {
  if (py::isinstance<Scene>(obj)) return obj.cast<Scene>();
  if (py::isinstance<py::dict>(obj)) return Scene::Parse(Dumps(obj), "<dict>");
  if (py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj))
    return Scene::Parse(Dumps(obj), "<list>");
  // A path: str, bytes or os.PathLike.
  py::object path = py::module_::import("os").attr("fsdecode")(obj);
  return Scene::Load(path.cast<std::string>());
}

py::dict CameraDict(const Camera& c) {
  py::dict d;
  d["eye"] = c.eye, d["lookat"] = c.lookat, d["up"] = c.up;
  d["window_distance"] = c.window_distance;
  if (c.window_width) d["window_width"] = *c.window_width;
  if (c.window_height) d["window_height"] = *c.window_height;
  return d;
}

Camera CameraFromDict(const py::dict& d, Camera c) {
  for (auto [key, value] : d) {
    const std::string k = py::str(key);
    if (k == "eye") c.eye = value.cast<Vec3>();
    else if (k == "lookat") c.lookat = value.cast<Vec3>();
    else if (k == "up") c.up = value.cast<Vec3>();
    else if (k == "window_distance") c.window_distance = value.cast<double>();
    else if (k == "window_width") c.window_width = value.cast<double>();
    else if (k == "window_height") c.window_height = value.cast<double>();
    else throw py::value_error("camera: unknown key '" + k + "'");
  }
  return c;
}

// One renderer per thread count, kept for the module's life: its threads and buffers serve
// every call. Used with the GIL held.
Renderer& RendererFor(int threads) {
  static auto* renderers = new std::map<int, std::unique_ptr<Renderer>>;
  auto& r = (*renderers)[threads];
  if (!r) r = std::make_unique<Renderer>(threads);
  return *r;
}

struct Call {
  RenderOptions options;
  std::atomic<bool> cancel{false};
  py::object progress;             // the caller's callable, or None
  std::exception_ptr progress_error;
};

RenderOptions MakeOptions(Call& call, const py::object& width, const py::object& height,
                          const std::string& mode, const std::string& simd, int tile, bool alpha,
                          bool float_pixels, bool cull, bool profile) {
  RenderOptions& o = call.options;
  if (!width.is_none()) o.width = width.cast<int>();
  if (!height.is_none()) o.height = height.cast<int>();
  if (o.width < 0 || o.height < 0 || (!width.is_none() && o.width == 0) ||
      (!height.is_none() && o.height == 0))
    throw py::value_error("width and height must be positive");
  if (mode == "lit") o.mode = Mode::kLit;
  else if (mode == "unlit") o.mode = Mode::kUnlit;
  else throw py::value_error("mode must be 'lit' or 'unlit', got '" + mode + "'");
  o.simd = simd, o.tile = tile, o.alpha = alpha, o.float_pixels = float_pixels, o.cull = cull;
  o.profile = profile;
  o.cancel = &call.cancel;
  if (!call.progress.is_none())
    o.progress = [&call](std::uint64_t done, std::uint64_t total) {
      py::gil_scoped_acquire gil;
      if (call.progress_error) return;
      try {
        call.progress(done, total);
      } catch (...) {
        call.progress_error = std::current_exception();
        call.cancel = true;
      }
    };
  return o;
}

// Ctrl-C during a render. Python runs its signal handlers on the main thread only, between
// bytecodes, which a render with the GIL released never reaches; so while the main thread
// renders, SIGINT sets the frame's cancel flag instead, and Python's handler is back before
// the call returns.
std::atomic<std::atomic<bool>*> g_sigint_cancel{nullptr};
std::atomic<bool> g_sigint_seen{false};
extern "C" void OnSigint(int) {
  g_sigint_seen.store(true, std::memory_order_relaxed);
  if (std::atomic<bool>* cancel = g_sigint_cancel.load(std::memory_order_relaxed))
    cancel->store(true, std::memory_order_relaxed);
}
unsigned long g_main_thread = 0;  // Python's main thread (PyThread_get_thread_ident)

// Runs `render` with the GIL released; the caller's progress callable's error, if any,
// is raised in its place.
template <class F>
auto WithoutGil(Call& call, F&& render) -> decltype(render()) {
  const bool main_thread = PyThread_get_thread_ident() == g_main_thread;
  struct sigaction python_handler {};
  if (main_thread) {
    struct sigaction ours {};
    ours.sa_handler = OnSigint;
    sigemptyset(&ours.sa_mask);
    g_sigint_seen = false;
    g_sigint_cancel = &call.cancel;
    sigaction(SIGINT, &ours, &python_handler);
  }
  std::exception_ptr error;
  std::optional<decltype(render())> result;
  {
    py::gil_scoped_release release;
    try {
      result.emplace(render());
    } catch (...) {
      error = std::current_exception();
    }
  }
  if (main_thread) {
    sigaction(SIGINT, &python_handler, nullptr);
    g_sigint_cancel = nullptr;
    // A Ctrl-C the render finished before noticing still interrupts the program.
    if (g_sigint_seen && !error) PyErr_SetInterrupt();
  }
  if (call.progress_error) std::rethrow_exception(call.progress_error);
  if (error) std::rethrow_exception(error);
  return std::move(*result);
}

py::dict StatsDict(const Stats& s) {
  py::dict d;
  d["plan_ms"] = s.plan_ms, d["render_ms"] = s.render_ms, d["encode_ms"] = s.encode_ms;
  d["frame_ms"] = s.frame_ms;
  d["width"] = s.width, d["height"] = s.height, d["threads"] = s.threads;
  d["tile_size"] = s.tile_size, d["tile_count"] = s.tile_count;
  d["path"] = s.path;
  d["tests"] = s.tests, d["hits"] = s.hits;
  d["double_path_ellipsoids"] = s.double_path_ellipsoids;
  if (!s.tiles.empty()) {
    const py::ssize_t n = py::ssize_t(s.tiles.size());
    py::array_t<int> x0(n), y0(n), x1(n), y1(n), thread(n);
    py::array_t<double> start_ms(n), ms(n);
    py::array_t<std::uint64_t> candidates(n), tests(n), hits(n);
    for (py::ssize_t i = 0; i < n; ++i) {
      const TileTime& t = s.tiles[std::size_t(i)];
      x0.mutable_at(i) = t.x0, y0.mutable_at(i) = t.y0, x1.mutable_at(i) = t.x1;
      y1.mutable_at(i) = t.y1, thread.mutable_at(i) = t.thread;
      start_ms.mutable_at(i) = t.start_ms, ms.mutable_at(i) = t.ms;
      candidates.mutable_at(i) = t.candidates, tests.mutable_at(i) = t.tests;
      hits.mutable_at(i) = t.hits;
    }
    py::dict tiles;
    tiles["x0"] = x0, tiles["y0"] = y0, tiles["x1"] = x1, tiles["y1"] = y1;
    tiles["thread"] = thread, tiles["start_ms"] = start_ms, tiles["ms"] = ms;
    tiles["candidates"] = candidates, tiles["tests"] = tests, tiles["hits"] = hits;
    d["tiles"] = tiles;
  }
  return d;
}

bool FloatDtype(const py::object& dtype) {
  const py::dtype d = py::dtype::from_args(dtype);
  if (d.is(py::dtype::of<std::uint8_t>()) || d.equal(py::dtype::of<std::uint8_t>())) return false;
  if (d.equal(py::dtype::of<float>())) return true;
  throw py::value_error("dtype must be uint8 or float32, got " + std::string(py::str(dtype)));
}

// The frame of `scene` for the options (a camera_path's frame when `frame` is given).
Scene FrameScene(const py::handle& scene_arg, const py::object& frame, const py::object& frames) {
  Scene scene = ToScene(scene_arg);
  if (!frame.is_none() || !frames.is_none()) {
    if (frame.is_none() || frames.is_none())
      throw py::value_error("frame and frames go together");
    scene.set_camera(scene.CameraAt(frame.cast<int>(), frames.cast<int>()));
  }
  return scene;
}

}  // namespace

PYBIND11_MODULE(ellipsoids, m) {
  m.doc() = "A SIMD, multithreaded ray caster for axis-aligned ellipsoids (docs/python.md).";
  m.attr("__version__") = Version();
  {
    py::object main = py::module_::import("threading").attr("main_thread")();
    g_main_thread = main.attr("ident").cast<unsigned long>();
  }

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      switch (e.kind()) {
        case ErrorKind::kIo: PyErr_SetString(PyExc_OSError, e.what()); break;
        case ErrorKind::kInterrupted: PyErr_SetString(PyExc_KeyboardInterrupt, e.what()); break;
        default: PyErr_SetString(PyExc_ValueError, e.what());
      }
    }
  });

  py::class_<Scene>(m, "Scene",
                    "A validated scene, loaded once: from a path, or a dict or list in either "
                    "file format.")
      .def(py::init([](const py::object& source) { return ToScene(source); }), py::arg("source"))
      .def("__len__", &Scene::size)
      .def_property_readonly("source", &Scene::source)
      .def_property_readonly("warnings", &Scene::warnings)
      .def_property_readonly("camera_keyframes", &Scene::camera_keyframes)
      .def_property(
          "camera", [](const Scene& s) { return CameraDict(s.camera()); },
          [](Scene& s, const py::dict& d) { s.set_camera(CameraFromDict(d, s.camera())); },
          "The camera as a dict (eye, lookat, up, window_distance, window_width, "
          "window_height); set it to move the camera (keys left out keep their values)")
      .def("camera_at",
           [](const Scene& s, int frame, int frames) { return CameraDict(s.CameraAt(frame, frames)); },
           py::arg("frame"), py::arg("frames"),
           "The camera_path's camera at frame `frame` of `frames`")
      .def("__repr__", [](const Scene& s) {
        return "<ellipsoids.Scene '" + s.source() + "', " + std::to_string(s.size()) +
               " ellipsoids>";
      });

  m.def(
      "render",
      [](const py::object& scene_arg, const py::object& width, const py::object& height,
         const std::string& mode, const std::string& simd, int threads, int tile, bool alpha,
         const py::object& dtype, bool cull, const py::object& frame, const py::object& frames,
         bool stats, bool profile, const py::object& progress, const py::object& out) -> py::object {
        const bool float_pixels = FloatDtype(dtype);
        const Scene scene = FrameScene(scene_arg, frame, frames);
        Call call;
        call.progress = progress;
        const RenderOptions& options = MakeOptions(call, width, height, mode, simd, tile, alpha,
                                                   float_pixels, cull, profile);
        const FrameSize size = FrameSizeFor(scene, options);
        const int w = size.width, h = size.height;
        const int channels = alpha ? 4 : 3;
        py::array image;
        if (out.is_none()) {
          image = float_pixels ? py::array(py::array_t<float>({h, w, channels}))
                               : py::array(py::array_t<std::uint8_t>({h, w, channels}));
        } else {
          // The caller's array, reused frame after frame (no fresh pages to fault in).
          image = out.cast<py::array>();
          const bool fits = image.ndim() == 3 && image.shape(0) == h && image.shape(1) == w &&
                            image.shape(2) == channels && image.writeable() &&
                            (image.flags() & py::array::c_style) &&
                            image.dtype().equal(float_pixels ? py::dtype::of<float>()
                                                             : py::dtype::of<std::uint8_t>());
          if (!fits)
            throw py::value_error("out must be a writeable C-contiguous " +
                                  std::string(float_pixels ? "float32" : "uint8") + " array of "
                                  "shape (" + std::to_string(h) + ", " + std::to_string(w) +
                                  ", " + std::to_string(channels) + ")");
        }
        ImageView view{image.mutable_data(), w, h, channels,
                       float_pixels ? PixelType::kF32 : PixelType::kU8, 0};
        Renderer& renderer = RendererFor(threads);
        const Stats s =
            WithoutGil(call, [&] { return renderer.Render(scene, options, view); });
        if (!stats && !profile) return image;
        return py::make_tuple(image, StatsDict(s));
      },
      py::arg("scene"), py::arg("width") = py::none(), py::arg("height") = py::none(),
      py::arg("mode") = "lit", py::arg("simd") = "auto", py::arg("threads") = 0,
      py::arg("tile") = 0, py::arg("alpha") = false, py::arg("dtype") = "uint8",
      py::arg("cull") = true, py::arg("frame") = py::none(), py::arg("frames") = py::none(),
      py::arg("stats") = false, py::arg("profile") = false, py::arg("progress") = py::none(),
      py::arg("out") = py::none(),
      R"(Renders a scene into a numpy array of shape (height, width, 3), or 4 with alpha.

scene: a path, an ellipsoids.Scene, or a dict or list in either file format.
width, height: the image size (default: the scene's "image", else 512).
mode: "lit" (Blinn-Phong) or "unlit". simd: the kernel path ("auto", "scalar", "avx2", ...).
threads: worker threads (0: every core). tile: tile edge in pixels (0: chosen).
alpha: add a coverage channel. dtype: "uint8" or "float32" (linear values).
cull: False renders by brute force. frame, frames: frame `frame` of `frames` along the
scene's camera_path. stats or profile: return (image, stats) instead, stats a dict (with
"tiles", a dict of per-tile arrays, for profile=True). progress: called as
progress(rows_done, rows) about four times a second. out: an array of the frame's shape
and dtype to render into (and return) instead of a new one.)");

  m.def(
      "render_to_file",
      [](const py::object& scene_arg, const py::object& path, const py::object& width,
         const py::object& height, const std::string& mode, const std::string& simd, int threads,
         int tile, bool alpha, bool float_pixels, bool half, const std::string& compression,
         bool cull,
         const py::object& frame, const py::object& frames, bool profile,
         const py::object& progress) {
        const Scene scene = FrameScene(scene_arg, frame, frames);
        const std::string out = py::module_::import("os").attr("fsdecode")(path).cast<std::string>();
        Call call;
        call.progress = progress;
        RenderOptions options = MakeOptions(call, width, height, mode, simd, tile, alpha,
                                            float_pixels, cull, profile);
        options.compression = compression;
        options.half = half;
        Renderer& renderer = RendererFor(threads);
        return StatsDict(
            WithoutGil(call, [&] { return renderer.RenderToFile(scene, options, out); }));
      },
      py::arg("scene"), py::arg("path"), py::arg("width") = py::none(),
      py::arg("height") = py::none(), py::arg("mode") = "lit", py::arg("simd") = "auto",
      py::arg("threads") = 0, py::arg("tile") = 0, py::arg("alpha") = false,
      py::arg("float") = false, py::arg("half") = false, py::arg("compression") = "",
      py::arg("cull") = true,
      py::arg("frame") = py::none(), py::arg("frames") = py::none(), py::arg("profile") = false,
      py::arg("progress") = py::none(),
      "Renders a scene to an image file (the format from the extension; written whole or not "
      "at all) and returns the stats dict. Options as render's; float: float pixels (tif), "
      "compression: the format's (png zip:0..9, tif, exr).");
}
