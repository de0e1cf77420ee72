// The `ellipsoids` program end to end: exit codes, the one-line errors, no file on failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Imath/half.h>
#include <OpenImageIO/imageio.h>

#include "kernels/trace_tile.h"
#include "tests/test_util.h"

namespace ell {
namespace {

namespace fs = std::filesystem;

using test::RunResult;
RunResult Ellipsoids(const std::string& args) { return test::RunProgram(args); }

class Cli : public test::TempDirTest {
 protected:
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  // Nothing at all was left in the directory but the inputs.
  void ExpectNoOutput(const std::string& out) const {
    EXPECT_FALSE(fs::exists(out)) << out;
    EXPECT_TRUE(test::Temporaries(out).empty()) << out;
  }
  static std::string Canonical() { return test::SourceDir() + "/scenes/ellipsoids.json"; }
};

int Lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

std::string Bytes(const std::string& path) { return test::FileBytes(path); }

// Every scene of scenes/examples/ loads and renders at its own size, lit and unlit, with no
// warning.
TEST_F(Cli, RendersTheExampleScenes) {
  int scenes = 0;
  for (const auto& entry : fs::directory_iterator(test::SourceDir() + "/scenes/examples")) {
    if (entry.path().extension() != ".json") continue;
    for (const char* mode : {"lit", "unlit"}) {
      const std::string out = Path(entry.path().stem().string() + "-" + mode + ".png");
      const RunResult r = Ellipsoids("render " + entry.path().string() + " --mode " + mode +
                                     " -q -o " + out);
      EXPECT_EQ(r.code, 0) << entry.path() << " " << mode << ": " << r.out;
      EXPECT_EQ(r.out, "") << entry.path() << " " << mode;
      EXPECT_TRUE(fs::exists(out)) << out;
    }
    ++scenes;
  }
  EXPECT_GE(scenes, 4);
}

// Band buffers this machine cannot hold are refused before any work, with nothing written.
TEST_F(Cli, RefusesBandsBeyondMemory) {
  const std::string out = Path("huge.tif");
  const RunResult r = Ellipsoids("render " + Canonical() + " --width 1048576 --height 16384 " +
                                 "--band-rows 16384 --float --alpha -o " + out);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("two bands of 16384 rows of 1048576 pixels need"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("Rendering"), std::string::npos) << r.out;
  ExpectNoOutput(out);
}

TEST_F(Cli, RendersTheCanonicalScene) {
  const std::string out = Path("c.png");
  const RunResult r = Ellipsoids("render " + Canonical() + " -o " + out + " --stats");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(test::Temporaries(out).empty());
  EXPECT_NE(r.out.find("Rendering 512x512, 3 ellipsoids"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stats: load"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Mpixel/s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stats: culled, "), std::string::npos) << r.out;
}

// --stats reports how the fills' whole rows were written (FillPolicy) where the band is
// beyond the caches (kNonTemporalBytes: 3400 x 3400 RGB in one band), and not where it is
// not (the 512² frame above).
TEST_F(Cli, StatsSayHowTheFillsWereWritten) {
  const RunResult big = Ellipsoids("render " + Canonical() + " --no-write --stats" +
                                   " --width 3400 --height 3400 --band-rows 3400");
  EXPECT_EQ(big.code, 0) << big.out;
  EXPECT_NE(big.out.find("stats: fills: "), std::string::npos) << big.out;
  EXPECT_NE(big.out.find("% streamed"), std::string::npos) << big.out;
  const RunResult small = Ellipsoids("render " + Canonical() + " --no-write --stats");
  EXPECT_EQ(small.code, 0) << small.out;
  EXPECT_EQ(small.out.find("stats: fills: "), std::string::npos) << small.out;
}

// --no-cull renders brute force: the same image, and --stats says so.
TEST_F(Cli, NoCullGivesTheSameImage) {
  const RunResult a = Ellipsoids("render " + Canonical() + " -o " + Path("a.ppm") + " -q");
  const RunResult b =
      Ellipsoids("render " + Canonical() + " -o " + Path("b.ppm") + " --no-cull --stats");
  ASSERT_EQ(a.code, 0);
  ASSERT_EQ(b.code, 0);
  EXPECT_NE(b.out.find("brute force (--no-cull)"), std::string::npos) << b.out;
  EXPECT_EQ(Bytes(Path("a.ppm")), Bytes(Path("b.ppm")));
}

TEST_F(Cli, QuietPrintsNothing) {
  const RunResult r = Ellipsoids("render " + Canonical() + " -o " + Path("q.png") + " --quiet");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, "");
}

TEST_F(Cli, BadSceneIsOneLineExitOneAndNoFile) {
  const std::string scene = Write("bad.json", R"([{"x":0,"y":0,"z":0,"a":1,"b":-0.1,"c":1,
    "ambient":[0,0,0],"diffuse":[0,0,0],"specular":[0,0,0],"n":1}])");
  const std::string out = Path("bad.png");
  const RunResult r = Ellipsoids("render " + scene + " -o " + out);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, scene + ": ellipsoids[0].b: must be a positive finite number, got -0.1\n");
  ExpectNoOutput(out);
}

