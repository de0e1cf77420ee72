#include "src/scene/camera_path.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "src/scene/scene_json.h"

namespace ell {

Camera CameraAt(const Scene& scene, int frame, int frames) {
  const std::vector<CameraKey>& path = scene.camera_path;
  if (path.empty()) throw std::invalid_argument(scene.source + ": the scene has no camera_path");
  if (frames < 1 || frame < 0 || frame >= frames)
    throw std::invalid_argument("frame " + std::to_string(frame) + " of " +
                                std::to_string(frames) + " is out of range");
  const std::size_t keys = path.size();
  // Where the frame falls along the keys: key i at frame i (frames - 1) / (keys - 1).
  const double s = frames > 1 ? double(frame) * double(keys - 1) / double(frames - 1) : 0.0;
  const std::size_t i = std::min(keys > 1 ? keys - 2 : 0, std::size_t(std::floor(s)));
  const double f = keys > 1 ? s - double(i) : 0.0;
  const CameraKey& a = path[i];
  const CameraKey& b = path[std::min(i + 1, keys - 1)];
  // (1 - f) a + f b: exactly a at f = 0 and b at f = 1, so every keyframe's frame sees it.
  auto mix = [f](const glm::dvec3& p, const glm::dvec3& q) { return (1.0 - f) * p + f * q; };
  Camera camera = scene.camera;
  camera.eye = mix(a.eye, b.eye);
  camera.lookat = mix(a.lookat, b.lookat);
  camera.up = mix(a.up, b.up);
  const std::string where = "camera_path, frame " + std::to_string(frame) + " of " +
                            std::to_string(frames);
  if (camera.lookat == glm::dvec3(0.0))
    throw SceneError(scene.source, where, "the interpolated lookat is zero");
  if (camera.up == glm::dvec3(0.0))
    throw SceneError(scene.source, where, "the interpolated up is zero");
  if (!UpAcrossLook(camera.lookat, camera.up))
    throw SceneError(scene.source, where, "the interpolated up is parallel to lookat");
  return camera;
}

}  // namespace ell
