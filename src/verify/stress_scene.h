// Seeded scenes spanning what the loader accepts, for the stress test (tests/stress_test.cpp)
// and tools/stress: sizes on log scales (radii 1e-9 to 1e9), aspect ratios up to 1e12 (discs
// and needles face-on, edge-on and oblique), centres near and behind the eye and across the
// window plane, coordinates up to 1e6 from the origin, rolled cameras, window sizes, several
// lights, materials with exponents from 0 to 1000. A scene is JSON text, so that a failing
// case can be printed, shrunk and kept as a file.
#pragma once

#include <cstdint>
#include <string>

namespace ell {

// The scene of `seed`: the same text for the same seed on every machine and compiler.
std::string StressSceneJson(std::uint32_t seed);

}  // namespace ell
