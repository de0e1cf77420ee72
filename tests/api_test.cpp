// The public interface (include/ellipsoids/ellipsoids.h): its images are the program's, byte
// for byte, on every kernel path; its errors are the program's lines, with a kind.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "ellipsoids/ellipsoids.h"
#include "kernels/trace_tile.h"
#include "tests/test_util.h"

namespace {

namespace fs = std::filesystem;
using ellipsoids::ErrorKind;

std::string Scenes(const std::string& name) { return ell::test::SourceDir() + "/scenes/" + name; }

// Runs the program; its exit code, and its stderr + stdout in `out`.
int Program(const std::string& args, std::string* out = nullptr) {
  const ell::test::RunResult r = ell::test::RunProgram(args);
  if (out) *out = r.out;
  return r.code;
}

std::string Bytes(const std::string& path) { return ell::test::FileBytes(path); }

// An image file's pixels, 8-bit.
std::vector<std::uint8_t> Pixels(const std::string& path, int& w, int& h, int& c) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return {};
  const OIIO::ImageSpec& spec = in->spec();
  w = spec.width, h = spec.height, c = spec.nchannels;
  std::vector<std::uint8_t> px(std::size_t(w) * h * c);
  in->read_image(0, 0, 0, c, OIIO::TypeDesc::UINT8, px.data());
  return px;
}

// Error kind and message of `f`, which must throw ellipsoids::Error.
template <class F>
std::pair<ErrorKind, std::string> Thrown(F&& f) {
  try {
    f();
  } catch (const ellipsoids::Error& e) {
    return {e.kind(), e.what()};
  }
  ADD_FAILURE() << "no ellipsoids::Error thrown";
  return {ErrorKind::kIo, ""};
}

class Api : public ell::test::TempDirTest {};

// Every path this CPU runs, lit and unlit, on scenes that route ellipsoids to the double
// path and cull: the library's pixels are the program's file's.
TEST_F(Api, ImagesAreTheProgramsOnEveryPath) {
  std::vector<std::string> paths = ell::SupportedTargetNames();
  paths.push_back("scalar");
  paths.push_back("scalar-float");
  ellipsoids::Renderer renderer(2);
  for (const std::string scene_name : {"random1000.json", "examples/thin.json", "stiff/huge.json"}) {
    const ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes(scene_name));
    for (const std::string& path : paths)
      for (const char* mode : {"lit", "unlit"}) {
        SCOPED_TRACE(scene_name + " " + path + " " + mode);
        const std::string file = Path("cli.png");
        ASSERT_EQ(Program("render " + Scenes(scene_name) + " -q --width 97 --height 131 --simd " +
                          path + " --mode " + mode + " -o " + file),
                  0);
        int w = 0, h = 0, c = 0;
        const std::vector<std::uint8_t> expected = Pixels(file, w, h, c);
        ASSERT_EQ(w, 97);
        ellipsoids::RenderOptions o;
        o.width = 97, o.height = 131, o.simd = path;
        o.mode = std::string(mode) == "lit" ? ellipsoids::Mode::kLit : ellipsoids::Mode::kUnlit;
        const ellipsoids::Image image = renderer.Render(scene, o);
        EXPECT_TRUE(image.u8 == expected);
        EXPECT_EQ(image.stats.path.substr(0, path.size()), path);
      }
  }
}

// A file written by the library is the program's, byte for byte; a caller's buffer with a
// row stride gets the same pixels.
TEST_F(Api, FilesAndStridedBuffersMatch) {
  const ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes("ellipsoids.json"));
  ellipsoids::Renderer renderer;
  ellipsoids::RenderOptions o;
  o.alpha = true;
  renderer.RenderToFile(scene, o, Path("api.png"));
  ASSERT_EQ(Program("render " + Scenes("ellipsoids.json") + " -q --alpha -o " + Path("cli.png")), 0);
  EXPECT_EQ(Bytes(Path("api.png")), Bytes(Path("cli.png")));

  const ellipsoids::Image packed = renderer.Render(scene, o);
  const int stride = 512 * 4 + 64;
  std::vector<std::uint8_t> strided(std::size_t(stride) * 512, 7);
  renderer.Render(scene, o, {strided.data(), 512, 512, 4, ellipsoids::PixelType::kU8, stride});
  for (int y = 0; y < 512; ++y) {
    ASSERT_TRUE(std::equal(packed.u8.begin() + y * 512 * 4, packed.u8.begin() + (y + 1) * 512 * 4,
                           strided.begin() + std::ptrdiff_t(y) * stride));
    EXPECT_EQ(strided[std::size_t(y) * stride + 512 * 4], 7);  // the padding is left alone
  }
}

