// Helpers shared by the tests: scenes from inline JSON and frames rendered in memory.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "kernels/trace_tile.h"
#include "src/image/image_sink.h"
#include "src/plan/frame_plan.h"
#include "src/render/frame_setup.h"
#include "src/render/render.h"
#include "src/render/render_frame.h"
#include "src/scene/scene_json.h"

namespace ell::test {

inline std::string SourceDir() { return ELL_SOURCE_DIR; }

struct RunResult {
  int code;
  std::string out;  // stdout and stderr together
};

// Runs the program under test (ELL_BINARY) with `args`, words of a shell command line.
inline RunResult RunProgram(const std::string& args) {
  const std::string cmd = std::string(ELL_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// A file's whole contents.
inline std::string FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A fixture with a fresh directory per test, removed afterwards.
class TempDirTest : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("ell_" + std::to_string(::getpid()) + "_" +
            testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() + "_" +
            testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// The temporaries a render to `target` left beside it (ImageSink: target + ".XXXXXX.tmp").
inline std::vector<std::string> Temporaries(const std::string& target) {
  namespace fs = std::filesystem;
  const fs::path t(target);
  const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  const std::string prefix = t.filename().string() + ".";
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= prefix.size() + 4 && name.rfind(prefix, 0) == 0 &&
        name.compare(name.size() - 4, 4, ".tmp") == 0)
      found.push_back(entry.path().string());
  }
  return found;
}

inline Scene Canonical() { return LoadScene(SourceDir() + "/scenes/ellipsoids.json"); }

// The canonical scene in front of a wide ellipsoid, whose covered tiles make long runs
// (KernelJobEnd), cut where the canonical ellipsoids cover others.
inline Scene CanonicalBeforeAWideOne() {
  Scene s = Canonical();
  s.ellipsoids.Add({0.5, 0.5, 0.8}, {1.1, 0.7, 0.1}, s.ellipsoids.material[1]);
  s.source += " (and a wide one behind)";
  return s;
}

// The canonical scene with its one light straight behind the middle ellipsoid, on the middle
// pixel's ray at odd frame sizes: L + V = 0 there (contract: no specular term), and the plan
// cannot bound |H| (FrameConstants::h_bounded false).
inline Scene CanonicalLitFromBehind() {
  Scene s = Canonical();
  s.lights = {PointLight{{0.5, 0.5, 2.0}, glm::dvec3(0.2), glm::dvec3(1.0), glm::dvec3(1.0)}};
  s.source += " (the light behind the middle one)";
  return s;
}

// One class-format ellipsoid element.
inline std::string Element(double x, double y, double z, double a, double b, double c,
                           const std::string& diffuse = "[0.5,0.5,0.5]", double n = 5) {
  return "{\"x\":" + std::to_string(x) + ",\"y\":" + std::to_string(y) +
         ",\"z\":" + std::to_string(z) + ",\"a\":" + std::to_string(a) +
         ",\"b\":" + std::to_string(b) + ",\"c\":" + std::to_string(c) +
         ",\"ambient\":[0.1,0.1,0.1],\"diffuse\":" + diffuse +
         ",\"specular\":[0.3,0.3,0.3],\"n\":" + std::to_string(n) + "}";
}

// The plan's number of scene ellipsoid `scene_index` (a culled plan numbers them in tile
// order: src/plan/float_records.h CandidateBounds).
inline std::size_t RecordOf(const FramePlan& plan, std::size_t scene_index) {
  for (std::size_t k = 0; k < plan.frame.bounds.size(); ++k)
    if (plan.frame.bounds[k].index == scene_index) return k;
  ADD_FAILURE() << "scene ellipsoid " << scene_index << " has no record";
  return 0;
}

struct RenderSettings {
  int width = 64, height = 64;
  ShadeMode mode = ShadeMode::kLit;
  int tile = 0;
  bool alpha = false;
  PixelType type = PixelType::kU8;
  std::string simd = "auto";  // what `render` runs by default
  bool non_temporal = false;  // clear backgrounds as frames beyond kNonTemporalBytes do
  std::uint8_t prefill = 0;   // the buffer's bytes before the frame: every one is written
  RsqrtMode rsqrt = RsqrtMode::kAuto;
  FillPolicy* fills = nullptr;  // how long fills are written; null: the frame's own
};

// Renders in memory as the CLI does (Render, with the kernel and plan it chooses). Returns
// the pixels as bytes.
inline std::vector<std::uint8_t> Render8(const Scene& scene, const RenderSettings& s) {
  PlanOptions po;
  po.width = s.width, po.height = s.height, po.mode = s.mode, po.tile_size = s.tile;
  po.rsqrt = s.rsqrt;
  OutputSpec spec{s.width, s.height, s.alpha ? 4 : 3, PixelType::kU8};
  Framebuffer frame(spec);
  RenderRequest request;
  request.scene = &scene;
  request.plan_options = po;
  request.kernel = SelectKernel(s.simd);
  request.buffer = frame.View();
  request.buffer.non_temporal = s.non_temporal;
  request.fills = s.fills;
  std::memset(request.buffer.data, s.prefill, frame.bytes());
  Render(request);
  const auto* p = static_cast<const std::uint8_t*>(frame.data());
  return std::vector<std::uint8_t>(p, p + frame.bytes());
}

}  // namespace ell::test
