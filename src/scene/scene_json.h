// Loading and validating scene files (docs/scene-format.md).
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "src/scene/scene.h"

namespace ell {

// A bad scene: which file, where in it (a JSON path such as "ellipsoids[2].b", possibly
// empty) and what is wrong. what() is the one line the CLI prints:
//   scene.json: ellipsoids[2].b: must be a positive finite number, got -0.1
class SceneError : public std::runtime_error {
 public:
  SceneError(std::string file, std::string path, std::string message);
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_, path_, message_;
};

// A scene file or standard input that could not be read (as opposed to one whose content
// is wrong): the library reports it as an I/O error.
class SceneReadError : public SceneError {
 public:
  using SceneError::SceneError;
};

// Parses scene text; `source` names it in messages. Throws SceneError. A valid class-format
// scene goes through the fast reader (src/scene/fast_reader.h); anything it does not accept
// (the extended format, an error, an unknown key) is parsed by the nlohmann reader
// (ParseSceneDom), which gives every message and warning.
Scene ParseScene(std::string_view text, const std::string& source);

// The nlohmann DOM reader alone (for tests comparing the two paths).
Scene ParseSceneDom(std::string_view text, const std::string& source);

// A scene held as a JSON value (built in code: the library's SceneDescription), read and
// checked as a file's text is by the general reader. Throws SceneError.
Scene ReadSceneJson(const nlohmann::json& root, const std::string& source);

// Whether `up` is far enough from parallel to `lookat` for a camera basis (relative to their
// lengths). The loader refuses a camera or keyframe without it.
bool UpAcrossLook(const glm::dvec3& lookat, const glm::dvec3& up);

// Throws SceneError when `count` ellipsoids exceed kMaxEllipsoids (the DOM reader calls it
// before storing any, the fast reader once it has read the file; a longer array never
// reaches the DOM: the pre-scan refuses it).
void CheckSceneSize(std::size_t count, const std::string& source);

// Reads and parses a file, or standard input when `path` is "-" (named kStdinName in
// messages). Throws SceneError (unreadable file, bad JSON, bad values).
inline constexpr const char* kStdinName = "<stdin>";
Scene LoadScene(const std::string& path);

}  // namespace ell
