#include "src/scene/scene_json.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace ell {
namespace {

TEST(SceneJson, CanonicalSceneLoadsAsWritten) {
  const Scene s = test::Canonical();
  ASSERT_EQ(s.ellipsoids.size(), 3u);
  EXPECT_EQ(s.ellipsoids.Centre(1), glm::dvec3(0.75, 0.25, 0.5));
  EXPECT_EQ(s.ellipsoids.Axes(2), glm::dvec3(0.15, 0.25, 0.1));
  EXPECT_EQ(s.ellipsoids.material[0].diffuse, glm::dvec3(0.0, 0.0, 0.6));
  EXPECT_EQ(s.ellipsoids.material[2].n, 9.0);
  // Defaults of docs/contract.md "The view".
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].position, glm::dvec3(0.5, 0.5, -2.0));
  EXPECT_EQ(s.lights[0].specular, glm::dvec3(1.0));
  EXPECT_EQ(s.camera.eye, glm::dvec3(0.5, 0.5, -0.5));
  EXPECT_EQ(s.camera.up, glm::dvec3(0.0, -1.0, 0.0));
  EXPECT_FALSE(s.width.has_value());
  EXPECT_TRUE(s.warnings.empty());
}

TEST(SceneJson, ExtendedFormatReadsEveryKey) {
  const Scene s = ParseScene(R"({
    "ellipsoids": [)" + test::Element(0.5, 0.5, 0.5, 0.1, 0.2, 0.3) + R"(],
    "camera": {"eye":[0,0,-1], "lookat":[0,0,2], "up":[0,1,0], "window_distance":2,
               "window_width":3},
    "lights": [{"x":1,"y":2,"z":3,"ambient":[2,2,2],"diffuse":[0,0,0],"specular":[1,0,1]},
               {"x":0,"y":0,"z":0,"ambient":[0,0,0],"diffuse":[1,1,1],"specular":[1,1,1]}],
    "image": {"width": 320, "height": 200}})",
                             "x.json");
  EXPECT_EQ(s.camera.eye, glm::dvec3(0, 0, -1));
  EXPECT_EQ(s.camera.lookat, glm::dvec3(0, 0, 2));
  EXPECT_EQ(s.camera.window_distance, 2.0);
  EXPECT_EQ(s.camera.window_width, 3.0);
  EXPECT_FALSE(s.camera.window_height.has_value());
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.lights[0].position, glm::dvec3(1, 2, 3));
  EXPECT_EQ(s.lights[0].ambient, glm::dvec3(2.0));  // lights may exceed 1
  EXPECT_EQ(s.width, 320);
  EXPECT_EQ(s.height, 200);
}

TEST(SceneJson, EmptyLightListMeansNoLightAbsentMeansDefault) {
  EXPECT_TRUE(ParseScene(R"({"ellipsoids":[], "lights":[]})", "x.json").lights.empty());
  EXPECT_EQ(ParseScene(R"({"ellipsoids":[]})", "x.json").lights.size(), 1u);
}

TEST(SceneJson, EmptySceneIsValid) {
  EXPECT_EQ(ParseScene("[]", "x.json").ellipsoids.size(), 0u);
}

TEST(SceneJson, UnknownKeysWarnOnce) {
  const Scene s = ParseScene(R"({"ellipsoids":[{"x":0,"y":0,"z":0,"a":1,"b":1,"c":1,
    "ambient":[0,0,0],"diffuse":[0,0,0],"specular":[0,0,0],"n":1,"colour":3}],"fog":1})",
                             "w.json");
  ASSERT_EQ(s.warnings.size(), 2u);
  EXPECT_EQ(s.warnings[0], "w.json: warning: ellipsoids[0].colour: unknown key ignored");
  EXPECT_EQ(s.warnings[1], "w.json: warning: fog: unknown key ignored");
}

struct BadCase {
  const char* name;
  std::string json;
  std::string message;  // the whole one-line error
};

std::string WithEllipsoid(const std::string& replace_from, const std::string& replace_to) {
  std::string e = test::Element(0.5, 0.5, 0.5, 0.1, 0.1, 0.1);
  const auto pos = e.find(replace_from);
  e.replace(pos, replace_from.size(), replace_to);
  return "[" + test::Element(0.1, 0.1, 0.1, 0.1, 0.1, 0.1) + "," + e + "]";
}

