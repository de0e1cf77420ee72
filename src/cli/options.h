// The command line as one struct, filled by CLI11 in main.cpp and passed by const reference.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "src/plan/frame_constants.h"
#include "src/render/frame_size.h"

namespace ell {

struct Options {
  std::string scene;                // info, verify
  std::vector<std::string> scenes;  // render: one or more (a batch)
  std::string output;               // render: a path, or a pattern with {stem} and {frame}
  int frames = 0;                   // render --frames N: the scene's camera_path over N frames
  std::optional<int> width, height;  // override the scene's "image"
  ShadeMode mode = ShadeMode::kLit;
  int threads = 0;  // 0: every core
  int tile = 0;     // 0: chosen from the frame size
  bool alpha = false;
  bool want_float = false;
  bool half = false;  // exr: 16-bit float channels
  bool stats = false;
  bool quiet = false;
  std::string simd = "auto";
  bool cull = true;  // --no-cull: brute force, for comparison
  Formula formula = Formula::kPixel;  // --formula: the SIMD kernels' quadratic
  RsqrtMode rsqrt = RsqrtMode::kAuto;  // --rsqrt: lit shading's 1 / |N| and 1 / |H|
  std::string profile;  // --profile PREFIX: per-tile CSV, trace and heatmap
  std::string compression;  // OpenImageIO "compression" for the output
  int band_rows = 0;        // 0: about 32 MiB a band
  bool no_write = false;
  bool progress = false;    // force the progress bar even when stderr is not a terminal
  std::vector<std::string> verify_paths;  // verify --simd: "all" or kernel paths
};

}  // namespace ell