// A scene built in code is the file's scene; a bad value gets the loader's message.
TEST_F(Api, ScenesBuiltInCodeAreCheckedAsFilesAre) {
  ellipsoids::SceneDescription d;
  const ell::Scene file = ell::test::Canonical();
  for (std::size_t i = 0; i < file.ellipsoids.size(); ++i) {
    const ell::Material& m = file.ellipsoids.material[i];
    auto v = [](const glm::dvec3& g) { return ellipsoids::Vec3{g.x, g.y, g.z}; };
    d.ellipsoids.push_back({v(file.ellipsoids.Centre(i)), v(file.ellipsoids.Axes(i)),
                            {v(m.ambient), v(m.diffuse), v(m.specular), m.n}});
  }
  ellipsoids::Renderer renderer;
  const ellipsoids::Image built =
      renderer.Render(ellipsoids::Scene::FromDescription(d), ellipsoids::RenderOptions{});
  const ellipsoids::Image loaded =
      renderer.Render(ellipsoids::Scene::Load(Scenes("ellipsoids.json")), {});
  EXPECT_TRUE(built.u8 == loaded.u8);

  d.ellipsoids[1].axes[1] = -0.1;
  const auto [kind, message] = Thrown([&] { ellipsoids::Scene::FromDescription(d, "mine"); });
  EXPECT_EQ(kind, ErrorKind::kScene);
  EXPECT_EQ(message, "mine: ellipsoids[1].b: must be a positive finite number, got -0.1");

  ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes("ellipsoids.json"));
  ellipsoids::Camera camera = scene.camera();
  camera.up = camera.lookat;
  EXPECT_EQ(Thrown([&] { scene.set_camera(camera); }).first, ErrorKind::kScene);
}

// Errors carry the program's one-line messages, and a kind.
TEST_F(Api, ErrorsAreTheProgramsLines) {
  std::string out;
  const std::string bad = Path("bad.json");
  std::ofstream(bad) << R"([{"x": 0, "y": 0, "z": 1, "a": 1, "b": -1, "c": 1,
    "ambient": [0, 0, 0], "diffuse": [0, 0, 0], "specular": [0, 0, 0], "n": 1}])";
  ASSERT_EQ(Program("render " + bad + " -o " + Path("x.png"), &out), 1);
  auto [kind, message] = Thrown([&] { ellipsoids::Scene::Load(bad); });
  EXPECT_EQ(kind, ErrorKind::kScene);
  EXPECT_EQ(message + "\n", out);

  ASSERT_EQ(Program("render " + Path("missing.json") + " -o " + Path("x.png"), &out), 1);
  std::tie(kind, message) = Thrown([&] { ellipsoids::Scene::Load(Path("missing.json")); });
  EXPECT_EQ(kind, ErrorKind::kIo);
  EXPECT_EQ(message + "\n", out);

  const ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes("ellipsoids.json"));
  ellipsoids::Renderer renderer;
  ellipsoids::RenderOptions o;
  o.simd = "no-such-path";
  EXPECT_EQ(Thrown([&] { renderer.Render(scene, o); }).first, ErrorKind::kOptions);
  o = {};
  std::tie(kind, message) =
      Thrown([&] { renderer.RenderToFile(scene, o, Path("no/such/dir/x.png")); });
  EXPECT_EQ(kind, ErrorKind::kIo);
  ASSERT_EQ(Program("render " + Scenes("ellipsoids.json") + " -o " + Path("no/such/dir/x.png"),
                    &out), 1);
  EXPECT_NE(out.find(message), std::string::npos) << out;
  EXPECT_EQ(Thrown([&] { renderer.RenderToFile(scene, o, Path("x.unknown")); }).first,
            ErrorKind::kOptions);
  std::vector<std::uint8_t> small(10 * 10 * 3);
  EXPECT_EQ(Thrown([&] {
              renderer.Render(scene, o, {small.data(), 10, 10, 3, ellipsoids::PixelType::kU8, 0});
            }).first,
            ErrorKind::kOptions);
}

