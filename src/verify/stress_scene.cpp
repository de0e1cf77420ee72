#include "src/verify/stress_scene.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace ell {
namespace {

// Draws from one engine, one call each (never two in one expression: C++ leaves the order
// of a call's arguments open), so a seed gives the same scene under any compiler.
class Draw {
 public:
  explicit Draw(std::uint32_t seed) : rng_(seed) {}
  double Uniform() { return double(rng_() >> 8) * (1.0 / 16777216.0); }  // [0, 1)
  double Range(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Log(double lo, double hi) { return lo * std::exp(std::log(hi / lo) * Uniform()); }
  bool Chance(double p) { return Uniform() < p; }
  int Int(int lo, int hi) { return lo + int(Uniform() * double(hi - lo + 1)); }  // [lo, hi]
  glm::dvec3 Direction() {
    for (;;) {
      const double x = Range(-1, 1);
      const double y = Range(-1, 1);
      const double z = Range(-1, 1);
      const glm::dvec3 v(x, y, z);
      const double len = glm::length(v);
      if (len > 0.1 && len <= 1.0) return v / len;
    }
  }

 private:
  std::mt19937 rng_;
};

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string Vec(const glm::dvec3& v) {
  return "[" + Num(v.x) + "," + Num(v.y) + "," + Num(v.z) + "]";
}

}  // namespace

std::string StressSceneJson(std::uint32_t seed) {
  Draw draw(seed);
  // The view: the default view (scale 1, no camera key) or a camera of its own at a scale of
  // 1e-7 .. 1e7, rolled, anywhere within 1e6 of the origin.
  const bool default_view = draw.Chance(0.3);
  double scale = 1.0;
  glm::dvec3 eye(0.5, 0.5, -0.5), look(0, 0, 1), up(0, -1, 0);
  double window_distance = 0.5;
  std::string camera;
  if (!default_view) {
    scale = std::pow(10.0, draw.Range(-7, 7));
    if (draw.Chance(0.5)) {
      const glm::dvec3 where = draw.Direction();
      eye = where * std::pow(10.0, draw.Range(0, 6));
    } else {
      eye = draw.Direction() * scale;
    }
    look = draw.Direction();
    for (up = draw.Direction(); glm::length(glm::cross(look, up)) < 0.2;) up = draw.Direction();
    window_distance = scale * draw.Log(0.1, 2.0);
    camera = ",\"camera\":{\"eye\":" + Vec(eye) + ",\"lookat\":" + Vec(look) +
             ",\"up\":" + Vec(up) + ",\"window_distance\":" + Num(window_distance);
    if (draw.Chance(0.5)) camera += ",\"window_width\":" + Num(scale * draw.Log(0.2, 4.0));
    if (draw.Chance(0.3)) camera += ",\"window_height\":" + Num(scale * draw.Log(0.2, 4.0));
    camera += "}";
  }
  const glm::dvec3 right = glm::normalize(glm::cross(look, up));
  const glm::dvec3 down = glm::cross(glm::normalize(look), right);
  const glm::dvec3 forward = glm::normalize(look);

  std::string ellipsoids;
  const int count = draw.Int(1, 8);
  for (int k = 0; k < count; ++k) {
    // Where: mostly in front of the window, some across it, near the eye or behind it.
    const double depth = draw.Chance(0.15) ? draw.Range(-1.0, 0.6) : draw.Log(0.6, 20.0);
    const double side = draw.Range(-0.7, 0.7), high = draw.Range(-0.7, 0.7);
    const glm::dvec3 centre =
        eye + scale * (depth * forward + side * depth * right + high * depth * down);
    // Size and shape: a base radius from a hundredth of the scale to a few times it (or,
    // at times, anything from 1e-9 to 1e9), then one axis (a disc) or two (a needle) made
    // thinner by up to 1e12.
    double base = draw.Chance(0.2) ? std::pow(10.0, draw.Range(-9, 9))
                                   : scale * draw.Log(0.01, 3.0);
    glm::dvec3 axes(base, base, base);
    for (int c = 0; c < 3; ++c) axes[c] *= draw.Log(0.5, 2.0);
    const double shape = draw.Uniform();
    if (shape < 0.5) {
      const int thin = draw.Int(0, 2);
      const double ratio = std::pow(10.0, -draw.Range(0, 12));
      axes[thin] *= ratio;
      if (shape < 0.2) axes[(thin + 1) % 3] *= ratio;  // a needle
    }
    for (int c = 0; c < 3; ++c) axes[c] = std::max(axes[c], 1e-12);
    const double exponents[] = {0, 0.5, 1, 5, 30, 200, 1000};
    const double n = exponents[draw.Int(0, 6)];
    const double ambient = draw.Range(0, 0.3);
    const double d0 = draw.Uniform();
    const double d1 = draw.Uniform();
    const double d2 = draw.Uniform();
    const double specular = draw.Range(0, 1);
    if (k) ellipsoids += ",";
    ellipsoids += "{\"x\":" + Num(centre.x) + ",\"y\":" + Num(centre.y) + ",\"z\":" +
                  Num(centre.z) + ",\"a\":" + Num(axes.x) + ",\"b\":" + Num(axes.y) +
                  ",\"c\":" + Num(axes.z) + ",\"ambient\":" + Vec(glm::dvec3(ambient)) +
                  ",\"diffuse\":" + Vec({d0, d1, d2}) + ",\"specular\":" +
                  Vec(glm::dvec3(specular)) + ",\"n\":" + Num(n) + "}";
  }
  // Lights: none (the default one), or one to three about the scene.
  std::string lights;
  if (!draw.Chance(0.3)) {
    const int num = draw.Int(1, 3);
    lights = ",\"lights\":[";
    for (int k = 0; k < num; ++k) {
      const glm::dvec3 p = eye + scale * draw.Log(0.1, 30.0) * draw.Direction();
      const double a = draw.Range(0, 0.5), d = draw.Range(0, 1.5), s = draw.Range(0, 1.5);
      if (k) lights += ",";
      lights += "{\"x\":" + Num(p.x) + ",\"y\":" + Num(p.y) + ",\"z\":" + Num(p.z) +
                ",\"ambient\":" + Vec(glm::dvec3(a)) + ",\"diffuse\":" + Vec(glm::dvec3(d)) +
                ",\"specular\":" + Vec(glm::dvec3(s)) + "}";
    }
    lights += "]";
  }
  return "{\"ellipsoids\":[" + ellipsoids + "]" + camera + lights + "}";
}

}  // namespace ell
