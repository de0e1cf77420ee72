#include "src/scene/random_scene.h"

#include <cmath>
#include <random>

namespace ell {

Scene RandomScene(std::uint32_t seed, std::size_t count, const RandomSceneOptions& o) {
  std::mt19937 rng(seed);
  auto uniform = [&rng] { return double(rng() >> 8) * (1.0 / 16777216.0); };  // [0, 1)
  auto log_uniform = [&](double lo, double hi) {
    return lo * std::exp(std::log(hi / lo) * uniform());
  };
  Scene s;
  s.source = "random(" + std::to_string(seed) + ", " + std::to_string(count) + ")";
  for (std::size_t i = 0; i < count; ++i) {
    // The draws one statement each, z before y before x: a constructor's arguments are
    // evaluated in an order C++ leaves open (GCC right to left, clang left to right), and a
    // seed must give the same scene whichever compiler built the program (this is GCC's
    // order, the benchmarks' scenes since they began).
    const double uz = uniform(), uy = uniform(), ux = uniform();
    const glm::dvec3 centre = o.box_min + (o.box_max - o.box_min) * glm::dvec3(ux, uy, uz);
    const double az = log_uniform(o.min_radius, o.max_radius);
    const double ay = log_uniform(o.min_radius, o.max_radius);
    const double ax = log_uniform(o.min_radius, o.max_radius);
    const glm::dvec3 axes(ax, ay, az);
    Material m;
    m.ambient = glm::dvec3(0.1 * uniform());
    m.diffuse = {uniform(), uniform(), uniform()};
    m.specular = glm::dvec3(0.5 * uniform());
    m.n = std::floor(1.0 + 30.0 * uniform());
    s.ellipsoids.Add(centre, axes, m);
  }
  return s;
}

}  // namespace ell