// The progress callback hears the frame's end; a cancelled render throws kInterrupted and
// leaves no file.
TEST_F(Api, ProgressAndCancellation) {
  const ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes("ellipsoids.json"));
  ellipsoids::Renderer renderer;
  ellipsoids::RenderOptions o;
  std::uint64_t last = 0, rows = 0;
  o.progress = [&](std::uint64_t done, std::uint64_t total) { last = done, rows = total; };
  renderer.Render(scene, o);
  EXPECT_EQ(rows, 512u);
  EXPECT_EQ(last, 512u);

  std::atomic<bool> cancel{true};
  o.cancel = &cancel;
  EXPECT_EQ(Thrown([&] { renderer.RenderToFile(scene, o, Path("c.png")); }).first,
            ErrorKind::kInterrupted);
  EXPECT_FALSE(fs::exists(Path("c.png")));
  EXPECT_TRUE(ell::test::Temporaries(Path("c.png")).empty());
  EXPECT_EQ(Thrown([&] { renderer.Render(scene, o); }).first, ErrorKind::kInterrupted);
}

// Stats and the per-tile profile.
TEST_F(Api, StatsAndProfile) {
  const ellipsoids::Scene scene = ellipsoids::Scene::Load(Scenes("random1000.json"));
  ellipsoids::Renderer renderer(1);
  EXPECT_EQ(renderer.threads(), 1);
  ellipsoids::RenderOptions o;
  o.profile = true;
  const ellipsoids::Stats s = renderer.Render(scene, o).stats;
  EXPECT_EQ(s.width, 512);
  EXPECT_EQ(s.threads, 1);
  EXPECT_EQ(std::size_t(s.tile_count), s.tiles.size());
  std::uint64_t tests = 0;
  long long area = 0;
  for (const ellipsoids::TileTime& t : s.tiles) {
    tests += t.tests;
    area += (long long)(t.x1 - t.x0) * (t.y1 - t.y0);
  }
  EXPECT_EQ(area, 512 * 512);
  EXPECT_GT(s.tests, 0u);
  EXPECT_LE(tests, s.tests);  // the double path's tests are the frame's only
  EXPECT_GT(s.hits, 0u);
}

// A camera path's ends are its keyframes; frames between move the camera.
TEST_F(Api, CameraPathEndsAtItsKeyframes) {
  const std::string text = R"({"ellipsoids": [], "camera_path": [
      {"eye": [0, 0, -5], "lookat": [0, 0, 1], "up": [0, -1, 0]},
      {"eye": [1, 2, -4], "lookat": [0, 1, 1]},
      {"eye": [3, 0, -3], "up": [1, 1, 0]}]})";
  const ellipsoids::Scene scene = ellipsoids::Scene::Parse(text);
  EXPECT_EQ(scene.camera_keyframes(), 3u);
  EXPECT_EQ(scene.CameraAt(0, 9).eye, (ellipsoids::Vec3{0, 0, -5}));
  EXPECT_EQ(scene.CameraAt(4, 9).eye, (ellipsoids::Vec3{1, 2, -4}));
  EXPECT_EQ(scene.CameraAt(4, 9).up, (ellipsoids::Vec3{0, -1, 0}));  // absent: the camera's
  EXPECT_EQ(scene.CameraAt(8, 9).eye, (ellipsoids::Vec3{3, 0, -3}));
  EXPECT_EQ(scene.CameraAt(8, 9).lookat, (ellipsoids::Vec3{0, 0, 1}));
  EXPECT_EQ(scene.CameraAt(2, 9).eye, (ellipsoids::Vec3{0.5, 1, -4.5}));
  EXPECT_EQ(scene.CameraAt(0, 1).eye, (ellipsoids::Vec3{0, 0, -5}));
  EXPECT_EQ(Thrown([&] { scene.CameraAt(9, 9); }).first, ErrorKind::kOptions);
  // Between two valid keys, up turns parallel to lookat.
  const ellipsoids::Scene turn = ellipsoids::Scene::Parse(R"({"ellipsoids": [], "camera_path": [
      {"lookat": [0, 0, 1], "up": [1, 0, 1]}, {"lookat": [0, 0, 1], "up": [-1, 0, 1]}]})");
  const auto [kind, message] = Thrown([&] { turn.CameraAt(1, 3); });
  EXPECT_EQ(kind, ErrorKind::kScene);
  EXPECT_EQ(message, "<string>: camera_path, frame 1 of 3: the interpolated up is parallel to lookat");
}

}  // namespace
