// Scene loader: nlohmann::json DOM, every check of docs/scene-format.md "Validation", defaults from
// docs/contract.md "The view". The loader only reads and checks; nothing is derived here.
#include "src/scene/scene_json.h"

#include "src/scene/fast_reader.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <thread>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <unordered_set>
#include <vector>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

namespace ell {

namespace {

using nlohmann::json;

std::string Join(const std::string& file, const std::string& path, const std::string& msg) {
  return path.empty() ? file + ": " + msg : file + ": " + path + ": " + msg;
}

// A short rendering of a JSON value for "got ..." in messages.
// A short rendering of a value for "got ..." in messages, in bounded time and memory: small
// flat containers are printed, big or nested ones described (dumping a gigabyte array, or
// recursing through deep nesting, to print forty characters would be neither).
std::string Shown(const json& v) {
  if (v.is_structured()) {
    bool flat = v.size() <= 8;
    for (auto it = v.begin(); flat && it != v.end(); ++it) flat = !it->is_structured();
    if (!flat)
      return (v.is_array() ? "an array of " : "an object of ") + std::to_string(v.size()) +
             (v.is_array() ? " elements" : " keys");
  }
  std::string s = v.dump();
  constexpr std::size_t kMax = 40;
  if (s.size() > kMax) s = s.substr(0, kMax) + "...";
  return s;
}

// Raw input bytes quoted in a message (nlohmann's "last read: '...'"), made printable:
// control characters and bytes outside ASCII become \xNN, so a non-UTF-8 key cannot put
// garbage on the user's terminal.
std::string Printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

// One pass over the text before the DOM is built, in bounded memory (a key set per open
// object, at most kMaxNesting of them), refusing what the DOM would take badly or hide:
// - nesting deeper than kMaxNesting (scenes nest three levels; nlohmann's parser is
//   iterative, but printing or walking a 100000-level value would recurse that deep);
// - a key repeated in one object (nlohmann keeps the last silently: "x" given twice is a
//   typo the user should hear about), compared as written, escapes and all;
// - an array of more than kMaxEllipsoids elements (no valid scene has one), before the
//   DOM would allocate it.
// Strings are skipped so brackets and commas inside them do not count.
constexpr int kMaxNesting = 64;

void CheckStructure(std::string_view text, const std::string& source) {
  struct Level {
    bool object;
    bool expect_key;  // objects: the next string is a key
    std::size_t elements;
    std::unordered_set<std::string_view> keys;
  };
  std::vector<Level> levels;
  int line = 1;
  std::size_t line_start = 0;
  auto fail = [&](std::size_t i, const std::string& msg) {
    throw SceneError(source, "",
                     "line " + std::to_string(line) + ", column " +
                         std::to_string(i - line_start + 1) + ": " + msg);
  };
  bool closed = false;  // the top-level array or object has ended
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    // After the scene's value only whitespace may follow; nlohmann refuses most trailing
    // bytes but stops reading at a NUL byte.
    if (closed && c != ' ' && c != '\t' && c != '\r' && c != '\n')
      fail(i, c == '\0' ? "a NUL byte after the end of the JSON value"
                        : "unexpected content after the end of the JSON value");
    if (c == '\0') fail(i, "a NUL byte (JSON text holds none)");
    if (c == '"') {
      const std::size_t start = i + 1;
      for (++i; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') ++i;
      if (i >= text.size()) return;  // unterminated: the parser names it
      if (!levels.empty() && levels.back().object && levels.back().expect_key) {
        Level& l = levels.back();
        l.expect_key = false;
        const std::string_view key = text.substr(start, i - start);
        if (!l.keys.insert(key).second) {
          std::string shown(key.substr(0, 40));
          fail(start - 1, "duplicate key \"" + Printable(shown) + (key.size() > 40 ? "..." : "") +
                              "\" (each key may appear once in an object)");
        }
      }
    } else if (c == '\n') {
      ++line, line_start = i + 1;
    } else if (c == '[' || c == '{') {
      if (levels.size() >= std::size_t(kMaxNesting))
        fail(i, "JSON nested deeper than " + std::to_string(kMaxNesting) + " levels");
      levels.push_back({c == '{', c == '{', 0, {}});
    } else if (c == ']' || c == '}') {
      if (!levels.empty()) {
        levels.pop_back();
        closed = levels.empty();
      }
    } else if (c == ',' && !levels.empty()) {
      Level& l = levels.back();
      l.expect_key = l.object;
      if (!l.object && ++l.elements >= kMaxEllipsoids)
        fail(i, "array of more than " + std::to_string(kMaxEllipsoids) +
                    " elements (the largest scene has " + std::to_string(kMaxEllipsoids) +
                    " ellipsoids)");
    }
  }
}

std::string Number(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

}  // namespace

bool UpAcrossLook(const glm::dvec3& lookat, const glm::dvec3& up) {
  // Relative to the vectors' lengths, so it does not depend on their scale.
  const double cross = glm::length(glm::cross(lookat, up));
  return cross > 1e-12 * glm::length(lookat) * glm::length(up);
}

namespace {

class Reader {
 public:
  Reader(std::string file, Scene& scene) : file_(std::move(file)), scene_(scene) {}

