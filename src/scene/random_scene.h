// Seeded random scenes for tests and benchmarks: ellipsoids uniform in a box, semi-axes
// log-uniform in [min_radius, max_radius] (so sizes span decades), random materials.
// Deterministic for a seed on every platform (mt19937 and our own conversion to [0,1)).
#pragma once

#include <cstddef>
#include <cstdint>

#include "src/scene/scene.h"

namespace ell {

struct RandomSceneOptions {
  double min_radius = 0.01;
  double max_radius = 0.2;
  glm::dvec3 box_min{0.0}, box_max{1.0};
};

Scene RandomScene(std::uint32_t seed, std::size_t count, const RandomSceneOptions& options = {});

}  // namespace ell
