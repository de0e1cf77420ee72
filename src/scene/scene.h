// The validated contents of a scene file (SPEC.md "Scene file"), nothing derived.
// Ellipsoid geometry is stored structure-of-arrays so the plan can stream it; materials
// and lights are small records. Everything is double: the scene's values are exact inputs.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "kernels/huge_pages.h"

namespace ell {

struct Material {
  glm::dvec3 ambient{0.0};
  glm::dvec3 diffuse{0.0};
  glm::dvec3 specular{0.0};
  double n = 1.0;  // specular exponent
};

// Geometry in SoA form: centre (cx, cy, cz) and semi-axes (ra, rb, rc) along world x, y, z.
struct Ellipsoids {
  BigVector<double> cx, cy, cz;
  BigVector<double> ra, rb, rc;
  BigVector<Material> material;

  std::size_t size() const { return cx.size(); }
  glm::dvec3 Centre(std::size_t i) const { return {cx[i], cy[i], cz[i]}; }
  glm::dvec3 Axes(std::size_t i) const { return {ra[i], rb[i], rc[i]}; }
  void Add(const glm::dvec3& centre, const glm::dvec3& axes, const Material& m) {
    cx.push_back(centre.x), cy.push_back(centre.y), cz.push_back(centre.z);
    ra.push_back(axes.x), rb.push_back(axes.y), rc.push_back(axes.z);
    material.push_back(m);
  }
};

struct PointLight {
  glm::dvec3 position{0.5, 0.5, -2.0};
  glm::dvec3 ambient{1.0};
  glm::dvec3 diffuse{1.0};
  glm::dvec3 specular{1.0};
};

// SPEC.md "Default view". `lookat` is a direction, not a target point.
struct Camera {
  glm::dvec3 eye{0.5, 0.5, -0.5};
  glm::dvec3 lookat{0.0, 0.0, 1.0};
  glm::dvec3 up{0.0, -1.0, 0.0};
  double window_distance = 0.5;
  std::optional<double> window_width;   // absent: derived from the image aspect
  std::optional<double> window_height;  // absent: derived from the image aspect
};

struct Scene {
  std::string source;  // file name used in messages
  Ellipsoids ellipsoids;
  Camera camera;
  std::vector<PointLight> lights = std::vector<PointLight>(1);  // absent key: one default light
  std::optional<int> width, height;              // the scene's "image", if given
  std::vector<std::string> warnings;             // unknown keys, one line each
};

// SPEC.md default image size, used when neither the command line nor the scene gives one.
inline constexpr int kDefaultImageSize = 512;

// Magnitudes the renderer accepts (SPEC.md asks only for finite values): coordinates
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