  [[noreturn]] void Fail(const std::string& path, const std::string& msg) const {
    throw SceneError(file_, path, msg);
  }

  void CheckCount(std::size_t count) const { CheckSceneSize(count, file_); }

  void Warn(const std::string& path, const std::string& msg) {
    scene_.warnings.push_back(file_ + ": warning: " + path + ": " + msg);
  }

  // Warns about every key of `obj` not in `known`.
  void WarnUnknown(const json& obj, const std::string& path,
                   std::initializer_list<const char*> known) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool found = false;
      for (const char* k : known) found = found || it.key() == k;
      if (!found) Warn(Child(path, it.key()), "unknown key ignored");
    }
  }

  static std::string Child(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  const json& Require(const json& obj, const std::string& path, const char* key) const {
    auto it = obj.find(key);
    if (it == obj.end()) Fail(Child(path, key), "missing required field");
    return *it;
  }

  void RequireObject(const json& v, const std::string& path) const {
    if (!v.is_object()) Fail(path, "must be an object, got " + Shown(v));
  }

  double FiniteNumber(const json& v, const std::string& path) const {
    // bool is not a number here even though nlohmann could convert it.
    if (!v.is_number()) Fail(path, "must be a number, got " + Shown(v));
    double x = v.get<double>();
    if (!std::isfinite(x)) Fail(path, "must be a finite number, got " + Shown(v));
    return x;
  }

  // A position or direction component: finite and at most kMaxCoordinate in magnitude.
  double Coordinate(const json& v, const std::string& path) const {
    const double x = FiniteNumber(v, path);
    if (!(std::abs(x) <= kMaxCoordinate))
      Fail(path, "must be at most 1e+30 in magnitude, got " + Shown(v));
    return x;
  }

  // A length: positive, within [kMinLength, kMaxLength].
  double Positive(const json& v, const std::string& path) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0.0))
      Fail(path, "must be a positive finite number, got " + Shown(v));
    const double x = v.get<double>();
    if (!(x >= kMinLength && x <= kMaxLength))
      Fail(path, "must be between 1e-30 and 1e+30, got " + Shown(v));
    return x;
  }

  double NonNegative(const json& v, const std::string& path) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() >= 0.0))
      Fail(path, "must be a finite number >= 0, got " + Shown(v));
    return v.get<double>();
  }

  // Three finite numbers; a position's (`position`) also within kMaxCoordinate.
  glm::dvec3 Vec3(const json& v, const std::string& path, bool position = false) const {
    if (!v.is_array() || v.size() != 3)
      Fail(path, "must be an array of 3 numbers, got " + Shown(v));
    glm::dvec3 r;
    for (int k = 0; k < 3; ++k) {
      const std::string p = path + "[" + std::to_string(k) + "]";
      r[k] = position ? Coordinate(v[k], p) : FiniteNumber(v[k], p);
    }
    return r;
  }

  glm::dvec3 Position(const json& v, const std::string& path) const { return Vec3(v, path, true); }

  // Reflectances: each component in [0,1].
  glm::dvec3 Reflectance(const json& v, const std::string& path) const {
    glm::dvec3 r = Vec3(v, path);
    for (int k = 0; k < 3; ++k)
      if (!(r[k] >= 0.0 && r[k] <= 1.0))
        Fail(path + "[" + std::to_string(k) + "]", "must be in [0,1], got " + Number(r[k]));
    return r;
  }

  // Light colours: each component >= 0 (they may exceed 1).
  glm::dvec3 Emission(const json& v, const std::string& path) const {
    glm::dvec3 r = Vec3(v, path);
    for (int k = 0; k < 3; ++k)
      if (!(r[k] >= 0.0))
        Fail(path + "[" + std::to_string(k) + "]", "must be >= 0, got " + Number(r[k]));
    return r;
  }

  glm::dvec3 NonZero(const json& v, const std::string& path) const {
    glm::dvec3 r = Position(v, path);
    if (r == glm::dvec3(0.0)) Fail(path, "must be a non-zero vector, got " + Shown(v));
    return r;
  }

  void ReadEllipsoids(const json& list, const std::string& path) {
    if (!list.is_array()) Fail(path, "must be an array of ellipsoids, got " + Shown(list));
    CheckCount(list.size());
    Ellipsoids& out = scene_.ellipsoids;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string p = path + "[" + std::to_string(i) + "]";
      const json& e = list[i];
      RequireObject(e, p);
      const glm::dvec3 centre{Coordinate(Require(e, p, "x"), Child(p, "x")),
                              Coordinate(Require(e, p, "y"), Child(p, "y")),
                              Coordinate(Require(e, p, "z"), Child(p, "z"))};
      const glm::dvec3 axes{Positive(Require(e, p, "a"), Child(p, "a")),
                            Positive(Require(e, p, "b"), Child(p, "b")),
                            Positive(Require(e, p, "c"), Child(p, "c"))};
      Material m;
      m.ambient = Reflectance(Require(e, p, "ambient"), Child(p, "ambient"));
      m.diffuse = Reflectance(Require(e, p, "diffuse"), Child(p, "diffuse"));
      m.specular = Reflectance(Require(e, p, "specular"), Child(p, "specular"));
      m.n = NonNegative(Require(e, p, "n"), Child(p, "n"));
      WarnUnknown(e, p, {"x", "y", "z", "a", "b", "c", "ambient", "diffuse", "specular", "n"});
      out.Add(centre, axes, m);
    }
  }

  void ReadLights(const json& list) {
    if (!list.is_array()) Fail("lights", "must be an array of lights, got " + Shown(list));
    scene_.lights.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string p = "lights[" + std::to_string(i) + "]";
      const json& l = list[i];
      RequireObject(l, p);
      PointLight light;
      light.position = {Coordinate(Require(l, p, "x"), Child(p, "x")),
                        Coordinate(Require(l, p, "y"), Child(p, "y")),
                        Coordinate(Require(l, p, "z"), Child(p, "z"))};
      light.ambient = Emission(Require(l, p, "ambient"), Child(p, "ambient"));
      light.diffuse = Emission(Require(l, p, "diffuse"), Child(p, "diffuse"));
      light.specular = Emission(Require(l, p, "specular"), Child(p, "specular"));
      WarnUnknown(l, p, {"x", "y", "z", "ambient", "diffuse", "specular"});
      scene_.lights.push_back(light);
    }
  }

  void ReadCamera(const json& c) {
    RequireObject(c, "camera");
    Camera& cam = scene_.camera;
    if (c.contains("eye")) cam.eye = Position(c["eye"], "camera.eye");
    if (c.contains("lookat")) cam.lookat = NonZero(c["lookat"], "camera.lookat");
    if (c.contains("up")) cam.up = NonZero(c["up"], "camera.up");
    if (c.contains("window_distance"))
      cam.window_distance = Positive(c["window_distance"], "camera.window_distance");
    if (c.contains("window_width"))
      cam.window_width = Positive(c["window_width"], "camera.window_width");
    if (c.contains("window_height"))
      cam.window_height = Positive(c["window_height"], "camera.window_height");
    if (!UpAcrossLook(cam.lookat, cam.up))
      Fail("camera.up", "must not be parallel to camera.lookat");
    WarnUnknown(c, "camera",
                {"eye", "lookat", "up", "window_distance", "window_width", "window_height"});
  }

  // Keyframes: each key's absent eye, lookat or up is the camera's (read before it).
  void ReadCameraPath(const json& list) {
    if (!list.is_array() || list.empty())
      Fail("camera_path", "must be a non-empty array of keyframes, got " + Shown(list));
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string p = "camera_path[" + std::to_string(i) + "]";
      const json& k = list[i];
      RequireObject(k, p);
      const Camera& cam = scene_.camera;
      CameraKey key{cam.eye, cam.lookat, cam.up};
      if (k.contains("eye")) key.eye = Position(k["eye"], Child(p, "eye"));
      if (k.contains("lookat")) key.lookat = NonZero(k["lookat"], Child(p, "lookat"));
      if (k.contains("up")) key.up = NonZero(k["up"], Child(p, "up"));
      if (!UpAcrossLook(key.lookat, key.up))
        Fail(Child(p, "up"), "must not be parallel to " + p + ".lookat");
      WarnUnknown(k, p, {"eye", "lookat", "up"});
      scene_.camera_path.push_back(key);
    }
  }

  int ImageSize(const json& v, const std::string& path) const {
    if (!v.is_number_integer() || v.get<long long>() <= 0 || v.get<long long>() > (1 << 30))
      Fail(path, "must be a positive integer, got " + Shown(v));
    return static_cast<int>(v.get<long long>());
  }

  void ReadImage(const json& im) {
    RequireObject(im, "image");
    if (im.contains("width")) scene_.width = ImageSize(im["width"], "image.width");
    if (im.contains("height")) scene_.height = ImageSize(im["height"], "image.height");
    WarnUnknown(im, "image", {"width", "height"});
  }

  void Read(const json& root) {
    if (root.is_array()) {  // class format
      ReadEllipsoids(root, "ellipsoids");
      return;
    }
    if (!root.is_object())
      Fail("", "top level must be an array of ellipsoids or an object with \"ellipsoids\", got " +
                   Shown(root));
    ReadEllipsoids(Require(root, "", "ellipsoids"), "ellipsoids");
    if (root.contains("camera")) ReadCamera(root["camera"]);
    if (root.contains("camera_path")) ReadCameraPath(root["camera_path"]);
    if (root.contains("lights")) ReadLights(root["lights"]);
    if (root.contains("image")) ReadImage(root["image"]);
    WarnUnknown(root, "", {"ellipsoids", "camera", "camera_path", "lights", "image"});
  }

 private:
  std::string file_;
  Scene& scene_;
};

}  // namespace

