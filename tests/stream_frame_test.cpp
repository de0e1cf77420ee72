// Streamed output (src/render/stream_frame.h): the same pixels as the whole-frame path for
// every band height and format, and Ctrl-C leaves no file behind.
#include "src/render/stream_frame.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "src/scene/random_scene.h"
#include "tests/test_util.h"

namespace ell {
namespace {

namespace fs = std::filesystem;

class StreamFrameTest : public test::TempDirTest {};

std::vector<float> ReadBack(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  EXPECT_TRUE(in) << path;
  if (!in) return {};
  const auto& spec = in->spec();
  std::vector<float> px(std::size_t(spec.width) * spec.height * spec.nchannels);
  EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()));
  return px;
}

Scene Mixed() {
  Scene s = RandomScene(21, 80, {0.02, 0.2});
  s.ellipsoids.Add({0.5, 0.5, 0.0}, {0.2, 0.1, 0.2}, Material{{0.1, 0.1, 0.1}, {1, 0, 0}, {0.5, 0.5, 0.5}, 3});
  return s;
}

// Whole frame (RenderFrame + Write) against streamed bands of 1, 7, a tile and the default
// height, for png, tif and exr, with and without alpha.
TEST_F(StreamFrameTest, StreamedEqualsWholeFrameForEveryBandHeight) {
  const Scene scene = Mixed();
  for (const char* ext : {"png", "tif", "exr"}) {
    for (bool alpha : {false, true}) {
      const std::string whole = Path(std::string("whole.") + ext);
      const OutputSpec spec = ChooseOutputSpec(whole, 150, 101, alpha, false);
      PlanOptions po;
      po.width = 150, po.height = 101;
      const FramePlan plan = BuildFramePlan(scene, po);
      const Kernel kernel = SelectKernel("auto");
      {
        Framebuffer frame(spec);
        RenderFrame(plan, kernel, frame.View(), nullptr);
        ImageSink sink(whole, spec);
        sink.Write(frame);
      }
      const std::vector<float> want = ReadBack(whole);
      for (int band : {1, 7, plan.tile_size, ChooseBandRows(spec, plan.tile_size), 1000}) {
        const std::string path = Path("band" + std::to_string(band) + "." + ext);
        {
          ImageSink sink(path, spec);
          StreamFrame(plan, kernel, &sink, spec, band, nullptr, nullptr, nullptr);
          sink.Commit();
        }
        EXPECT_TRUE(test::Temporaries(path).empty());
        ASSERT_EQ(ReadBack(path), want) << ext << " alpha " << alpha << " band " << band;
      }
    }
  }
}

TEST_F(StreamFrameTest, CancelThrowsAndTheSinkLeavesNothing) {
  const std::string path = Path("c.png");
  { std::ofstream(path) << "previous"; }
  const OutputSpec spec = ChooseOutputSpec(path, 64, 64, false, false);
  const FramePlan plan = BuildFramePlan(test::Canonical(), PlanOptions{});
  std::atomic<bool> cancel{true};
  {
    ImageSink sink(path, spec);
    EXPECT_THROW(StreamFrame(plan, SelectKernel("auto"), &sink, spec, 8, nullptr,
                             nullptr, &cancel),
                 Interrupted);
  }
  EXPECT_TRUE(test::Temporaries(path).empty());
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(s, "previous");
}

// Ctrl-C on the real program mid-frame: exit 130, the old target untouched, no temporary.
TEST_F(StreamFrameTest, SigintLeavesTheTargetUntouchedAndNoTemporary) {
  const std::string out = Path("big.png");
  { std::ofstream(out) << "previous"; }
  const std::string scene = test::SourceDir() + "/scenes/ellipsoids.json";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // A frame that takes seconds (16384^2 PNG): plenty of time to be interrupted.
    execl(ELL_BINARY, ELL_BINARY, "render", scene.c_str(), "-o", out.c_str(), "--width",
          "16384", "--height", "16384", "--quiet", "--threads", "1", (char*)nullptr);
    _exit(127);
  }
  // Wait until the temporary exists (the frame has started), then interrupt.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (test::Temporaries(out).empty() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_FALSE(test::Temporaries(out).empty()) << "the render never started";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_TRUE(test::Temporaries(out).empty());
  std::ifstream in(out);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(s, "previous");
}

}  // namespace
}  // namespace ell
