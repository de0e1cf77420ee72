// The plan's per-ellipsoid loops, a SIMD vector of ellipsoids at a time: the screen bounds
// (src/plan/screen_bounds.h's arithmetic, which stays the one-ellipsoid reference) and the
// records (src/plan/float_records.h: PixelQuadricF, ShadeGeomF, ShadeF, the unlit colours,
// and on request QuadricF and the scalar paths' doubles), formed in double from the scene's
// values and rounded once. Every Highway target forms the same bits as the scalar
// expressions: the same IEEE operations in the same order, no FMA contraction (the source
// is compiled with -ffp-contract=off). No threads here: the plan calls these on ranges in
// parallel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "src/plan/frame_constants.h"
#include "src/scene/scene.h"

namespace ell {

struct ViewBasis;

// Screen bounds of ellipsoids [begin, end) of the scene, in its order, into
// bounds[begin, end): each ComputeScreenBounds(eye, view, window_distance, width, height,
// centre, axes) with t_min rounded down to float (LowerBoundF), the rectangle empty when
// hidden. `target`: the Highway target to run on (its bit; 0: the best this CPU supports).
void FillBounds(const Ellipsoids& scene, const glm::dvec3& eye, const ViewBasis& view,
                double window_distance, int width, int height, std::size_t begin,
                std::size_t end, CandidateBounds* bounds, std::int64_t target = 0);

// Rounds a double bound down to a float that is still a lower bound, with a relative
// margin of 1e-6 for float t values that land slightly below their exact value.
float LowerBoundF(double t);

// A ball around the segment from the eye to a light, the segment its diameter: a point
// outside it sees the two less than 90 degrees apart (Thales).
struct ThalesBall {
  glm::dvec3 centre{0.0};
  double radius = 0.0;
  static ThalesBall Between(const glm::dvec3& eye, const glm::dvec3& light) {
    return {0.5 * (eye + light), 0.5 * glm::length(light - eye)};
  }
};

// For RsqrtTolerance and RsqrtToleranceAll, over a run of ellipsoids: the largest diffuse
// and specular terms (material times the lights' sums), the largest exponent and the
// smallest positive one among materials with a specular term, and a lower bound on the
// cosine of the angle between the directions to the eye and to a light at any point of
// the ellipsoids (-1: none).
struct ShadeExtremes {
  double diffuse = 0.0, specular = 0.0, n = 0.0, n_min = HUGE_VAL, cos_min = 1.0;
  void Add(const Material& m, const glm::dvec3& diffuse_light, const glm::dvec3& specular_light) {
    for (int c = 0; c < 3; ++c) {
      diffuse = std::max(diffuse, m.diffuse[c] * diffuse_light[c]);
      const double s = m.specular[c] * specular_light[c];
      if (s > 0.0) {
        specular = std::max(specular, s), n = std::max(n, m.n);
        if (m.n > 0.0) n_min = std::min(n_min, m.n);
      }
    }
  }
  // At a point S at distance q > r from ball b's centre M, the directions to the segment's
  // ends E and P meet at cos = (E - S).(P - S) / (|E - S| |P - S|) = (q^2 - r^2) /
  // (|E - S| |P - S|) >= (q - r) / (q + r), each distance at most q + r; every point of
  // the ellipsoid has q >= |C - M| - max(axes).
  // (The plan forms q in SIMD, FillRecords; AddGeometry is the same for one ellipsoid.)
  void AddGeometry(const EllipsoidGeometry& g, const ThalesBall* balls, std::size_t count) {
    const double reach = std::max({g.axes.x, g.axes.y, g.axes.z});
    for (std::size_t k = 0; k < count; ++k)
      AddNearest(glm::length(g.centre - balls[k].centre) - reach, balls[k]);
  }
  // Points at least q from ball b's centre.
  void AddNearest(double q, const ThalesBall& b) {
    cos_min = std::min(cos_min, q > b.radius ? (q - b.radius) / (q + b.radius) : -1.0);
  }
  void Merge(const ShadeExtremes& o) {
    diffuse = std::max(diffuse, o.diffuse), specular = std::max(specular, o.specular);
    n = std::max(n, o.n), n_min = std::min(n_min, o.n_min), cos_min = std::min(cos_min, o.cos_min);
  }
};

// How much the one light's dot products (OneLightF) can cancel at ellipsoid `g`: the
// largest (|P - E| + |S - E|) / |P - S| over the points S of its bounding ball (radius
// max(axes) about the centre C: |S - E| <= |C - E| + r, |P - S| >= |P - C| - r), +inf where
// the ball reaches the light P. FillRecords forms it in SIMD; this is the reference.
inline double OneLightRatio(const EllipsoidGeometry& g, const glm::dvec3& eye,
                            const glm::dvec3& light) {
  const double reach = std::max({g.axes.x, g.axes.y, g.axes.z});
  const double near = glm::length(light - g.centre) - reach;
  return near > 0.0 ? (glm::length(light - eye) + glm::length(g.centre - eye) + reach) / near
                    : HUGE_VAL;
}

struct RecordJob {
  const Ellipsoids* scene = nullptr;
  // The plan's number -> the scene's index; null: the same.
  const std::uint32_t* order = nullptr;
  glm::dvec3 look{0.0};           // the view's unit look direction
  glm::dvec3 ambient_light{0.0};  // sums of the lights' intensities
  glm::dvec3 diffuse_light{0.0};
  glm::dvec3 specular_light{0.0};
  const ThalesBall* balls = nullptr;  // one a light (ShadeExtremes::AddGeometry)
  std::size_t num_balls = 0;
  bool double_records = false;    // FrameConstants::ox .. c and material (scalar paths)
  bool direction_records = false;  // FrameConstants::quadric_f (kLagrange, kTextbook)
  // FrameConstants::one_light_f (sized by the caller) for the light at `light` (relative to
  // the eye).
  bool one_light = false;
  glm::dvec3 light{0.0};
  // Per plan number: 1 where its float records leave the float kernels' range; null: not
  // kept.
  std::uint8_t* out_of_range = nullptr;
  // Per plan number, non-null: only the double records (with double_records) of the
  // ellipsoids marked 1 are written, every other record left as it is (the same values as
  // a whole pass would write).
  const std::uint8_t* only = nullptr;
  std::int64_t target = 0;  // the Highway target to run on (its bit; 0: the best supported)
};

// Fills f's records of plan numbers [begin, end) (the arrays are sized by the caller, for
// f.mode: shade_f and shade_geom_f for lit plans, unlit_rgb8 and unlit_f for unlit ones;
// one_light_f when job.one_light).
// Sets job.out_of_range[k] (when given) to 1 where plan number k's float records leave
// kFloatRecordLimit (or are NaN), else 0, and returns how many did. Lit plans: adds the
// materials to `extremes`, read where their records are formed (a second pass over them in
// tile order misses the caches). PERF: BM_Plan/random1000000/lit
std::size_t FillRecords(const RecordJob& job, FrameConstants& f, std::size_t begin,
                        std::size_t end, ShadeExtremes& extremes);

}  // namespace ell
