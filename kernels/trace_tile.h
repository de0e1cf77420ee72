// The plain (SIMD-free) interface to the tile kernels. The renderer picks one kernel at
// start-up and calls it once per tile; nothing here changes during a frame.
#pragma once

#include <string>
#include <vector>

#include "kernels/frame_constants.h"

namespace ell {

using TileKernel = void (*)(const FrameConstants&, const TileJob&);

struct KernelChoice {
  TileKernel kernel;
  std::string name;  // "scalar-double", "scalar-float", or a SIMD target name
};

// `simd`: "auto" (the best path on this machine), "scalar" (the double-precision reference
// path), "scalar-float". Throws std::invalid_argument for a name it does not know.
KernelChoice SelectKernel(const std::string& simd);

// The names SelectKernel accepts, for --help and `info`.
std::vector<std::string> KernelNames();

}  // namespace ell