TEST_F(Cli, MalformedJsonGivesLineAndColumn) {
  const std::string scene = Write("broken.json", "[\n{\"x\":1,}\n]");
  const RunResult r = Ellipsoids("render " + scene + " -o " + Path("b.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(scene + ": parse error at line 2, column 8"), std::string::npos) << r.out;
  EXPECT_EQ(Lines(r.out), 1);
  ExpectNoOutput(Path("b.png"));
}

// Only whitespace may follow the scene's JSON value: a NUL byte, or anything else, is an
// error with its line and column.
TEST_F(Cli, TrailingBytesAfterTheSceneAreRefused) {
  const std::string canonical = Bytes(Canonical());
  const std::size_t end = canonical.find_last_of(']');
  const int line = int(std::count(canonical.begin(), canonical.begin() + end, '\n')) + 1;
  for (const std::string& tail : {std::string("\n\0", 2), std::string(" x")}) {
    const std::string scene = Write("tail.json", canonical.substr(0, end + 1) + tail);
    const RunResult r = Ellipsoids("render " + scene + " -o " + Path("t.png"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find(scene + ": line " + std::to_string(line + (tail[0] == '\n'))),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("after the end of the JSON value"), std::string::npos) << r.out;
    EXPECT_EQ(Lines(r.out), 1) << r.out;
    ExpectNoOutput(Path("t.png"));
  }
}

// `-` reads the scene from standard input: the same image as from the file, and messages
// name it <stdin>.
TEST_F(Cli, SceneFromStandardInput) {
  const std::string a = Path("file.ppm"), b = Path("stdin.ppm");
  ASSERT_EQ(Ellipsoids("render " + Canonical() + " -o " + a + " -q").code, 0);
  const RunResult r = Ellipsoids("render - -o " + b + " -q < " + Canonical());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(Bytes(a), Bytes(b));
  const std::string bad = Write("bad.json", R"([{"x":0,"y":0,"z":0,"a":1,"b":-0.1,"c":1,
    "ambient":[0,0,0],"diffuse":[0,0,0],"specular":[0,0,0],"n":1}])");
  const RunResult e = Ellipsoids("render - -o " + Path("e.png") + " < " + bad);
  EXPECT_EQ(e.code, 1);
  EXPECT_EQ(e.out, "<stdin>: ellipsoids[0].b: must be a positive finite number, got -0.1\n");
  ExpectNoOutput(Path("e.png"));
}

// Several renders to one output at once (a script run twice): every one succeeds, and what
// is left is one whole image of one of them, with no temporary beside it.
TEST_F(Cli, ConcurrentRendersToOneOutputLeaveOneWholeImage) {
  const std::string out = Path("same.png");
  const std::string common = " -o " + out + " -q --width 1200 --height 1000";
  std::string script;
  for (int k = 0; k < 4; ++k)
    script += std::string(ELL_BINARY) + " render " + Canonical() + common +
              (k % 2 ? " --mode unlit" : "") + " & p" + std::to_string(k) + "=$!; ";
  script += "wait $p0 && wait $p1 && wait $p2 && wait $p3";
  const std::string cmd = "sh -c '" + script + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string text;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) text.append(buf, n);
  const int status = pclose(p);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << text;
  EXPECT_TRUE(test::Temporaries(out).empty());
  auto pixels = [](const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    std::vector<std::uint8_t> px;
    if (!in) return px;
    px.resize(std::size_t(in->spec().width) * in->spec().height * in->spec().nchannels);
    if (!in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::UINT8, px.data()))
      px.clear();
    return px;
  };
  const std::vector<std::uint8_t> got = pixels(out);
  ASSERT_FALSE(got.empty()) << "the output does not decode";
  ASSERT_EQ(Ellipsoids("render " + Canonical() + " -o " + Path("lit.png") + " -q --width 1200 "
                       "--height 1000").code, 0);
  ASSERT_EQ(Ellipsoids("render " + Canonical() + " -o " + Path("unlit.png") +
                       " -q --width 1200 --height 1000 --mode unlit").code, 0);
  EXPECT_TRUE(got == pixels(Path("lit.png")) || got == pixels(Path("unlit.png")));
}

