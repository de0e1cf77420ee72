// An animation's camera: the scene's "camera_path" keyframes (docs/scene-format.md) at one
// frame of a sequence.
#pragma once

#include "src/scene/scene.h"

namespace ell {

// The camera of frame `frame` (0-based) of `frames`: the keyframes spaced evenly over the
// frames (the first at frame 0, the last at frame frames - 1), eye, lookat and up
// interpolated linearly between the two keyframes about the frame; the window is the
// scene's camera's. Needs 0 <= frame < frames and a path (std::invalid_argument otherwise).
// Throws SceneError (naming the frame) when the interpolated lookat is zero or up parallel
// to it: a path may turn through such a view between two valid keyframes.
Camera CameraAt(const Scene& scene, int frame, int frames);

}  // namespace ell
