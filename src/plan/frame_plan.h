// Everything derived once per frame (DESIGN.md "FramePlan"): camera basis and pixel -> ray
// mapping, per-ellipsoid eye-space constants, the tile grid and each tile's candidates.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/frame_constants.h"
#include "src/scene/scene.h"

namespace ell {

struct PlanOptions {
  int width = kDefaultImageSize;
  int height = kDefaultImageSize;
  ShadeMode mode = ShadeMode::kLit;
  int tile_size = 0;  // 0: chosen from the frame size and thread count (see ChooseTileSize)
  int threads = 1;    // only used to choose the tile size
};

struct Tile {
  int x0, y0, x1, y1;
};

// Camera basis (SPEC.md "Default view", as glm::lookAt builds it).
struct ViewBasis {
  glm::dvec3 look;   // normalize(lookat)
  glm::dvec3 right;  // normalize(look x up)
  glm::dvec3 down;   // look x right: the orthonormalised -up, image rows grow along it
  double window_width, window_height;
};

struct FramePlan {
  FrameConstants frame;
  ViewBasis view;
  int tile_size = 0;
  std::vector<Tile> tiles;
  // Candidate ellipsoids for every tile: all of them, in index order (brute force).
  std::vector<std::uint32_t> candidates;
};

ViewBasis MakeViewBasis(const Camera& camera, int width, int height);

// Window point P of pixel (i, j)'s centre (SPEC.md "Default view"); D = P - eye.
glm::dvec3 WindowPoint(const Camera& camera, const ViewBasis& view, int width, int height,
                       double i, double j);

// Tile edge: about 8 tiles per thread at least, at most 32 px, at least 8 px.
int ChooseTileSize(int width, int height, int threads);

std::vector<Tile> MakeTiles(int width, int height, int tile_size);

FramePlan BuildFramePlan(const Scene& scene, const PlanOptions& options);

// Scene facts the `info` command reports.
bool ContainsEye(const Scene& scene, std::size_t i);
// Whether the window plane (through the window centre, normal to the look direction)
// passes through ellipsoid i.
bool WindowPlaneCuts(const Scene& scene, std::size_t i);

}  // namespace ell
