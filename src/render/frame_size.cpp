#include "src/render/frame_size.h"

#include <string>

#include "src/image/image_sink.h"

namespace ell {

FrameSize ResolveFrameSize(std::optional<int> width, std::optional<int> height,
                           const Scene& scene) {
  const int w = width.value_or(scene.width.value_or(kDefaultImageSize));
  const int h = height.value_or(scene.height.value_or(kDefaultImageSize));
  const std::string size = std::to_string(w) + "x" + std::to_string(h);
  if (w < 1 || h < 1) throw ImageError("image " + size + ": width and height must be at least 1");
  if (w > kMaxImageSide || h > kMaxImageSide)
    throw ImageError(scene.source + ": image " + size + " exceeds the largest side, " +
                     std::to_string(kMaxImageSide));
  if (static_cast<long long>(w) * h > kMaxPixels)
    throw ImageError("a " + size + " frame exceeds the largest frame, " +
                     std::to_string(kMaxPixels) + " pixels (see --help)");
  return {w, h};
}

}  // namespace ell