TEST_F(Cli, UnreadableSceneExitsOne) {
  const RunResult r = Ellipsoids("render " + Path("missing.json") + " -o " + Path("m.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, Path("missing.json") + ": cannot read: No such file or directory\n");
  ExpectNoOutput(Path("m.png"));
}

TEST_F(Cli, BadSizesAreUsageErrors) {
  for (const char* size : {"--width 0", "--height -5", "--width 10000000 --height 10000000",
                           "--width abc"}) {
    const std::string out = Path("s.png");
    const RunResult r = Ellipsoids("render " + Canonical() + " -o " + out + " " + size);
    EXPECT_EQ(r.code, 2) << size << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << r.out;
    ExpectNoOutput(out);
  }
}

TEST_F(Cli, FrameBeyondTheLargestIsRefusedBeforeWork) {
  const std::string out = Path("big.png");
  const RunResult r =
      Ellipsoids("render " + Canonical() + " -o " + out + " --width 1000000 --height 1000000");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("exceeds the largest frame, 17179869184 pixels"), std::string::npos)
      << r.out;
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  ExpectNoOutput(out);
}

// The limits --help states hold exactly at their boundaries: a side of 2^20 renders, 2^20 + 1
// is a usage error; 2^34 pixels pass the frame check, one row more is refused before any
// allocation (the 2^34 frame itself is only planned here: --no-write on a 1-pixel-high strip
// renders the boundary side, and the pixel limit is checked on a frame that is not drawn).
TEST_F(Cli, LimitsHoldAtTheirBoundaries) {
  const RunResult side = Ellipsoids("render " + Canonical() + " --no-write --width 1048576 --height 1");
  EXPECT_EQ(side.code, 0) << side.out;
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " --no-write --width 1048577 --height 1").code, 2);
  const RunResult over =
      Ellipsoids("render " + Canonical() + " --no-write --width 1048576 --height 16385");
  EXPECT_EQ(over.code, 1) << over.out;
  EXPECT_NE(over.out.find("exceeds the largest frame"), std::string::npos) << over.out;
}

TEST_F(Cli, OutputProblemsExitOneAndLeaveNoFile) {
  for (const std::string& out : {Path("x.unknownext"), Path("nodir/x.png")}) {
    const RunResult r = Ellipsoids("render " + Canonical() + " -o " + out);
    EXPECT_EQ(r.code, 1) << out << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << r.out;
    ExpectNoOutput(out);
  }
  const RunResult r = Ellipsoids("render " + Canonical() + " -o " + Path("a.jpg") + " --alpha");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("alpha"), std::string::npos);
  ExpectNoOutput(Path("a.jpg"));
}

