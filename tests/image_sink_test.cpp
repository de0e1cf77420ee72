#include "src/image/image_sink.h"

#include <gtest/gtest.h>

#include <Imath/half.h>
#include <OpenImageIO/imageio.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "tests/test_util.h"

namespace ell {
namespace {

namespace fs = std::filesystem;

class ImageSinkTest : public test::TempDirTest {};

// A small frame with a recognisable pattern.
Framebuffer Pattern(const OutputSpec& spec) {
  Framebuffer f(spec);
  PixelBuffer v = f.View();
  for (int y = 0; y < spec.height; ++y)
    for (int x = 0; x < spec.width; ++x)
      for (int c = 0; c < spec.channels; ++c) {
        const std::size_t at = std::size_t(y) * v.row_stride + x * spec.channels + c;
        const int level = (x * 16 + y * 8 + c * 64) % 256;
        if (spec.type == PixelType::kU8)
          static_cast<std::uint8_t*>(v.data)[at] = std::uint8_t(level);
        else
          static_cast<float*>(v.data)[at] = level / 255.0f;
      }
  return f;
}

TEST_F(ImageSinkTest, EveryFormatWritesAndReadsBack) {
  struct Case {
    const char* name;
    bool alpha, want_float;
    PixelType type;
    bool lossless;
  };
  for (const Case& c : {Case{"a.png", true, false, PixelType::kU8, true},
                        Case{"a.tif", true, false, PixelType::kU8, true},
                        Case{"f.tif", false, true, PixelType::kF32, true},
                        Case{"a.exr", true, false, PixelType::kF32, true},
                        Case{"a.ppm", false, false, PixelType::kU8, true},
                        Case{"a.jpg", false, false, PixelType::kU8, false}}) {
    const OutputSpec spec = ChooseOutputSpec(Path(c.name), 16, 8, c.alpha, c.want_float);
    EXPECT_EQ(spec.type, c.type) << c.name;
    EXPECT_EQ(spec.channels, c.alpha ? 4 : 3) << c.name;
    const Framebuffer frame = Pattern(spec);
    {
      ImageSink sink(Path(c.name), spec);
      EXPECT_TRUE(fs::exists(sink.temp_path()));
      sink.Write(frame);
    }
    EXPECT_TRUE(test::Temporaries(Path(c.name)).empty()) << c.name;
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // read the straight alpha back as is
    auto in = OIIO::ImageInput::open(Path(c.name), &config);
    ASSERT_TRUE(in) << c.name << ": " << OIIO::geterror();
    EXPECT_EQ(in->spec().width, 16);
    EXPECT_EQ(in->spec().height, 8);
    EXPECT_EQ(in->spec().nchannels, spec.channels);
    if (c.lossless) {
      std::vector<float> got(16 * 8 * spec.channels);
      ASSERT_TRUE(in->read_image(0, 0, 0, spec.channels, OIIO::TypeDesc::FLOAT, got.data()));
      const Framebuffer want = Pattern(OutputSpec{16, 8, spec.channels, PixelType::kF32});
      const float* w = static_cast<const float*>(want.data());
      for (std::size_t k = 0; k < got.size(); ++k)
        ASSERT_NEAR(got[k], w[k], 1e-6) << c.name << " element " << k;
    }
  }
}

TEST_F(ImageSinkTest, UnknownExtensionIsRefusedUpFront) {
  try {
    ChooseOutputSpec(Path("out.xyz"), 4, 4, false, false);
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown image format '.xyz'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ChooseOutputSpec(Path("noext"), 4, 4, false, false), ImageError);
}

TEST_F(ImageSinkTest, FormatsThatCannotHoldTheRequestAreRefused) {
  EXPECT_THROW(ChooseOutputSpec(Path("a.jpg"), 4, 4, true, false), ImageError);
  EXPECT_THROW(ChooseOutputSpec(Path("a.ppm"), 4, 4, true, false), ImageError);
  EXPECT_THROW(ChooseOutputSpec(Path("a.png"), 4, 4, false, true), ImageError);
}

TEST_F(ImageSinkTest, MissingDirectoryFailsBeforeWritingAnything) {
  const std::string target = Path("no/such/dir/out.png");
  const OutputSpec spec = ChooseOutputSpec(target, 4, 4, false, false);
  try {
    ImageSink sink(target, spec);
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(test::Temporaries(target).empty());
}

// A sink abandoned before Write (an error while rendering) leaves the old target as it was.
TEST_F(ImageSinkTest, AbandonedSinkLeavesExistingTargetUntouched) {
  const std::string target = Path("keep.png");
  { std::ofstream(target) << "old contents"; }
  const OutputSpec spec = ChooseOutputSpec(target, 4, 4, false, false);
  { ImageSink sink(target, spec); }
  std::ifstream in(target);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(s, "old contents");
  EXPECT_TRUE(test::Temporaries(target).empty());
}

// A full disk: a file size limit (RLIMIT_FSIZE, with SIGXFSZ ignored) fails every write
// past the first bytes with EFBIG, as ENOSPC would. Writing `frame` through `sink` throws,
// and nothing is left of `target`.
void ExpectFullDiskLeavesNoFile(ImageSink& sink, const Framebuffer& frame,
                                const std::string& target) {
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  EXPECT_THROW(sink.Write(frame), ImageError);
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(test::Temporaries(target).empty());
}

TEST_F(ImageSinkTest, WriteFailureReportsAndLeavesNoFile) {
  const std::string target = Path("full.ppm");
  const OutputSpec spec = ChooseOutputSpec(target, 256, 256, false, false);
  const Framebuffer frame = Pattern(spec);
  ImageSink sink(target, spec);
  ExpectFullDiskLeavesNoFile(sink, frame, target);
}

// Several renders to one target at once: each writes a temporary of its own, so all of them
// succeed and the target is one whole image of one of them, with no temporary left.
TEST_F(ImageSinkTest, ConcurrentWritersToOneTargetLeaveOneWholeImage) {
  const std::string target = Path("same.png");
  constexpr int kWriters = 6;
  const OutputSpec spec = ChooseOutputSpec(target, 300, 200, false, false);
  std::vector<Framebuffer> frames;
  for (int k = 0; k < kWriters; ++k) {
    frames.emplace_back(spec);
    std::memset(frames.back().View().data, 20 * (k + 1), frames.back().bytes());
  }
  std::vector<std::thread> writers;
  std::atomic<int> failures{0};
  for (int k = 0; k < kWriters; ++k)
    writers.emplace_back([&, k] {
      try {
        ImageSink sink(target, spec);
        for (int y = 0; y < spec.height; y += 10)
          sink.WriteRows(y, y + 10, static_cast<const std::uint8_t*>(frames[k].data()) +
                                        std::size_t(y) * spec.width * 3);
        sink.Commit();
      } catch (const ImageError&) {
        ++failures;
      }
    });
  for (std::thread& t : writers) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_TRUE(test::Temporaries(target).empty());
  auto in = OIIO::ImageInput::open(target);
  ASSERT_TRUE(in) << OIIO::geterror();
  std::vector<std::uint8_t> got(std::size_t(spec.width) * spec.height * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, got.data())) << in->geterror();
  EXPECT_EQ(got[0] % 20, 0);
  EXPECT_EQ(std::count(got.begin(), got.end(), got[0]), std::ptrdiff_t(got.size()));
}

// exr --half: float pixels stored as 16-bit floats, read back as the nearest halves (ties
// to even), whole frames and bands alike; other formats refuse it.
TEST_F(ImageSinkTest, HalfExrHoldsTheNearestHalves) {
  const OutputSpec spec = ChooseOutputSpec(Path("h.exr"), 300, 70, true, false, true);
  EXPECT_EQ(spec.type, PixelType::kF32);
  EXPECT_TRUE(spec.file_half);
  Framebuffer frame(spec);
  float* px = static_cast<float*>(frame.View().data);
  const std::size_t n = std::size_t(spec.width) * spec.height * spec.channels;
  for (std::size_t i = 0; i < n; ++i) px[i] = float(i % 4099) / 3001.0f + 1e-4f * float(i % 7);
  for (const int band : {0, 9}) {
    const std::string target = Path("h" + std::to_string(band) + ".exr");
    ImageSink sink(target, spec);
    if (band == 0) {
      sink.Write(frame);
    } else {
      for (int y0 = 0; y0 < spec.height; y0 += band)
        sink.WriteRows(y0, std::min(spec.height, y0 + band),
                       px + std::size_t(y0) * spec.width * spec.channels);
      sink.Commit();
    }
    auto in = OIIO::ImageInput::open(target);
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::HALF);
    std::vector<float> got(n);
    ASSERT_TRUE(in->read_image(0, 0, 0, spec.channels, OIIO::TypeDesc::FLOAT, got.data()));
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_EQ(got[i], float(Imath::half(px[i]))) << "element " << i << ", bands of " << band;
  }
  EXPECT_THROW(ChooseOutputSpec(Path("h.png"), 4, 4, false, false, true), ImageError);
  EXPECT_THROW(ChooseOutputSpec(Path("h.tif"), 4, 4, false, true, true), ImageError);
}

// The project's PNG writer (src/image/png_writer.h): rows given in bands of any height, or
// whole, read back by OpenImageIO as the pixels written, RGB and RGBA, at every level; the
// rendered canonical frame's file about the size OpenImageIO's own writer makes.
TEST_F(ImageSinkTest, PngWriterReadsBackAsWrittenInAnyBands) {
  for (const int channels : {3, 4})
    for (const char* compression : {"", "zip:0", "zip:1", "zip:9"}) {
      SCOPED_TRACE(std::to_string(channels) + " channels, '" + compression + "'");
      // Wide enough that a band is several of the writer's pieces.
      const OutputSpec spec{700, 530, channels, PixelType::kU8};
      const Framebuffer frame = Pattern(spec);
      const auto* px = static_cast<const std::uint8_t*>(frame.data());
      const std::size_t row = std::size_t(spec.width) * channels;
      for (const int band : {1, 7, 333, 530}) {
        const std::string target = Path("b" + std::to_string(band) + ".png");
        ImageSink sink(target, spec, compression);
        for (int y0 = 0; y0 < spec.height; y0 += band)
          sink.WriteRows(y0, std::min(spec.height, y0 + band), px + std::size_t(y0) * row);
        sink.Commit();
        OIIO::ImageSpec config;
        config.attribute("oiio:UnassociatedAlpha", 1);
        auto in = OIIO::ImageInput::open(target, &config);
        ASSERT_TRUE(in) << OIIO::geterror();
        EXPECT_EQ(in->spec().get_string_attribute("oiio:ColorSpace"), "Linear");
        std::vector<std::uint8_t> got(row * spec.height);
        ASSERT_TRUE(in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, got.data()))
            << in->geterror();
        EXPECT_TRUE(std::equal(got.begin(), got.end(), px)) << "bands of " << band;
      }
    }