std::string WithCamera(const std::string& camera) {
  return R"({"ellipsoids":[], "camera":)" + camera + "}";
}

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class SceneJsonBad : public testing::TestWithParam<BadCase> {};

TEST_P(SceneJsonBad, OneLineNamingFileElementAndField) {
  const BadCase& c = GetParam();
  try {
    ParseScene(c.json, "scene.json");
    FAIL() << "accepted: " << c.json;
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()), c.message);
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

const BadCase kBadCases[] = {
    {"NegativeRadius", WithEllipsoid("\"b\":0.100000", "\"b\":-0.1"),
     "scene.json: ellipsoids[1].b: must be a positive finite number, got -0.1"},
    {"ZeroRadius", WithEllipsoid("\"a\":0.100000", "\"a\":0"),
     "scene.json: ellipsoids[1].a: must be a positive finite number, got 0"},
    {"HugeNumberIsNotFinite", WithEllipsoid("\"x\":0.500000", "\"x\":1e999"),
     "scene.json: number overflow parsing '1e999' (numbers must be finite)"},
    {"MissingField", WithEllipsoid("\"c\":0.100000,", ""),
     "scene.json: ellipsoids[1].c: missing required field"},
    {"WrongType", WithEllipsoid("\"y\":0.500000", "\"y\":\"half\""),
     "scene.json: ellipsoids[1].y: must be a number, got \"half\""},
    {"BoolIsNotANumber", WithEllipsoid("\"y\":0.500000", "\"y\":true"),
     "scene.json: ellipsoids[1].y: must be a number, got true"},
    {"ShortArray", WithEllipsoid("\"diffuse\":[0.5,0.5,0.5]", "\"diffuse\":[0.5,0.5]"),
     "scene.json: ellipsoids[1].diffuse: must be an array of 3 numbers, got [0.5,0.5]"},
    {"ArrayOfStrings", WithEllipsoid("\"diffuse\":[0.5,0.5,0.5]", "\"diffuse\":[0.5,\"a\",1]"),
     "scene.json: ellipsoids[1].diffuse[1]: must be a number, got \"a\""},
    {"ColourAboveOne", WithEllipsoid("\"diffuse\":[0.5,0.5,0.5]", "\"diffuse\":[0.5,1.5,1]"),
     "scene.json: ellipsoids[1].diffuse[1]: must be in [0,1], got 1.5"},
    {"ColourBelowZero", WithEllipsoid("\"ambient\":[0.1,0.1,0.1]", "\"ambient\":[0,0,-0.25]"),
     "scene.json: ellipsoids[1].ambient[2]: must be in [0,1], got -0.25"},
    {"NegativeExponent", WithEllipsoid("\"n\":5.000000", "\"n\":-1"),
     "scene.json: ellipsoids[1].n: must be a finite number >= 0, got -1"},
    {"ElementNotObject", "[3]", "scene.json: ellipsoids[0]: must be an object, got 3"},
    {"TopLevelScalar", "42",
     "scene.json: top level must be an array of ellipsoids or an object with \"ellipsoids\", "
     "got 42"},
    {"ExtendedWithoutEllipsoids", R"({"lights":[]})",
     "scene.json: ellipsoids: missing required field"},
    {"EllipsoidsNotArray", R"({"ellipsoids":{}})",
     "scene.json: ellipsoids: must be an array of ellipsoids, got {}"},
    {"MalformedJson", "[{\"x\": 1,,}]",
     "scene.json: parse error at line 1, column 10: syntax error while parsing object key - "
     "unexpected ','; expected string literal"},
    {"MalformedJsonLaterLine", "[\n\n  {\"x\": tru}]",
     "scene.json: parse error at line 3, column 12: syntax error while parsing value - "
     "invalid literal; last read: '\"x\": tru}'"},
    {"UpParallelToLook", WithCamera(R"({"lookat":[0,0,1],"up":[0,0,-3]})"),
     "scene.json: camera.up: must not be parallel to camera.lookat"},
    {"ZeroLookat", WithCamera(R"({"lookat":[0,0,0]})"),
     "scene.json: camera.lookat: must be a non-zero vector, got [0,0,0]"},
    {"ZeroUp", WithCamera(R"({"up":[0,0,0]})"),
     "scene.json: camera.up: must be a non-zero vector, got [0,0,0]"},
    {"NegativeWindowDistance", WithCamera(R"({"window_distance":-1})"),
     "scene.json: camera.window_distance: must be a positive finite number, got -1"},
    {"ZeroWindowWidth", WithCamera(R"({"window_width":0})"),
     "scene.json: camera.window_width: must be a positive finite number, got 0"},
    {"NegativeLight", R"({"ellipsoids":[],"lights":[{"x":0,"y":0,"z":0,"ambient":[0,0,0],
       "diffuse":[0,-1,0],"specular":[0,0,0]}]})",
     "scene.json: lights[0].diffuse[1]: must be >= 0, got -1"},
    {"LightMissingField", R"({"ellipsoids":[],"lights":[{"x":0,"y":0,"ambient":[0,0,0],
       "diffuse":[0,0,0],"specular":[0,0,0]}]})",
     "scene.json: lights[0].z: missing required field"},
    {"ImageWidthZero", R"({"ellipsoids":[],"image":{"width":0}})",
     "scene.json: image.width: must be a positive integer, got 0"},
    {"ImageHeightFraction", R"({"ellipsoids":[],"image":{"height":1.5}})",
     "scene.json: image.height: must be a positive integer, got 1.5"},
    // Hostile inputs: values whose squares overflow, repeated keys, raw bytes.
    {"RadiusWhoseSquareOverflows", WithEllipsoid("\"a\":0.100000", "\"a\":1e308"),
     "scene.json: ellipsoids[1].a: must be between 1e-30 and 1e+30, got 1e+308"},
    {"RadiusJustAboveTheLargest", WithEllipsoid("\"c\":0.100000", "\"c\":1.0000000000000002e30"),
     "scene.json: ellipsoids[1].c: must be between 1e-30 and 1e+30, got 1.0000000000000002e+30"},
    {"RadiusJustBelowTheSmallest", WithEllipsoid("\"b\":0.100000", "\"b\":9.999999999999999e-31"),
     "scene.json: ellipsoids[1].b: must be between 1e-30 and 1e+30, got 9.999999999999999e-31"},
    {"CentreBeyondTheLargest", WithEllipsoid("\"z\":0.500000", "\"z\":-1.0000000000000002e30"),
     "scene.json: ellipsoids[1].z: must be at most 1e+30 in magnitude, got -1.0000000000000002e+30"},
    {"EyeBeyondTheLargest", WithCamera(R"({"eye":[0,1e31,0]})"),
     "scene.json: camera.eye[1]: must be at most 1e+30 in magnitude, got 1e+31"},
    {"LookatBeyondTheLargest", WithCamera(R"({"lookat":[0,0,1e300]})"),
     "scene.json: camera.lookat[2]: must be at most 1e+30 in magnitude, got 1e+300"},
    {"TinyWindow", WithCamera(R"({"window_width":1e-40})"),
     "scene.json: camera.window_width: must be between 1e-30 and 1e+30, got 1e-40"},
    {"LightBeyondTheLargest", R"({"ellipsoids":[],"lights":[{"x":0,"y":0,"z":-1e200,
       "ambient":[0,0,0],"diffuse":[0,0,0],"specular":[0,0,0]}]})",
     "scene.json: lights[0].z: must be at most 1e+30 in magnitude, got -1e+200"},
    {"DuplicateKeyInAnEllipsoid", WithEllipsoid("\"y\":0.500000", "\"x\":0.2,\"y\":0.5"),
     "scene.json: line 1, column 182: duplicate key \"x\" (each key may appear once in an object)"},
    {"DuplicateTopLevelKey", R"({"ellipsoids":[],"lights":[],
  "lights":[]})",
     "scene.json: line 2, column 3: duplicate key \"lights\" (each key may appear once in an object)"},
    {"NonUtf8Key", "[{\"x\xff\xfe\":1}]",
     "scene.json: parse error at line 1, column 5: syntax error while parsing object key - "
     "invalid string: ill-formed UTF-8 byte; last read: '\"x\\xff'; expected string literal"},
    {"OnlyWhitespace", " \n\t \r\n ", "scene.json: the file is empty (no JSON value in it)"},
};