TEST_F(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(Ellipsoids("").code, 2);
  EXPECT_EQ(Ellipsoids("render " + Canonical()).code, 2);  // no -o
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " -o x.png --mode shiny").code, 2);
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " -o x.png --formula exact").code, 2);
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " -o x.png --formula lagrange --rsqrt approx").code, 2);
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " -o x.png --rsqrt sometimes").code, 2);
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " -o x.png --bogus").code, 2);
  const RunResult r = Ellipsoids("render " + Canonical() + " -o " + Path("x.png") + " --simd mmx");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("mmx"), std::string::npos);
  ExpectNoOutput(Path("x.png"));
}

// Every compiled target this CPU supports can be forced and says so; the images agree.
TEST_F(Cli, SimdTargetsCanBeForced) {
  for (const std::string& target : SupportedTargetNames()) {
    const RunResult r = Ellipsoids("render " + Canonical() + " -o " + Path(target + ".png") +
                                   " --simd " + target + " --stats --width 64 --height 48");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("target " + target), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(", " + target + ", "), std::string::npos) << r.out;  // --stats
  }
}

TEST_F(Cli, ProfileWritesCsvTraceHeatmapAndSummary) {
  const std::string prefix = Path("prof");
  const RunResult r = Ellipsoids("render " + Canonical() + " -o " + Path("p.png") +
                                 " --width 200 --height 120 --profile " + prefix);
  EXPECT_EQ(r.code, 0) << r.out;
  for (const char* ext : {".tiles.csv", ".trace.json", ".heatmap.png"})
    EXPECT_TRUE(fs::exists(prefix + ext)) << ext;
  EXPECT_NE(r.out.find("profile: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("load imbalance"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("slow tile"), std::string::npos) << r.out;
}

// --progress draws the bar on a pipe too, once the frame has taken a second: percentage,
// pixels per second and ETA, all on stderr (stdout stays empty).
TEST_F(Cli, ProgressBarOnStderr) {
  const std::string cmd = std::string(ELL_BINARY) + " render " + Canonical() + " -o " +
                          Path("p.png") + " --width 16384 --height 16384 --progress 2>" +
                          Path("err.txt");
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[256];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  ASSERT_EQ(WEXITSTATUS(pclose(p)), 0);
  EXPECT_EQ(out, "");
  const std::string err = Bytes(Path("err.txt"));
  EXPECT_NE(err.find("Mpixel/s"), std::string::npos) << err;
  EXPECT_NE(err.find("ETA"), std::string::npos) << err;
  EXPECT_NE(err.find("100.0%"), std::string::npos) << err;
}

// --formula picks the SIMD kernels' quadratic, case-insensitively, and --stats names it.
TEST_F(Cli, FormulaIsChosenAndReported) {
  for (const char* f : {"pixel", "Lagrange", "TEXTBOOK"}) {
    const RunResult r = Ellipsoids("render " + Canonical() + " --no-write --stats --formula " + f);
    ASSERT_EQ(r.code, 0) << r.out;
    std::string lower = f;
    for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
    EXPECT_NE(r.out.find("formula " + lower), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("stats: plan: constants "), std::string::npos) << r.out;
  }
  for (const auto& [mode, says] : {std::pair{"approx", "formula pixel, approximate 1/sqrt"},
                                   std::pair{"newton", "formula pixel, refined 1/sqrt"}}) {
    const RunResult r =
        Ellipsoids("render " + Canonical() + " --no-write --stats --rsqrt " + mode);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find(says), std::string::npos) << r.out;
  }
}

// --rsqrt auto (the default) leaves out the Newton step where the target's approximate
// 1/sqrt is within what the scene tolerates, and --stats says so: the canonical scene
// tolerates 3.3e-4 (RsqrtTolerance), within AVX-512's 2^-14 and Highway's scalar target's
// 1.76e-3 beyond it; an exponent of 1000 tolerates far less than any target's error.
TEST_F(Cli, RsqrtAutoFollowsTheSceneAndTheTarget) {
  const std::string shiny = Write("shiny.json", R"([{"x":0.5,"y":0.5,"z":0.5,"a":0.3,"b":0.3,)"
                                  R"("c":0.3,"ambient":[0,0,0],"diffuse":[0.5,0.5,0.5],)"
                                  R"("specular":[0.5,0.5,0.5],"n":1000}])");
  for (const std::string& simd : SupportedTargetNames()) {
    const double error = SelectKernel(simd).approx_rsqrt_error;
    const RunResult canonical =
        Ellipsoids("render " + Canonical() + " --no-write --stats --simd " + simd);
    ASSERT_EQ(canonical.code, 0) << canonical.out;
    // Within 3.3e-4 here is within the 1.05e-4 that all four tolerate (RsqrtToleranceAll): the
    // targets' errors are 6.1e-5 or from 3.66e-4 up.
    const bool approx = error > 0.0 && error <= 3.2e-4;
    EXPECT_NE(canonical.out.find(approx ? "1/|N|, 1/|H|, 1/|L| and 1/|D| approximate, no Newton "
                                          "steps (--rsqrt auto"
                                        : "1/|N| and 1/|H| refined by a Newton step (--rsqrt auto"),
              std::string::npos)
        << simd << "\n" << canonical.out;
    const RunResult r = Ellipsoids("render " + shiny + " --no-write --stats --simd " + simd);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("refined by a Newton step"), std::string::npos) << simd << "\n" << r.out;
  }
  if (SelectKernel("auto").name == "avx3") {  // this project's machines: the step left out
    const RunResult r = Ellipsoids("render " + Canonical() + " --no-write --stats");
    EXPECT_NE(r.out.find("approximate, no Newton step"), std::string::npos) << r.out;
  }
  // The canonical scene's one light is far enough from all three (OneLightF).
  const RunResult one = Ellipsoids("render " + Canonical() + " --no-write --stats");
  EXPECT_NE(one.out.find("one light, from dot products at 3 of 3 ellipsoids"), std::string::npos)
      << one.out;
  EXPECT_EQ(Ellipsoids("render " + shiny + " --no-write --stats --formula lagrange")
                .out.find("from dot products"),
            std::string::npos);
  // The guards for L + V = 0: left out under the canonical light (behind the eye), made with
  // a light behind the ellipsoid (FrameConstants::h_bounded).
  EXPECT_NE(one.out.find("no tests for L + V = 0"), std::string::npos) << one.out;
  const std::string behind =
      Write("behind.json",
            R"({"ellipsoids": [{"x":0.5,"y":0.5,"z":0.5,"a":0.2,"b":0.2,"c":0.2,)"
            R"("ambient":[0.1,0.1,0.1],"diffuse":[0.5,0.5,0.5],"specular":[0.3,0.3,0.3],)"
            R"("n":5}], "lights": [{"x":0.5,"y":0.5,"z":2,"ambient":[0.2,0.2,0.2],)"
            R"("diffuse":[1,1,1],"specular":[1,1,1]}]})");
  const RunResult guarded = Ellipsoids("render " + behind + " --no-write --stats");
  ASSERT_EQ(guarded.code, 0) << guarded.out;
  EXPECT_NE(guarded.out.find("L + V = 0 tested"), std::string::npos) << guarded.out;
  const RunResult unlit = Ellipsoids("render " + Canonical() + " --no-write --stats --mode unlit");
  ASSERT_EQ(unlit.code, 0) << unlit.out;
  EXPECT_EQ(unlit.out.find("stats: shading:"), std::string::npos) << unlit.out;
}

