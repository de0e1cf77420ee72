// Error against run time: renders every scene given with every path (the scalar
// double and float paths, and each SIMD target with each ell::Formula), compares each
// frame with the long-double oracle (tests/accuracy.h) and times it (render only, median of
// --reps, the frame buffer touched beforehand). Writes a CSV and prints a markdown table;
// tools/error_vs_time.py runs it over scenes/stiff and plots the result.
//
//   build/tools/error_vs_time [--csv OUT] [--reps N] [--threads N] [--paths LIST] SCENE...
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "kernels/trace_tile.h"
#include "src/plan/frame_plan.h"
#include "src/render/render.h"
#include "src/scene/scene_json.h"
#include "tests/accuracy.h"

namespace ell {
namespace {

struct Path {
  std::string kernel;  // SelectKernel name
  Formula formula = Formula::kPixel;
  RsqrtMode rsqrt = RsqrtMode::kAuto;  // lit shading's 1 / |N| and 1 / |H|
  std::string formula_name() const {
    if (kernel.rfind("scalar", 0) == 0) return kernel == "scalar" ? "lagrange (double)" : "lagrange";
    return std::string(FormulaName(formula)) + (rsqrt == RsqrtMode::kNewton   ? "+newton"
                                                : rsqrt == RsqrtMode::kApprox ? "+approx-rsqrt"
                                                                              : "");
  }
};

std::vector<Path> AllPaths(bool all_targets) {
  std::vector<Path> paths{{"scalar"}, {"scalar-float"}};
  std::vector<std::string> targets = SupportedTargetNames();
  if (!all_targets) targets.resize(1);
  for (const std::string& t : targets) {
    paths.push_back({t, Formula::kPixel, RsqrtMode::kAuto});  // the default
    paths.push_back({t, Formula::kPixel, RsqrtMode::kNewton});
    paths.push_back({t, Formula::kPixel, RsqrtMode::kApprox});
    paths.push_back({t, Formula::kLagrange, RsqrtMode::kAuto});
    paths.push_back({t, Formula::kTextbook, RsqrtMode::kAuto});
  }
  return paths;
}

double MedianMs(const FramePlan& plan, const Kernel& kernel, int reps, int threads) {
  Framebuffer frame(OutputSpec{plan.frame.width, plan.frame.height, 3, PixelType::kU8});
  std::memset(frame.View().data, 0, frame.bytes());
  tbb::task_arena arena(threads);
  std::vector<double> ms;
  for (int r = 0; r < reps + 1; ++r) {  // one warm-up
    const auto t0 = std::chrono::steady_clock::now();
    RenderRequest request;
    request.plan = &plan, request.kernel = kernel, request.buffer = frame.View();
    arena.execute([&] { Render(request); });
    const double dt =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (r > 0) ms.push_back(dt);
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

int Main(int argc, char** argv) {
  std::string csv_path = "error_vs_time.csv";
  int reps = 5, threads = 2;
  bool all_targets = true, verbose = false;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--csv") csv_path = value();
    else if (a == "--reps") reps = std::stoi(value());
    else if (a == "--threads") threads = std::stoi(value());
    else if (a == "--best-target-only") all_targets = false;
    else if (a == "--verbose") verbose = true;
    else if (a == "-h" || a == "--help") {
      std::puts("usage: error_vs_time [--csv OUT] [--reps N] [--threads N] [--best-target-only] [--verbose: the worst pixel of each run] SCENE...");
      return 0;
    } else scenes.push_back(a);
  }
  if (scenes.empty()) throw std::invalid_argument("no scene given (try scenes/stiff/*.json)");

  std::ofstream csv(csv_path);
  if (!csv) throw std::runtime_error("cannot write " + csv_path);
  csv << "scene,path,target,formula,median_ms,hit_pixels,flips_near_tangent,"
         "flips_near_tie_or_window,flips_other,max_lsb,mean_lsb,max_rel_t_error\n";
  std::printf("| scene | target | formula | median ms | flips: near-tangent / tie or window / "
              "other | max LSB | mean LSB | max rel. t error |\n|---|---|---|---:|---|---:|---:|---:|\n");
  const std::vector<Path> paths = AllPaths(all_targets);
  for (const std::string& file : scenes) {
    const Scene scene = LoadScene(file);
    const std::string name = std::filesystem::path(file).stem().string();
    const int w = scene.width.value_or(kDefaultImageSize), h = scene.height.value_or(kDefaultImageSize);
    const accuracy::OracleFrame oracle = accuracy::TraceOracle(scene, w, h);
    for (const Path& p : paths) {
      const Kernel k = SelectKernel(p.kernel);
      PlanOptions po;
      po.width = w, po.height = h, po.threads = threads;
      po.formula = p.formula, po.rsqrt = p.rsqrt;
      po.route = false;  // the formulas' own arithmetic
      const FramePlan plan = BuildFramePlan(scene, po);
      const accuracy::FrameResult r = accuracy::RenderWithIds(plan, k, false);
      const accuracy::ErrorStats e = accuracy::CompareWithOracle(r, oracle, 3);
      const double ms = MedianMs(plan, k, reps, threads);
      const std::string target = p.kernel.rfind("scalar", 0) == 0 ? "-" : k.name;
      const std::string path = p.kernel.rfind("scalar", 0) == 0 ? k.name : "simd";
      char line[512];
      std::snprintf(line, sizeof line, "%s,%s,%s,%s,%.4f,%lld,%lld,%lld,%lld,%d,%.4f,%.3g\n",
                    name.c_str(), path.c_str(), target.c_str(), p.formula_name().c_str(), ms,
                    (long long)e.hits, (long long)e.flips_near_tangent,
                    (long long)e.flips_near_tie_or_window, (long long)e.flips_other, e.max_lsb,
                    e.mean_lsb(), e.max_rel_t);
      csv << line;
      std::printf("| %s | %s | %s | %.3f | %lld / %lld / %lld | %d | %.3f | %.2g |\n", name.c_str(),
                  path == "simd" ? target.c_str() : path.c_str(), p.formula_name().c_str(), ms,
                  (long long)e.flips_near_tangent, (long long)e.flips_near_tie_or_window,
                  (long long)e.flips_other, e.max_lsb, e.mean_lsb(), e.max_rel_t);
      std::fflush(stdout);
      if (verbose && e.worst_x >= 0) {
        const std::size_t i = std::size_t(e.worst_y) * w + e.worst_x;
        const oracle::Sample& ref = oracle.At(e.worst_x, e.worst_y);
        std::fprintf(stderr, "  worst pixel (%d, %d): id %d vs oracle %d, t %.9g vs %.9Lg, "
                     "oracle rgb %.4Lf %.4Lf %.4Lf, tangency %.3Lg\n", e.worst_x, e.worst_y,
                     r.ids[i], ref.id, r.ts[i], ref.t, ref.colour.x, ref.colour.y,
                     ref.colour.z, ref.tangency);
        std::fprintf(stderr, "  ours rgb %d %d %d\n", r.pixels[3 * i], r.pixels[3 * i + 1],
                     r.pixels[3 * i + 2]);
      }
      if (verbose && e.worst_t_x >= 0) {
        const std::size_t i = std::size_t(e.worst_t_y) * w + e.worst_t_x;
        const oracle::Sample& ref = oracle.At(e.worst_t_x, e.worst_t_y);
        std::fprintf(stderr, "  worst t (%d, %d): id %d, t %.9g vs %.12Lg, tangency %.3Lg, window %.3Lg\n",
                     e.worst_t_x, e.worst_t_y, r.ids[i], r.ts[i], ref.t, ref.tangency, ref.window);
      }
      std::fflush(stdout);
    }
  }
  std::fprintf(stderr, "wrote %s\n", csv_path.c_str());
  return 0;
}

}  // namespace
}  // namespace ell

int main(int argc, char** argv) {
  try {
    return ell::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error_vs_time: %s\n", e.what());
    return 1;
  }
}