void CheckSceneSize(std::size_t count, const std::string& source) {
  if (count > kMaxEllipsoids)
    throw SceneError(source, "ellipsoids",
                     "holds " + std::to_string(count) + " ellipsoids, more than the largest "
                     "scene, " + std::to_string(kMaxEllipsoids));
}

SceneError::SceneError(std::string file, std::string path, std::string message)
    : std::runtime_error(Join(file, path, message)),
      file_(std::move(file)),
      path_(std::move(path)),
      message_(std::move(message)) {}

Scene ParseSceneDom(std::string_view text, const std::string& source) {
  // Trailing whitespace is dropped: nlohmann's lexer keeps every byte of the token it is
  // reading, and a run of whitespace at the end is one such "token" (a file of spaces took
  // four times its size). Leading whitespace stays, so line and column numbers stay right.
  const std::size_t last = text.find_last_not_of(" \t\r\n");
  if (last == std::string_view::npos)
    throw SceneError(source, "", "the file is empty (no JSON value in it)");
  text = text.substr(0, last + 1);
  if (text.size() > kMaxDomBytes)
    throw SceneError(source, "",
                     std::to_string(text.size() >> 20) + " MiB is more than the general JSON "
                     "reader takes (" + std::to_string(kMaxDomBytes >> 20) + " MiB: its DOM "
                     "needs about ten times the file); larger scenes must be valid "
                     "class-format files (a top-level array of ellipsoids with their ten keys), "
                     "which the fast reader loads, and this one is not");
  CheckStructure(text, source);
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // nlohmann's message already says "parse error at line L, column C: ..."; drop its
    // "[json.exception.parse_error.101] " prefix.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); msg.rfind("[json.exception", 0) == 0 && pos != std::string::npos)
      msg = msg.substr(pos + 2);
    throw SceneError(source, "", Printable(msg));
  } catch (const json::out_of_range& e) {
    // 406: a number too large for a double ("1e999"); nlohmann gives no position for it.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); pos != std::string::npos) msg = msg.substr(pos + 2);
    throw SceneError(source, "", msg + " (numbers must be finite)");
  }
  return ReadSceneJson(root, source);
}