// An ellipsoid beyond float's range takes the double path on every path: the image is the
// double path's, and --stats counts it.
TEST_F(Cli, FloatOverflowTakesTheDoublePath) {
  const std::string scene = Write("tiny.json", R"([{"x":0.5,"y":0.5,"z":0.5,"a":1e-25,"b":0.2,)"
                                   R"("c":0.2,"ambient":[0,0,0],"diffuse":[1,1,1],)"
                                   R"("specular":[0,0,0],"n":1}])");
  const std::string reference = Path("tiny-scalar.ppm");
  ASSERT_EQ(Ellipsoids("render " + scene + " --width 48 --height 40 --simd scalar -o " +
                       reference).code, 0);
  std::vector<std::string> paths = SupportedTargetNames();
  paths.push_back("scalar-float");
  paths.push_back("auto");
  for (const std::string& simd : paths) {
    SCOPED_TRACE(simd);
    const std::string out = Path("tiny-" + simd + ".ppm");
    const RunResult r = Ellipsoids("render " + scene + " --width 48 --height 40 --stats --simd " +
                                   simd + " -o " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("0 of 1 ellipsoids on the float path (0 of them with the offset "
                         "normal only), 1 on the double path"),
              std::string::npos)
        << r.out;
    EXPECT_EQ(Bytes(out), Bytes(reference));
  }
}

