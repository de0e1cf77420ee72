// The one place colour becomes an 8-bit level (docs/contract.md "Colour": floor(255 c + 0.5),
// halves up, after clamping to [0,1]). Header-only so kernels inline it.
#pragma once

#include <cmath>
#include <cstdint>

namespace ell {

template <class T>
inline T Clamp01(T c) {
  // NaN-aware: a NaN colour (never produced by valid scenes) becomes 0, not UB in the cast.
  return c > T(1) ? T(1) : (c >= T(0) ? c : T(0));
}

template <class T>
inline std::uint8_t QuantizeUnorm8(T c) {
  return static_cast<std::uint8_t>(std::floor(T(255) * Clamp01(c) + T(0.5)));
}

}  // namespace ell
