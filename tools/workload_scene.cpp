// Writes one of the benchmarks' workload scenes (src/scene/random_scene.h, WorkloadScene) as
// a class-format scene file, so that the CLI renders what the benchmarks time:
//
//     workload_scene FAMILY N [--seed S] -o OUT.json    (FAMILY: uniform, deep, needles, clustered)
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "src/scene/random_scene.h"

int main(int argc, char** argv) {
  CLI::App app{"Writes a benchmark workload scene (class format)"};
  std::string family_name, out;
  std::size_t count = 0;
  std::uint32_t seed = 1;
  app.add_option("family", family_name, "uniform, deep, needles or clustered")->required();
  app.add_option("count", count, "Ellipsoids")->required()->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "Seed (the benchmarks use 1)");
  app.add_option("-o,--output", out, "Scene file to write")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    const ell::Scene s = ell::WorkloadScene(ell::ParseSceneFamily(family_name), seed, count);
    std::FILE* f = std::fopen(out.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + out);
    std::fprintf(f, "[\n");
    const ell::Ellipsoids& e = s.ellipsoids;
    for (std::size_t i = 0; i < e.size(); ++i) {
      const glm::dvec3 &c = e.Centre(i), &a = e.Axes(i);
      const ell::Material& m = e.material[i];
      std::fprintf(f,
                   " {\"x\": %.17g, \"y\": %.17g, \"z\": %.17g, \"a\": %.17g, \"b\": %.17g, "
                   "\"c\": %.17g, \"ambient\": [%.17g, %.17g, %.17g], \"diffuse\": [%.17g, "
                   "%.17g, %.17g], \"specular\": [%.17g, %.17g, %.17g], \"n\": %.17g}%s\n",
                   c.x, c.y, c.z, a.x, a.y, a.z, m.ambient.x, m.ambient.y, m.ambient.z,
                   m.diffuse.x, m.diffuse.y, m.diffuse.z, m.specular.x, m.specular.y,
                   m.specular.z, m.n, i + 1 < e.size() ? "," : "");
    }
    std::fprintf(f, "]\n");
    if (std::fclose(f) != 0) throw std::runtime_error("cannot write " + out);
    std::printf("wrote %s (%zu ellipsoids, %s)\n", out.c_str(), e.size(), s.source.c_str());
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "workload_scene: %s\n", ex.what());
    return 1;
  }
  return 0;
}