  // A rendered frame: within 10% of the size OpenImageIO's writer gives (its zlib default
  // level, the "sub" filter), the same pixels.
  const Scene scene = test::Canonical();
  const OutputSpec spec{1024, 1024, 3, PixelType::kU8};
  Framebuffer frame(spec);
  RenderRequest request;
  request.scene = &scene;
  request.plan_options.width = request.plan_options.height = 1024;
  request.buffer = frame.View();
  Render(request);
  {
    ImageSink sink(Path("ours.png"), spec);
    sink.Write(frame);
  }
  auto out = OIIO::ImageOutput::create(Path("oiio.png"));
  OIIO::ImageSpec oiio_spec(1024, 1024, 3, OIIO::TypeDesc::UINT8);
  oiio_spec.attribute("png:filter", 16);
  ASSERT_TRUE(out->open(Path("oiio.png"), oiio_spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, frame.data()));
  out->close();
  const auto ours = fs::file_size(Path("ours.png")), theirs = fs::file_size(Path("oiio.png"));
  EXPECT_LE(double(ours), 1.1 * double(theirs)) << ours << " against " << theirs;
  auto in = OIIO::ImageInput::open(Path("ours.png"));
  std::vector<std::uint8_t> got(1024 * 1024 * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, got.data()));
  EXPECT_TRUE(std::equal(got.begin(), got.end(), static_cast<const std::uint8_t*>(frame.data())));
}