INSTANTIATE_TEST_SUITE_P(All, SceneJsonBad, testing::ValuesIn(kBadCases),
                         [](const testing::TestParamInfo<BadCase>& info) {
                           return std::string(info.param.name);
                         });

// Hostile inputs get a clear error in bounded time and memory.
TEST(SceneJson, DeepNestingIsRefusedWithoutRecursing) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  try {
    ParseScene(deep, "deep.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()),
              "deep.json: line 1, column 65: JSON nested deeper than 64 levels");
  }
  // Brackets inside strings do not count.
  EXPECT_NO_THROW(ParseScene(R"({"ellipsoids":[],"note":")" + std::string(1000, '[') + R"("})",
                             "s.json"));
}

TEST(SceneJson, HugeValuesAreDescribedNotDumped) {
  std::string big = "[[";
  for (int i = 0; i < 200000; ++i) big += (i ? ",[1,2]" : "[1,2]");
  big += "]]";
  try {
    ParseScene(big, "big.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()),
              "big.json: ellipsoids[0]: must be an object, got an array of 200000 elements");
  }
}

// The same key in different objects, or inside a string, is not a duplicate.
TEST(SceneJson, KeysRepeatOnlyAcrossObjects) {
  const std::string e = test::Element(0.5, 0.5, 0.5, 0.1, 0.1, 0.1);
  EXPECT_NO_THROW(ParseScene("[" + e + "," + e + "]", "s.json"));
  EXPECT_NO_THROW(ParseScene(R"({"ellipsoids":[],"note":"\"x\":1,\"x\":2"})", "s.json"));
}

