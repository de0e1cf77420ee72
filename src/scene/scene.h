// The validated contents of a scene file (docs/scene-format.md), nothing derived.
// Ellipsoids are two arrays of records, geometry (48 bytes) and materials (80 bytes): the
// plan streams the geometry for the screen bounds, then reads both in tile order, at random,
// where each record is one or two cache lines (six arrays of coordinates were six).
// Everything is double: the scene's values are exact inputs.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "src/base/big_vector.h"

namespace ell {

struct Material {
  glm::dvec3 ambient{0.0};
  glm::dvec3 diffuse{0.0};
  glm::dvec3 specular{0.0};
  double n = 1.0;  // specular exponent
};

// Centre and semi-axes along world x, y, z.
struct EllipsoidGeometry {
  glm::dvec3 centre{0.0};
  glm::dvec3 axes{1.0};
};
static_assert(sizeof(EllipsoidGeometry) == 6 * sizeof(double));

struct Ellipsoids {
  BigVector<EllipsoidGeometry> geometry;
  BigVector<Material> material;

  std::size_t size() const { return geometry.size(); }
  const glm::dvec3& Centre(std::size_t i) const { return geometry[i].centre; }
  const glm::dvec3& Axes(std::size_t i) const { return geometry[i].axes; }
  void Add(const glm::dvec3& centre, const glm::dvec3& axes, const Material& m) {
    geometry.push_back({centre, axes});
    material.push_back(m);
  }
};

struct PointLight {
  glm::dvec3 position{0.5, 0.5, -2.0};
  glm::dvec3 ambient{1.0};
  glm::dvec3 diffuse{1.0};
  glm::dvec3 specular{1.0};
};

// docs/contract.md "The view". `lookat` is a direction, not a target point.
struct Camera {
  glm::dvec3 eye{0.5, 0.5, -0.5};
  glm::dvec3 lookat{0.0, 0.0, 1.0};
  glm::dvec3 up{0.0, -1.0, 0.0};
  double window_distance = 0.5;
  std::optional<double> window_width;   // absent: derived from the image aspect
  std::optional<double> window_height;  // absent: derived from the image aspect
};

// A keyframe of an animation's camera path (the extended format's "camera_path").
struct CameraKey {
  glm::dvec3 eye, lookat, up;
};

struct Scene {
  std::string source;  // file name used in messages
  Ellipsoids ellipsoids;
  Camera camera;
  std::vector<CameraKey> camera_path;  // empty: no animation
  std::vector<PointLight> lights = std::vector<PointLight>(1);  // absent key: one default light
  std::optional<int> width, height;              // the scene's "image", if given
  std::vector<std::string> warnings;             // unknown keys, one line each
};

// The default image size (docs/scene-format.md), used when neither the command line nor
// the scene gives one.
inline constexpr int kDefaultImageSize = 512;

// Magnitudes the renderer accepts (the contract asks only for finite values): coordinates
// (centres, eye, lights, lookat, up) at most 1e30 in magnitude, lengths (radii, window
// sizes and distance) within [1e-30, 1e30]. Within them every product the plan forms in
// double (|o'|^2 with o' = (E - C) / A, |d' x o'|^2, ...) stays finite; beyond them a
// scene would render as silent NaN. Out of range is a loader error, like a negative radius.
inline constexpr double kMaxCoordinate = 1e30;
inline constexpr double kMinLength = 1e-30;
inline constexpr double kMaxLength = 1e30;

// Largest file the general JSON reader (extended format, or any file with an error)
// parses: its DOM takes about ten times the file. Class-format scenes of any size up to
// kMaxEllipsoids go through the fast reader, which keeps no DOM.
inline constexpr std::size_t kMaxDomBytes = std::size_t(256) << 20;

// Largest scene accepted: ellipsoid indices travel as 32-bit integers through the kernels,
// and 2^24 ellipsoids are 2.3 GB of class-format JSON.
inline constexpr std::size_t kMaxEllipsoids = std::size_t(1) << 24;

}  // namespace ell
