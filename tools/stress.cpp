// The randomized stress run: seeded scenes over the whole accepted range
// (src/verify/stress_scene.h), small frames of each rendered by every path this CPU supports
// (and scalar-float and scalar) in both modes, every pixel against the long-double oracle
// (src/verify/verify.h). Runs for --seconds, or over --seeds seeds from --first; prints each
// failing case (seed, mode, path, the report and the scene's JSON) and a summary.
//
//   build/tools/stress --seconds 600
//   build/tools/stress --first 1234 --seeds 1 --print-scene
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "src/scene/scene_json.h"
#include "src/verify/stress_scene.h"
#include "src/verify/verify.h"

int main(int argc, char** argv) {
  CLI::App app{"Randomized stress run of every kernel path against the long-double oracle"};
  double seconds = 0;
  std::uint32_t first = 1, seeds = 0;
  int width = 64, height = 48;
  bool print_scene = false;
  app.add_option("--seconds", seconds, "Run for this long (0: --seeds seeds)");
  app.add_option("--first", first, "First seed");
  app.add_option("--seeds", seeds, "Number of seeds (default 100 without --seconds)");
  app.add_option("--width", width, "Frame width")->check(CLI::Range(1, 4096));
  app.add_option("--height", height, "Frame height")->check(CLI::Range(1, 4096));
  app.add_flag("--print-scene", print_scene, "Print every scene's JSON");
  CLI11_PARSE(app, argc, argv);
  if (seconds <= 0 && seeds == 0) seeds = 100;

  const std::vector<std::string> paths = ell::DefaultVerifyPaths(true);
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::uint64_t scenes = 0, pixels = 0, failures = 0;
  for (std::uint32_t seed = first;; ++seed) {
    if (seconds > 0 ? elapsed() >= seconds : seed - first >= seeds) break;
    const std::string json = ell::StressSceneJson(seed);
    const ell::Scene scene = ell::ParseScene(json, "stress-" + std::to_string(seed) + ".json");
    if (print_scene) std::printf("seed %u: %s\n", seed, json.c_str());
    const ell::OracleImage oracle = ell::TraceOracle(scene, width, height);
    ++scenes;
    for (const ell::ShadeMode mode : {ell::ShadeMode::kLit, ell::ShadeMode::kUnlit}) {
      ell::PlanOptions po;
      po.mode = mode;
      for (const std::string& path : paths) {
        const ell::PathReport r = ell::VerifyPath(scene, oracle, po, path);
        pixels += std::uint64_t(r.pixels);
        if (r.Holds()) continue;
        ++failures;
        std::printf("FAIL seed %u %s %s: %lld wrong hit, %lld wrong colour (max %d LSB), "
                    "first at (%d, %d); %zu on the double path\n  %s\n",
                    seed, mode == ell::ShadeMode::kLit ? "lit" : "unlit", r.path.c_str(),
                    static_cast<long long>(r.wrong_hit), static_cast<long long>(r.wrong_colour),
                    r.max_lsb, r.worst_x, r.worst_y, r.double_path, json.c_str());
        std::fflush(stdout);
      }
    }
  }
  std::printf("stress: %llu scenes, %llu pixels checked (%dx%d, both modes, %zu paths: ",
              static_cast<unsigned long long>(scenes), static_cast<unsigned long long>(pixels),
              width, height, paths.size());
  for (std::size_t k = 0; k < paths.size(); ++k)
    std::printf("%s%s", k ? ", " : "", paths[k].c_str());
  std::printf(") in %.1f s: %llu failing (scene, mode, path) cases\n", elapsed(),
              static_cast<unsigned long long>(failures));
  return failures ? 1 : 0;
}
