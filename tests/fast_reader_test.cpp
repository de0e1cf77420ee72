// The fast class-format reader (src/scene/fast_reader.h) and the simdjson path against the
// nlohmann reader: the same scene, bit for bit, or a fallback that gives the same messages.
#include "src/scene/fast_reader.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "src/scene/scene_json.h"
#include "tests/test_util.h"

namespace ell {
namespace {

namespace fs = std::filesystem;

void ExpectSameEllipsoids(const Ellipsoids& a, const Ellipsoids& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  auto bits = [](double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    return u;
  };
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(bits(a.Centre(i)[k]), bits(b.Centre(i)[k])) << what << " element " << i;
      ASSERT_EQ(bits(a.Axes(i)[k]), bits(b.Axes(i)[k])) << what << " element " << i;
    }
    ASSERT_EQ(bits(a.material[i].n), bits(b.material[i].n)) << what << " element " << i;
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(bits(a.material[i].ambient[k]), bits(b.material[i].ambient[k])) << what;
      ASSERT_EQ(bits(a.material[i].diffuse[k]), bits(b.material[i].diffuse[k])) << what;
      ASSERT_EQ(bits(a.material[i].specular[k]), bits(b.material[i].specular[k])) << what;
    }
  }
}

std::string Element(std::mt19937& rng, bool odd_numbers) {
  std::uniform_real_distribution<double> u(0, 1);
  auto num = [&](double v) {
    if (!odd_numbers) return std::to_string(v);
    switch (rng() % 5) {
      case 0: return std::to_string(int(v * 10));        // integer token
      case 1: { char b[64]; std::snprintf(b, 64, "%.17g", v); return std::string(b); }
      case 2: { char b[64]; std::snprintf(b, 64, "%.3E", v); return std::string(b); }
      case 3: return std::string("-0");                  // integer minus zero
      default: { char b[64]; std::snprintf(b, 64, "%.9e", v); return std::string(b); }
    }
  };
  auto pos = [&](double v) { char b[64]; std::snprintf(b, 64, "%.17g", v); return std::string(b); };
  // std::string("[") first: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
  auto colour = [&] {
    return std::string("[") + pos(u(rng)) + " ,\n" + pos(u(rng)) + "," + pos(u(rng)) + "]";
  };
  return "{ \"x\":" + num(u(rng)) + ",\"y\" : " + num(u(rng) - 0.5) + ",\t\"z\":" +
         num(u(rng) * 100) + ",\"a\":" + pos(0.01 + u(rng)) + ",\"b\":" + pos(0.5 + u(rng)) +
         ",\"c\":" + pos(1e-5 + u(rng)) + ",\"n\":" + std::to_string(rng() % 40) +
         ",\"ambient\":" + colour() + ",\"diffuse\":" + colour() + ",\"specular\":" + colour() +
         "}";
}

std::string RandomFile(std::uint32_t seed, int count, bool odd) {
  std::mt19937 rng(seed);
  std::string s = "[\n";
  for (int i = 0; i < count; ++i) s += (i ? ",\n  " : "  ") + Element(rng, odd);
  return s + "\n]\n";
}

TEST(FastReader, MatchesTheNlohmannReaderBitForBit) {
  for (std::uint32_t seed : {1u, 2u, 3u})
    for (int threads : {1, 2, 3, 8})
      for (bool odd : {false, true}) {
        const std::string text = RandomFile(seed, 257, odd);
        Ellipsoids fast;
        ASSERT_TRUE(ReadClassFormatFast(text.data(), text.data() + text.size(), fast, threads))
            << "seed " << seed << " threads " << threads;
        const Scene dom = ParseSceneDom(text, "x.json");
        ExpectSameEllipsoids(fast, dom.ellipsoids, "seed " + std::to_string(seed));
      }
}

TEST(FastReader, BigIntegersConvertAsNlohmannDoes) {
  const std::string e = R"({"x":9007199254740993,"y":-9223372036854775807,"z":123456789012345678901234,
    "a":1,"b":2,"c":3,"ambient":[0,1,0],"diffuse":[1,0,1],"specular":[0,0,0],"n":0})";
  const std::string text = "[" + e + "]";
  Ellipsoids fast;
  ASSERT_TRUE(ReadClassFormatFast(text.data(), text.data() + text.size(), fast, 1));
  ExpectSameEllipsoids(fast, ParseSceneDom(text, "x").ellipsoids, "big integers");
}

