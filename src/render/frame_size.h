// A frame's size: the caller's, else the scene's "image", else 512 x 512, within the limits
// the program and the library share.
#pragma once

#include <optional>

#include "src/scene/scene.h"

namespace ell {

// Largest image side accepted on the command line, in a scene file or by the library, and
// the largest frame (pixels): 2^34 pixels is 48 GiB of 8-bit RGB in the file, streamed in
// bands.
inline constexpr int kMaxImageSide = 1 << 20;
inline constexpr long long kMaxPixels = 1ll << 34;

struct FrameSize {
  int width, height;
};

// Throws ImageError for a size beyond the limits (or not positive).
FrameSize ResolveFrameSize(std::optional<int> width, std::optional<int> height,
                           const Scene& scene);

}  // namespace ell
