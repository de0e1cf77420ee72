// Scene loader: nlohmann::json DOM, every check of SPEC.md "Validation", defaults from
// SPEC.md "Default view". The loader only reads and checks; nothing is derived here.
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
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <simdjson.h>

namespace ell {

Scene ParseSceneDom(std::string_view text, const std::string& source);
void CheckSceneSize(std::size_t count, const std::string& source);

namespace {

using nlohmann::json;

std::string Join(const std::string& file, const std::string& path, const std::string& msg) {
  return path.empty() ? file + ": " + msg : file + ": " + path + ": " + msg;
}

// A short rendering of a JSON value for "got ..." in messages.
std::string Shown(const json& v) {
  std::string s = v.dump();
  constexpr std::size_t kMax = 40;
  if (s.size() > kMax) s = s.substr(0, kMax) + "...";
  return s;
}

std::string Number(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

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

  double Positive(const json& v, const std::string& path) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0.0))
      Fail(path, "must be a positive finite number, got " + Shown(v));
    return v.get<double>();
  }

  double NonNegative(const json& v, const std::string& path) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() >= 0.0))
      Fail(path, "must be a finite number >= 0, got " + Shown(v));
    return v.get<double>();
  }

  glm::dvec3 Vec3(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3)
      Fail(path, "must be an array of 3 numbers, got " + Shown(v));
    glm::dvec3 r;
    for (int k = 0; k < 3; ++k) r[k] = FiniteNumber(v[k], path + "[" + std::to_string(k) + "]");
    return r;
  }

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
    glm::dvec3 r = Vec3(v, path);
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
      const glm::dvec3 centre{FiniteNumber(Require(e, p, "x"), Child(p, "x")),
                              FiniteNumber(Require(e, p, "y"), Child(p, "y")),
                              FiniteNumber(Require(e, p, "z"), Child(p, "z"))};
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
      light.position = {FiniteNumber(Require(l, p, "x"), Child(p, "x")),
                        FiniteNumber(Require(l, p, "y"), Child(p, "y")),
                        FiniteNumber(Require(l, p, "z"), Child(p, "z"))};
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
    if (c.contains("eye")) cam.eye = Vec3(c["eye"], "camera.eye");
    if (c.contains("lookat")) cam.lookat = NonZero(c["lookat"], "camera.lookat");
    if (c.contains("up")) cam.up = NonZero(c["up"], "camera.up");
    if (c.contains("window_distance"))
      cam.window_distance = Positive(c["window_distance"], "camera.window_distance");
    if (c.contains("window_width"))
      cam.window_width = Positive(c["window_width"], "camera.window_width");
    if (c.contains("window_height"))
      cam.window_height = Positive(c["window_height"], "camera.window_height");
    // Parallel test relative to the vectors' lengths, so it does not depend on their scale.
    const double cross = glm::length(glm::cross(cam.lookat, cam.up));
    if (!(cross > 1e-12 * glm::length(cam.lookat) * glm::length(cam.up)))
      Fail("camera.up", "must not be parallel to camera.lookat");
    WarnUnknown(c, "camera",
                {"eye", "lookat", "up", "window_distance", "window_width", "window_height"});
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
    if (root.contains("lights")) ReadLights(root["lights"]);
    if (root.contains("image")) ReadImage(root["image"]);
    WarnUnknown(root, "", {"ellipsoids", "camera", "lights", "image"});
  }

 private:
  std::string file_;
  Scene& scene_;
};

// Fast path for big scenes (simdjson, ~10x the nlohmann DOM on a million ellipsoids). It
// reads the ellipsoid list only when every element is exactly what SPEC.md asks for: each
// of the ten keys once, no other key, every value valid. Anything else -- a bad value, an
// unknown or repeated key, a malformed file -- returns false and the nlohmann path runs
// from the start, so every message and warning comes from one piece of code.
class FastEllipsoidReader {
 public:
  bool Read(simdjson::dom::array list, Ellipsoids& out) {
    out.cx.reserve(list.size()), out.cy.reserve(list.size()), out.cz.reserve(list.size());
    out.ra.reserve(list.size()), out.rb.reserve(list.size()), out.rc.reserve(list.size());
    out.material.reserve(list.size());
    for (simdjson::dom::element e : list) {
      simdjson::dom::object obj;
      if (e.get_object().get(obj)) return false;
      double v[7];  // x y z a b c n
      Material m;
      unsigned seen = 0;
      for (auto field : obj) {
        const std::string_view key = field.key;
        int slot = -1;
        glm::dvec3* colour = nullptr;
        if (key.size() == 1) {
          static constexpr char kKeys[] = "xyzabcn";
          const char* at = std::strchr(kKeys, key[0]);
          if (at && *at) slot = int(at - kKeys);
        } else if (key == "ambient") {
          colour = &m.ambient, slot = 7;
        } else if (key == "diffuse") {
          colour = &m.diffuse, slot = 8;
        } else if (key == "specular") {
          colour = &m.specular, slot = 9;
        }
        if (slot < 0 || (seen & (1u << slot))) return false;  // unknown or repeated key
        seen |= 1u << slot;
        if (colour) {
          if (!Reflectance(field.value, *colour)) return false;
        } else if (!Number(field.value, v[slot])) {
          return false;
        }
      }
      if (seen != (1u << 10) - 1) return false;  // a missing key
      if (!(v[3] > 0 && v[4] > 0 && v[5] > 0 && v[6] >= 0)) return false;
      m.n = v[6];
      out.Add({v[0], v[1], v[2]}, {v[3], v[4], v[5]}, m);
    }
    return true;
  }

