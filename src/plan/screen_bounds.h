// Where an ellipsoid can appear on screen, and how near it can be (docs/rendering.md, "The
// intersection"). The bounding rectangle is the closed form of the projected silhouette: for each
// screen axis the two planes through the eye that touch the ellipsoid, found from the
// support function of an axis-aligned ellipsoid (the same conic as Sigg et al. 2006's
// projected dual quadric, solved per axis).
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

namespace ell {

struct ViewBasis;

// Pixel rectangle [x0, x1) x [y0, y1), clipped to the frame; empty when x0 >= x1 or y0 >= y1.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x0 >= x1 || y0 >= y1; }
};

struct ScreenBounds {
  enum class Kind : std::uint8_t {
    kRect,        // wholly in front of the eye plane: `rect` bounds its silhouette
    kFullScreen,  // contains the eye or crosses the eye plane: may cover any pixel
    kHidden,      // wholly behind the eye, or its rectangle misses the frame
  };
  Kind kind = Kind::kHidden;
  PixelRect rect;       // pixels its rays may hit (the whole frame for kFullScreen)
  double t_min = 1.0;   // lower bound of the t of any visible hit (>= 1)
};

// `margin_px`: how far the rectangle is grown beyond the exact silhouette, in pixels, to
// cover rays whose float decision differs from the exact one near the silhouette.
ScreenBounds ComputeScreenBounds(const glm::dvec3& eye, const ViewBasis& view,
                                 double window_distance, int width, int height,
                                 const glm::dvec3& centre, const glm::dvec3& axes,
                                 double margin_px = 1.0);

}  // namespace ell
