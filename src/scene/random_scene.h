// Seeded random scenes for tests and benchmarks: ellipsoids uniform in a box, semi-axes
// log-uniform in [min_radius, max_radius] (so sizes span decades), random materials.
// Deterministic for a seed on every platform (mt19937 and our own conversion to [0,1)).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "src/scene/scene.h"

namespace ell {

struct RandomSceneOptions {
  double min_radius = 0.01;
  double max_radius = 0.2;
  glm::dvec3 box_min{0.0}, box_max{1.0};
};

Scene RandomScene(std::uint32_t seed, std::size_t count, const RandomSceneOptions& options = {});

// The benchmarks' workload families, seeded and in shuffled file order:
// kUniform, `count` ellipsoids uniform in the unit box with a mean radius of 0.6 / sqrt(count);
// kDeepOverlap, thin discs facing the eye, each covering most of the frame, at increasing
// depths; kNeedles, 0.6 long and 0.002 thick, along x or y, at random depths; kClustered,
// tiny ellipsoids in a few percent of the frame.
enum class SceneFamily { kUniform, kDeepOverlap, kNeedles, kClustered };
Scene WorkloadScene(SceneFamily family, std::uint32_t seed, std::size_t count);
// "uniform", "deep", "needles", "clustered"; ParseSceneFamily throws std::invalid_argument
// for any other name.
const char* SceneFamilyName(SceneFamily family);
SceneFamily ParseSceneFamily(const std::string& name);

}  // namespace ell