 private:
  // A finite JSON number (not a bool), converted as nlohmann converts it.
  static bool Number(simdjson::dom::element e, double& out) {
    switch (e.type()) {
      case simdjson::dom::element_type::DOUBLE: out = double(e.get_double().value()); break;
      case simdjson::dom::element_type::INT64: out = double(e.get_int64().value()); break;
      case simdjson::dom::element_type::UINT64: out = double(e.get_uint64().value()); break;
      default: return false;
    }
    return std::isfinite(out);
  }
  static bool Reflectance(simdjson::dom::element e, glm::dvec3& out) {
    simdjson::dom::array a;
    if (e.get_array().get(a) || a.size() != 3) return false;
    int k = 0;
    for (simdjson::dom::element c : a) {
      if (!Number(c, out[k]) || !(out[k] >= 0.0 && out[k] <= 1.0)) return false;
      ++k;
    }
    return true;
  }
};

// The fast path: true with `scene` filled, or false to use the nlohmann path instead.
bool TryParseFast(const simdjson::padded_string& text, const std::string& source,
                  Scene& scene) {
  simdjson::dom::parser parser;
  simdjson::dom::element root;
  if (parser.parse(text).get(root)) return false;
  simdjson::dom::array list;
  std::string rest;  // the extended format's other keys, for the nlohmann path
  if (root.is_array()) {
    list = root.get_array().value();
  } else {
    simdjson::dom::object obj;
    if (root.get_object().get(obj)) return false;
    bool has_list = false;
    nlohmann::json others = nlohmann::json::object();
    for (auto field : obj) {
      if (field.key == "ellipsoids") {
        if (has_list || field.value.get_array().get(list)) return false;
        has_list = true;
      } else {
        if (others.contains(std::string(field.key))) return false;  // repeated key
        others[std::string(field.key)] = nlohmann::json::parse(simdjson::to_string(field.value));
      }
    }
    if (!has_list) return false;
    others["ellipsoids"] = nlohmann::json::array();
    rest = others.dump();
  }
  CheckSceneSize(list.size(), source);
  Ellipsoids ellipsoids;
  if (!FastEllipsoidReader().Read(list, ellipsoids)) return false;
  // Camera, lights and image are small: the one checking code reads them.
  scene = rest.empty() ? Scene{} : ParseSceneDom(rest, source);
  scene.source = source;
  scene.ellipsoids = std::move(ellipsoids);
  return true;
}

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
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // nlohmann's message already says "parse error at line L, column C: ..."; drop its
    // "[json.exception.parse_error.101] " prefix.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); msg.rfind("[json.exception", 0) == 0 && pos != std::string::npos)
      msg = msg.substr(pos + 2);
    throw SceneError(source, "", msg);
  } catch (const json::out_of_range& e) {
    // 406: a number too large for a double ("1e999"); nlohmann gives no position for it.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); pos != std::string::npos) msg = msg.substr(pos + 2);
    throw SceneError(source, "", msg + " (numbers must be finite)");
  }
  Scene scene;
  scene.source = source;
  Reader(source, scene).Read(root);
  return scene;
}

Scene ParseScene(std::string_view text, const std::string& source) {
  Scene scene;
  if (TryParseFast(simdjson::padded_string(text), source, scene)) return scene;
  return ParseSceneDom(text, source);
}

namespace {

// A read-only mapping of a whole file, populated up front (one batch of page-cache
// mappings instead of a fault per page).
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw SceneError(path, "", std::string("cannot read: ") + std::strerror(errno));
    struct stat st {};
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw SceneError(path, "", "cannot read: not a regular file");
    }
    size_ = std::size_t(st.st_size);
    if (size_ > 0) {
      void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (p == MAP_FAILED) {
        const int err = errno;
        ::close(fd);
        throw SceneError(path, "", std::string("cannot read: ") + std::strerror(err));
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
  const MappedFile file(path);
  const std::string_view text = file.text();
  // Class format: the hand-written reader on both cores; anything it does not accept goes
  // through ParseScene (simdjson, then nlohmann for the exact message).
  Scene scene;
  scene.source = path;
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  if (ReadClassFormatFast(text.data(), text.data() + text.size(), scene.ellipsoids, threads)) {
    CheckSceneSize(scene.ellipsoids.size(), path);
    return scene;
  }
  return ParseScene(text, path);
}

}  // namespace ell