TEST(FastReader, AcceptsEmptyAndRejectsWhatItDoesNotKnow) {
  auto accepts = [](const std::string& t) {
    Ellipsoids e;
    return ReadClassFormatFast(t.data(), t.data() + t.size(), e, 2);
  };
  EXPECT_TRUE(accepts("[]"));
  EXPECT_TRUE(accepts(" [ \n ] \n"));
  std::mt19937 rng(5);
  const std::string good = Element(rng, false);
  EXPECT_TRUE(accepts("[" + good + "]"));
  auto with = [&](const std::string& from, const std::string& to) {
    std::string e = good;
    e.replace(e.find(from), from.size(), to);
    return "[" + e + "]";
  };
  EXPECT_FALSE(accepts(with("\"x\":", "\"w\":")));                 // unknown key
  EXPECT_FALSE(accepts(with("\"x\":", "\"y\":")));                 // repeated key
  EXPECT_FALSE(accepts(with("\"a\":", "\"a\":-")));                // negative radius
  EXPECT_FALSE(accepts(with("\"x\":", "\"x\":true,\"q\":")));      // bool
  EXPECT_FALSE(accepts(with("\"x\":", "\"\\u0078\":")));           // escaped key
  EXPECT_FALSE(accepts("{}"));                                     // extended format
  EXPECT_FALSE(accepts("[" + good + "] x"));                        // trailing garbage
  EXPECT_FALSE(accepts("[" + good + ",]"));                         // trailing comma
  EXPECT_FALSE(accepts("[" + good));                                // truncated
  EXPECT_FALSE(accepts("[" + good + "," + good.substr(0, good.size() / 2)));
}

// LoadScene takes the fast path or falls back; either way the result and the messages are
// the nlohmann reader's.
class LoadSceneFile : public testing::Test {
 protected:
  void SetUp() override {
    path_ = (fs::temp_directory_path() / ("ell_fast_" + std::to_string(::getpid()) + ".json")).string();
  }
  void TearDown() override { fs::remove(path_); }
  std::string Write(const std::string& text) {
    std::ofstream(path_) << text;
    return path_;
  }
  std::string path_;
};

TEST_F(LoadSceneFile, FastAndFallbackAgreeWithTheDomReader) {
  std::mt19937 rng(9);
  const std::string good = Element(rng, true);
  const std::string cases[] = {
      RandomFile(4, 1000, true),
      "[" + good + ",{\"x\":0,\"y\":0,\"z\":0,\"a\":1,\"b\":1,\"c\":1,\"ambient\":[0,0,0],"
      "\"diffuse\":[0,0,0],\"specular\":[0,0,0],\"n\":1,\"we{ird\":2}]",  // warning
      R"({"ellipsoids":[)" + good + R"(],"camera":{"eye":[0,0,-1]},"lights":[],"fog":1})",
  };
  for (const std::string& text : cases) {
    const Scene loaded = LoadScene(Write(text));
    const Scene dom = ParseSceneDom(text, path_);
    ExpectSameEllipsoids(loaded.ellipsoids, dom.ellipsoids, text.substr(0, 40));
    EXPECT_EQ(loaded.warnings, dom.warnings);
    EXPECT_EQ(loaded.lights.size(), dom.lights.size());
    EXPECT_EQ(loaded.camera.eye, dom.camera.eye);
  }
  // A bad value: the same one-line message as the nlohmann reader gives.
  const std::string bad = RandomFile(6, 300, false);
  std::string broken = bad;
  broken.replace(broken.rfind("\"b\":"), 4, "\"b\":-");
  try {
    LoadScene(Write(broken));
    FAIL();
  } catch (const SceneError& e) {
    try {
      ParseSceneDom(broken, path_);
      FAIL();
    } catch (const SceneError& d) {
      EXPECT_STREQ(e.what(), d.what());
      EXPECT_NE(std::string(e.what()).find("ellipsoids[299].b: must be a positive"), std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace ell