// The PNG writer's failures: rows out of order, a file that cannot grow, an image left
// incomplete; each leaves no file.
TEST_F(ImageSinkTest, PngWriterFailuresLeaveNoFile) {
  const OutputSpec spec{256, 256, 3, PixelType::kU8};
  const Framebuffer frame = Pattern(spec);
  const auto* px = static_cast<const std::uint8_t*>(frame.data());
  {
    ImageSink sink(Path("order.png"), spec);
    EXPECT_THROW(sink.WriteRows(10, 20, px), ImageError);
  }
  EXPECT_TRUE(test::Temporaries(Path("order.png")).empty());
  {
    ImageSink sink(Path("short.png"), spec);
    sink.WriteRows(0, 100, px);
    EXPECT_THROW(sink.Commit(), ImageError);
  }
  EXPECT_FALSE(fs::exists(Path("short.png")));
  EXPECT_TRUE(test::Temporaries(Path("short.png")).empty());

  ImageSink sink(Path("full.png"), spec, "zip:0");  // stored: bigger than the limit
  ExpectFullDiskLeavesNoFile(sink, frame, Path("full.png"));
  EXPECT_THROW(ImageSink(Path("x.png"), spec, "lzw"), ImageError);
  EXPECT_TRUE(test::Temporaries(Path("x.png")).empty());
}

TEST(FrameLimits, BuffersBeyondMemoryAreRefusedBeforeAllocation) {
  try {
    CheckMemoryFits(std::uint64_t(1) << 50, "a petabyte of bands");
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("a petabyte of bands need"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(CheckMemoryFits(FrameBytes(OutputSpec{4096, 4096, 4, PixelType::kU8}), "x"));
}

}  // namespace
}  // namespace ell