// The range limits hold at their boundaries, in both readers.
TEST(SceneJson, RangeLimitsAreInclusive) {
  const std::string e = R"({"x":1e30,"y":-1e30,"z":0.5,"a":1e30,"b":1e-30,"c":0.1,)"
                        R"("ambient":[0,0,0],"diffuse":[1,1,1],"specular":[0,0,0],"n":0})";
  for (auto parse : {&ParseScene, &ParseSceneDom}) {
    const Scene s = parse("[" + e + "]", "s.json");
    ASSERT_EQ(s.ellipsoids.size(), 1u);
    EXPECT_EQ(s.ellipsoids.Centre(0).x, 1e30);
    EXPECT_EQ(s.ellipsoids.Axes(0).y, 1e-30);
  }
}

// An array longer than any scene is refused by the pre-scan, before nlohmann builds a DOM
// of it (16 million numbers would be a quarter of a gigabyte).
TEST(SceneJson, ArrayLongerThanTheLargestSceneIsRefusedBeforeTheDom) {
  std::string text = "[";
  text.reserve(2 * kMaxEllipsoids + 8);
  for (std::size_t i = 0; i <= kMaxEllipsoids; ++i) text += i ? ",0" : "0";
  text += "]";
  try {
    ParseScene(text, "long.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()),
              "long.json: line 1, column 33554433: array of more than 16777216 elements (the "
              "largest scene has 16777216 ellipsoids)");
  }
}

// Past kMaxDomBytes the general reader refuses at once, instead of building a DOM ten
// times the file; trailing whitespace does not count.
TEST(SceneJson, GeneralReaderRefusesFilesBeyondItsLimit) {
  std::string text = R"({"ellipsoids":[],"pad":")";
  text.resize(kMaxDomBytes + 16, ' ');
  text += "\"}";
  try {
    ParseScene(text, "big.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("256 MiB is more than the general JSON reader takes"),
              std::string::npos)
        << e.what();
  }
  std::string padded = R"({"ellipsoids":[]})";
  padded.resize(kMaxDomBytes + 16, ' ');
  EXPECT_NO_THROW(ParseScene(padded, "padded.json"));
}

// The largest scene is accepted; one more ellipsoid is refused with the limit in the message.
TEST(SceneJson, SceneSizeLimitIsExact) {
  EXPECT_NO_THROW(CheckSceneSize(kMaxEllipsoids, "s.json"));
  try {
    CheckSceneSize(kMaxEllipsoids + 1, "s.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()), "s.json: ellipsoids: holds 16777217 ellipsoids, more than "
                                     "the largest scene, 16777216");
  }
}

TEST(SceneJson, UnreadableFileNamesTheFile) {
  try {
    LoadScene("/nonexistent/scene.json");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/nonexistent/scene.json: cannot read: No such file or directory");
  }
}

TEST(SceneJson, DirectoryIsNotAScene) {
  EXPECT_THROW(LoadScene(test::SourceDir() + "/scenes"), SceneError);
}

}  // namespace
}  // namespace ell
