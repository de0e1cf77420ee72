#include "src/scene/random_scene.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

namespace ell {
namespace {

// Draws in [0, 1), the same on every platform (mt19937 and our own conversion).
class Draws {
 public:
  explicit Draws(std::uint32_t seed) : rng_(seed) {}
  double Uniform() { return double(rng_() >> 8) * (1.0 / 16777216.0); }
  double LogUniform(double lo, double hi) { return lo * std::exp(std::log(hi / lo) * Uniform()); }
  // An index in [0, n), n > 0.
  std::size_t Index(std::size_t n) { return std::size_t(Uniform() * double(n)) % n; }
  // A random material (RandomScene's).
  Material RandomMaterial() {
    Material m;
    m.ambient = glm::dvec3(0.1 * Uniform());
    m.diffuse = {Uniform(), Uniform(), Uniform()};
    m.specular = glm::dvec3(0.5 * Uniform());
    m.n = std::floor(1.0 + 30.0 * Uniform());
    return m;
  }

 private:
  std::mt19937 rng_;
};

}  // namespace

Scene RandomScene(std::uint32_t seed, std::size_t count, const RandomSceneOptions& o) {
  Draws draw(seed);
  Scene s;
  s.source = "random(" + std::to_string(seed) + ", " + std::to_string(count) + ")";
  for (std::size_t i = 0; i < count; ++i) {
    // The draws one statement each, z before y before x: a constructor's arguments are
    // evaluated in an order C++ leaves open (GCC right to left, clang left to right), and a
    // seed must give the same scene whichever compiler built the program (this is GCC's
    // order, the benchmarks' scenes since they began).
    const double uz = draw.Uniform(), uy = draw.Uniform(), ux = draw.Uniform();
    const glm::dvec3 centre = o.box_min + (o.box_max - o.box_min) * glm::dvec3(ux, uy, uz);
    const double az = draw.LogUniform(o.min_radius, o.max_radius);
    const double ay = draw.LogUniform(o.min_radius, o.max_radius);
    const double ax = draw.LogUniform(o.min_radius, o.max_radius);
    s.ellipsoids.Add(centre, glm::dvec3(ax, ay, az), draw.RandomMaterial());
  }
  return s;
}

Scene WorkloadScene(SceneFamily family, std::uint32_t seed, std::size_t count) {
  if (family == SceneFamily::kUniform) {
    RandomSceneOptions o;
    const double mean = 0.6 / std::sqrt(double(std::max<std::size_t>(count, 1)));
    o.min_radius = mean / 3, o.max_radius = mean * 2;
    return RandomScene(seed, count, o);
  }
  Draws draw(seed);
  Scene s;
  s.source = std::string(SceneFamilyName(family)) + "(" + std::to_string(seed) + ", " +
             std::to_string(count) + ")";
  std::vector<std::pair<glm::dvec3, glm::dvec3>> shapes;  // centre, semi-axes
  shapes.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    // Each draw one statement (RandomScene: the order must not depend on the compiler).
    switch (family) {
      case SceneFamily::kDeepOverlap: {
        // Thin discs facing the eye at depths 0.5 + 2 (i + 1/2) / count: the default view
        // (eye at z = -0.5, a 1x1 window 0.5 before it) sees a half-width equal to the
        // distance, and each disc spans 0.8 to 0.95 of it about a centre near the axis.
        const double z = 0.5 + 2.0 * (double(i) + 0.5) / double(count);
        const double distance = z + 0.5;
        const double cy = 0.5 + 0.05 * distance * (draw.Uniform() - 0.5);
        const double cx = 0.5 + 0.05 * distance * (draw.Uniform() - 0.5);
        const double r = distance * (0.8 + 0.15 * draw.Uniform());
        shapes.push_back({{cx, cy, z}, {r, r, 0.25 / double(count)}});
        break;
      }
      case SceneFamily::kNeedles: {
        // 0.6 long and 0.002 thick, along x or y, centres uniform in the unit box.
        const bool along_x = draw.Uniform() < 0.5;
        const double uz = draw.Uniform(), uy = draw.Uniform(), ux = draw.Uniform();
        shapes.push_back({{ux, uy, uz}, along_x ? glm::dvec3(0.3, 0.001, 0.001)
                                                : glm::dvec3(0.001, 0.3, 0.001)});
        break;
      }
      case SceneFamily::kClustered: {
        // Tiny ellipsoids in a box 0.16 across about the view's axis, z in [0, 1]: a few
        // percent of the frame.
        const double uz = draw.Uniform(), uy = draw.Uniform(), ux = draw.Uniform();
        const glm::dvec3 centre(0.42 + 0.16 * ux, 0.42 + 0.16 * uy, uz);
        const double mean = 0.16 * 0.6 / std::sqrt(double(count));
        const double az = draw.LogUniform(mean / 3, mean * 2);
        const double ay = draw.LogUniform(mean / 3, mean * 2);
        const double ax = draw.LogUniform(mean / 3, mean * 2);
        shapes.push_back({centre, {ax, ay, az}});
        break;
      }
      case SceneFamily::kUniform:
        break;
    }
  }
  // Shuffled file order (Fisher-Yates): the depth order is the plan's to find.
  for (std::size_t i = shapes.size(); i > 1; --i) std::swap(shapes[i - 1], shapes[draw.Index(i)]);
  for (const auto& [centre, axes] : shapes) s.ellipsoids.Add(centre, axes, draw.RandomMaterial());
  return s;
}

const char* SceneFamilyName(SceneFamily family) {
  switch (family) {
    case SceneFamily::kUniform:
      return "uniform";
    case SceneFamily::kDeepOverlap:
      return "deep";
    case SceneFamily::kNeedles:
      return "needles";
    case SceneFamily::kClustered:
      return "clustered";
  }
  return "?";
}

SceneFamily ParseSceneFamily(const std::string& name) {
  for (SceneFamily f : {SceneFamily::kUniform, SceneFamily::kDeepOverlap, SceneFamily::kNeedles,
                        SceneFamily::kClustered})
    if (name == SceneFamilyName(f)) return f;
  throw std::invalid_argument("unknown scene family '" + name +
                              "' (known: uniform, deep, needles, clustered)");
}

}  // namespace ell