Scene ReadSceneJson(const json& root, const std::string& source) {
  Scene scene;
  scene.source = source;
  Reader(source, scene).Read(root);
  return scene;
}

Scene ParseScene(std::string_view text, const std::string& source) {
  Scene scene;
  scene.source = source;
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  if (ReadClassFormatFast(text.data(), text.data() + text.size(), scene.ellipsoids, threads)) {
    CheckSceneSize(scene.ellipsoids.size(), source);
    return scene;
  }
  return ParseSceneDom(text, source);
}

namespace {

// A read-only mapping of a whole file, populated up front (one batch of page-cache
// mappings instead of a fault per page).
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      throw SceneReadError(path, "", std::string("cannot read: ") + std::strerror(errno));
    struct stat st {};
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw SceneReadError(path, "", "cannot read: not a regular file");
    }
    size_ = std::size_t(st.st_size);
    if (size_ > 0) {
      void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (p == MAP_FAILED) {
        const int err = errno;
        ::close(fd);
        throw SceneReadError(path, "", std::string("cannot read: ") + std::strerror(err));
      }
      data_ = static_cast<const char*>(p);
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_) munmap(const_cast<char*>(data_), size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view text() const { return {data_ ? data_ : "", size_}; }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace

Scene LoadScene(const std::string& path) {
  if (path == "-") {
    std::string text;
    char buf[1 << 16];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, stdin)) text.append(buf, n);
    if (std::ferror(stdin))
      throw SceneReadError(kStdinName, "", std::string("cannot read: ") + std::strerror(errno));
    return ParseScene(text, kStdinName);
  }
  const MappedFile file(path);
  return ParseScene(file.text(), path);
}

}  // namespace ell