TEST_F(Cli, HelpAndVersion) {
  const RunResult help = Ellipsoids("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("render"), std::string::npos);
  const RunResult render_help = Ellipsoids("render --help");
  EXPECT_EQ(render_help.code, 0);
  for (const char* opt : {"--width", "--mode", "--threads", "--tile", "--alpha", "--stats",
                          "--quiet", "--simd", "--float", "--no-cull", "--profile", "--formula",
                          "--rsqrt"})
    EXPECT_NE(render_help.out.find(opt), std::string::npos) << opt;
  const RunResult v = Ellipsoids("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("ellipsoids "), std::string::npos);
  EXPECT_NE(v.out.find(" (built by "), std::string::npos) << v.out;  // the compiler
}

TEST_F(Cli, InfoSummarisesTheScene) {
  const RunResult r = Ellipsoids("info " + Canonical());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ellipsoids: 3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bounding box: (0.35, 0.1, 0.4) .. (0.95, 0.95, 0.6)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("lights: 1"), std::string::npos);
  EXPECT_NE(r.out.find("simd targets compiled: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("simd targets supported here: "), std::string::npos) << r.out;
  const std::string scene = Write("cut.json", "[" + test::Element(0.5, 0.5, 0, 0.2, 0.2, 0.2) +
                                                  "," + test::Element(0.5, 0.5, -0.5, 1, 1, 1) + "]");
  const RunResult cut = Ellipsoids("info " + scene);
  EXPECT_NE(cut.out.find("cut by the window plane: 0, 1"), std::string::npos) << cut.out;
  EXPECT_NE(cut.out.find("containing the eye: 1"), std::string::npos) << cut.out;
}

TEST_F(Cli, SceneImageSizeAndCommandLineOverride) {
  const std::string scene = Write("sized.json", R"({"ellipsoids":[],"image":{"width":40,"height":30}})");
  const RunResult r = Ellipsoids("render " + scene + " -o " + Path("a.png"));
  EXPECT_NE(r.out.find("Rendering 40x30"), std::string::npos) << r.out;
  const RunResult o = Ellipsoids("render " + scene + " -o " + Path("b.png") + " --width 50");
  EXPECT_NE(o.out.find("Rendering 50x30"), std::string::npos) << o.out;
}

// `verify`: one row per path, and exit 0 when every pixel is within the stated precision.
TEST_F(Cli, VerifyPrintsARowPerPathAndExitsZeroWhenAllHold) {
  const RunResult r = Ellipsoids("verify " + Canonical() + " --width 96 --height 64 --simd all");
  EXPECT_EQ(r.code, 0) << r.out;
  for (const std::string& path : SupportedTargetNames())
    EXPECT_NE(r.out.find("\n" + path + ", formula pixel "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nscalar-float "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nscalar-double "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("every pixel within the stated precision"), std::string::npos) << r.out;
  const RunResult bad = Ellipsoids("verify " + Canonical() + " --simd nosuch");
  EXPECT_EQ(bad.code, 2) << bad.out;
}

TEST_F(Cli, UnknownKeysWarnButRender) {
  const std::string scene = Write("w.json", R"({"ellipsoids":[],"fog":true})");
  const RunResult r = Ellipsoids("render " + scene + " -o " + Path("w.png") + " -q");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, scene + ": warning: fog: unknown key ignored\n");
}

// A batch: several scenes in one process, each file the one a single render writes; a scene
// that fails is one line and no file, the others are written, and the exit code is 1.
TEST_F(Cli, BatchRendersEachSceneAsAloneAndGoesOnPastFailures) {
  const std::string random = test::SourceDir() + "/scenes/random1000.json";
  const std::string bad = Write("bad.json", "[{\"x\": 1}]");
  fs::create_directories(Path("out"));
  RunResult r = Ellipsoids("render " + Canonical() + " " + bad + " " + random +
                           " --width 200 --height 150 -o '" + Path("out/{stem}.png") + "'");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("bad.json: ellipsoids[0].y: missing required field\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Wrote 2 of 3 frames"), std::string::npos) << r.out;
  ExpectNoOutput(Path("out/bad.png"));
  for (const std::string& scene : {Canonical(), random}) {
    const std::string stem = fs::path(scene).stem().string();
    ASSERT_EQ(Ellipsoids("render " + scene + " -q --width 200 --height 150 -o " +
                         Path(stem + ".png")).code, 0);
    EXPECT_EQ(Bytes(Path("out/" + stem + ".png")), Bytes(Path(stem + ".png"))) << stem;
  }
  // Every scene good: exit 0.
  EXPECT_EQ(Ellipsoids("render " + Canonical() + " " + random + " -q -o '" +
                       Path("out/{stem}.tif") + "'").code, 0);
  EXPECT_TRUE(fs::exists(Path("out/random1000.tif")));
}

// Two frames of a batch may not write one file: refused before any work, as usage.
TEST_F(Cli, BatchOutputsMustDiffer) {
  RunResult r = Ellipsoids("render " + Canonical() + " " + Canonical() + " -o " + Path("x.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("{stem}"), std::string::npos) << r.out;
  ExpectNoOutput(Path("x.png"));
  const std::string path = Write("path.json", R"({"ellipsoids": [], "camera_path": [{}, {}]})");
  r = Ellipsoids("render " + path + " --frames 3 -o " + Path("f.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("{frame}"), std::string::npos) << r.out;
}

// --frames N: the camera path's frames, numbered from 0000; the first and last are the
// scene rendered from the first and last keyframes. A frame whose interpolated camera is
// invalid fails alone.
TEST_F(Cli, FramesFollowTheCameraPath) {
  const std::string ellipsoids = R"([{"x": 0, "y": 0, "z": 0, "a": 1, "b": 0.5, "c": 0.7,
      "ambient": [0.1, 0.1, 0.1], "diffuse": [0.7, 0.2, 0.2], "specular": [0.5, 0.5, 0.5],
      "n": 20}, {"x": 1, "y": 0.5, "z": 1, "a": 0.4, "b": 0.4, "c": 0.4,
      "ambient": [0.1, 0.1, 0.1], "diffuse": [0.2, 0.7, 0.2], "specular": [0, 0, 0], "n": 1}])";
  const std::string key0 = R"({"eye": [0, 0, -5], "lookat": [0, 0, 1], "up": [0, 1, 0]})";
  const std::string key1 = R"({"eye": [4, 1, -3], "lookat": [-0.8, -0.2, 0.6], "up": [0, 1, 0]})";
  const std::string path = Write("path.json", "{\"ellipsoids\": " + ellipsoids +
                                                  ", \"camera_path\": [" + key0 + ", " + key1 + "]}");
  RunResult r = Ellipsoids("render " + path + " -q --frames 5 --width 64 --height 48 -o '" +
                           Path("f{frame}.png") + "'");
  ASSERT_EQ(r.code, 0) << r.out;
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(fs::exists(Path("f000" + std::to_string(i) + ".png")));
  EXPECT_NE(Bytes(Path("f0001.png")), Bytes(Path("f0002.png")));
  const std::string first = Write("first.json", "{\"ellipsoids\": " + ellipsoids +
                                                    ", \"camera\": " + key0 + "}");
  const std::string last = Write("last.json", "{\"ellipsoids\": " + ellipsoids +
                                                  ", \"camera\": " + key1 + "}");
  ASSERT_EQ(Ellipsoids("render " + first + " -q --width 64 --height 48 -o " + Path("a.png")).code, 0);
  ASSERT_EQ(Ellipsoids("render " + last + " -q --width 64 --height 48 -o " + Path("b.png")).code, 0);
  EXPECT_EQ(Bytes(Path("f0000.png")), Bytes(Path("a.png")));
  EXPECT_EQ(Bytes(Path("f0004.png")), Bytes(Path("b.png")));

  // Up turns through lookat at the middle frame.
  const std::string turn = Write("turn.json", R"({"ellipsoids": [], "camera_path": [
      {"lookat": [0, 0, 1], "up": [1, 0, 1]}, {"lookat": [0, 0, 1], "up": [-1, 0, 1]}]})");
  r = Ellipsoids("render " + turn + " -q --frames 3 -o '" + Path("t{frame}.png") + "'");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(r.out, turn + ": camera_path, frame 1 of 3: the interpolated up is parallel to "
                         "lookat\n");
  EXPECT_TRUE(fs::exists(Path("t0000.png")));
  ExpectNoOutput(Path("t0001.png"));
  EXPECT_TRUE(fs::exists(Path("t0002.png")));
  // A scene that does not load is one line for all of its frames.
  const std::string bad = Write("bad.json", "[{\"x\": 1}]");
  r = Ellipsoids("render " + bad + " " + turn + " -q --frames 3 -o '" + Path("{stem}{frame}.png") + "'");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(Lines(r.out), 2) << r.out;
  // A scene without a path cannot give frames.
  r = Ellipsoids("render " + Canonical() + " -q --frames 2 -o '" + Path("c{frame}.png") + "'");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("has no camera_path"), std::string::npos) << r.out;
}

