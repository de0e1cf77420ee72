#include "kernels/trace_tile.h"

#include <stdexcept>

#include "kernels/scalar.h"

namespace ell {

KernelChoice SelectKernel(const std::string& simd) {
  if (simd == "auto" || simd == "scalar" || simd == "scalar-double")
    return {&scalar::TraceTile<double>, "scalar-double"};
  if (simd == "scalar-float") return {&scalar::TraceTile<float>, "scalar-float"};
  throw std::invalid_argument("unknown --simd path '" + simd + "' (known: auto, scalar, scalar-float)");
}

std::vector<std::string> KernelNames() { return {"auto", "scalar", "scalar-float"}; }

}  // namespace ell
