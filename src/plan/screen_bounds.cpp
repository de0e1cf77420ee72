#include "src/plan/screen_bounds.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "src/plan/frame_plan.h"

namespace ell {
namespace {

// Support function of the ellipsoid along n, squared: max over its points X of
// (n.(X - C))^2 = sum (n_k a_k)^2.
double Support2(const glm::dvec3& n, const glm::dvec3& axes) {
  const glm::dvec3 na = n * axes;
  return glm::dot(na, na);
}

// Extremes of the window coordinate along `axis` (relative to the window centre, in window
// units at distance `dist`) over the ellipsoid's silhouette. A plane through the eye with
// normal n = axis - m look touches the ellipsoid when (n.delta)^2 = Support2(n): with
// p = axis.delta, q = look.delta this is the quadratic
//   m^2 (q^2 - T) - 2 m (p q - S) + (p^2 - R) = 0,
// R = sum a^2 axis^2, S = sum a^2 axis look, T = sum a^2 look^2, whose roots are the extreme
// slopes m; window coordinate = dist * m. Requires q^2 > T (wholly in front of the eye).
bool SlopeRange(const glm::dvec3& axis, const glm::dvec3& look, const glm::dvec3& delta,
                const glm::dvec3& axes, double& m_lo, double& m_hi) {
  const glm::dvec3 a2 = axes * axes;
  const double p = glm::dot(axis, delta), q = glm::dot(look, delta);
  const double R = glm::dot(a2, axis * axis), S = glm::dot(a2, axis * look),
               T = glm::dot(a2, look * look);
  const double qa = q * q - T, qb = p * q - S, qc = p * p - R;
  const double disc = qb * qb - qa * qc;
  if (!(qa > 0) || !(disc >= 0)) return false;
  const double root = std::sqrt(disc);
  m_lo = (qb - root) / qa;
  m_hi = (qb + root) / qa;
  return std::isfinite(m_lo) && std::isfinite(m_hi);
}

// Pixel index range [lo, hi) whose centres can fall inside window coordinates [s_lo, s_hi]
// along an axis of `extent` window units and `pixels` pixels, grown by `margin` pixels.
void PixelRange(double s_lo, double s_hi, double extent, int pixels, double margin, int& lo,
                int& hi) {
  // Pixel k's centre is at s = extent ((k + 0.5) / pixels - 0.5).
  const double k_lo = (s_lo / extent + 0.5) * pixels - 0.5 - margin;
  const double k_hi = (s_hi / extent + 0.5) * pixels - 0.5 + margin;
  lo = int(std::clamp(std::floor(k_lo), 0.0, double(pixels)));
  hi = int(std::clamp(std::ceil(k_hi) + 1.0, 0.0, double(pixels)));
}

}  // namespace

ScreenBounds ComputeScreenBounds(const glm::dvec3& eye, const ViewBasis& view,
                                 double window_distance, int width, int height,
                                 const glm::dvec3& centre, const glm::dvec3& axes,
                                 double margin_px) {
  ScreenBounds b;
  const glm::dvec3 delta = centre - eye;
  // Depth along the look direction of the ellipsoid's points: q +- sqrt(T).
  const double q = glm::dot(view.look, delta);
  const double depth_half = std::sqrt(Support2(view.look, axes));
  if (q + depth_half <= 0) return b;  // wholly behind the eye plane: never seen
  // A ray's depth is t * window_distance (D.look = window_distance), so no hit has
  // t < (q - depth_half) / window_distance.
  b.t_min = std::max(1.0, (q - depth_half) / window_distance);
  // The window plane is at depth window_distance; hits need t >= 1, so an ellipsoid wholly
  // nearer than the window is never seen either.
  if (q + depth_half < window_distance) return b;

  double xs_lo, xs_hi, ys_lo, ys_hi;
  if (q - depth_half <= 0 || !SlopeRange(view.right, view.look, delta, axes, xs_lo, xs_hi) ||
      !SlopeRange(view.down, view.look, delta, axes, ys_lo, ys_hi)) {
    // Contains the eye or crosses the eye plane: its projection is unbounded.
    b.kind = ScreenBounds::Kind::kFullScreen;
    b.rect = {0, 0, width, height};
    return b;
  }
  PixelRect r;
  PixelRange(window_distance * xs_lo, window_distance * xs_hi, view.window_width, width,
             margin_px, r.x0, r.x1);
  PixelRange(window_distance * ys_lo, window_distance * ys_hi, view.window_height, height,
             margin_px, r.y0, r.y1);
  b.rect = r;
  b.kind = r.empty() ? ScreenBounds::Kind::kHidden : ScreenBounds::Kind::kRect;
  return b;
}

}  // namespace ell