// --half writes exr's channels as 16-bit floats, the nearest halves of the float frame's;
// other formats refuse it.
TEST_F(Cli, HalfWritesSixteenBitExr) {
  ASSERT_EQ(Ellipsoids("render " + Canonical() + " -q --width 64 --height 48 --half -o " +
                       Path("h.exr")).code, 0);
  ASSERT_EQ(Ellipsoids("render " + Canonical() + " -q --width 64 --height 48 -o " +
                       Path("f.exr")).code, 0);
  auto half = OIIO::ImageInput::open(Path("h.exr"));
  auto full = OIIO::ImageInput::open(Path("f.exr"));
  ASSERT_TRUE(half && full);
  EXPECT_EQ(half->spec().format, OIIO::TypeDesc::HALF);
  EXPECT_EQ(full->spec().format, OIIO::TypeDesc::FLOAT);
  std::vector<float> h(64 * 48 * 3), f(64 * 48 * 3);
  ASSERT_TRUE(half->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, h.data()));
  ASSERT_TRUE(full->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, f.data()));
  for (float& x : f) x = float(Imath::half(x));  // the nearest half, ties to even
  EXPECT_EQ(h, f);
  const RunResult r = Ellipsoids("render " + Canonical() + " --half -o " + Path("h.png"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--half is for exr"), std::string::npos) << r.out;
  ExpectNoOutput(Path("h.png"));
}

}  // namespace
}  // namespace ell
