// Everything derived once per frame: camera basis and pixel -> ray
// mapping, per-ellipsoid eye-space constants, the tile grid and each tile's candidates.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "src/plan/frame_constants.h"
#include "src/plan/precision.h"
#include "src/plan/screen_bounds.h"
#include "src/scene/scene.h"

namespace ell {

// Tile lists hold 32-bit offsets; the plan refuses a frame whose lists would need more.
inline constexpr std::uint64_t kMaxCandidateEntries = (1ull << 32) - 1;

struct PlanOptions {
  int width = kDefaultImageSize;
  int height = kDefaultImageSize;
  ShadeMode mode = ShadeMode::kLit;
  // 0: chosen from the frame size and thread count (see ChooseTileSize). Either way the plan
  // rounds it up to a multiple of kMaxPacketLanes (FramePlan::tile_size).
  int tile_size = 0;
  int threads = 1;    // only used to choose the tile size
  bool cull = true;   // false: every ellipsoid is a candidate of every tile (brute force)
  Formula formula = Formula::kPixel;  // the SIMD kernels' quadratic (src/plan/frame_constants.h)
  RsqrtMode rsqrt = RsqrtMode::kAuto;  // lit shading's 1 / |N| and 1 / |H| (the same)
  // The scalar paths' double-precision constants and materials (FrameConstants::ox .. c,
  // material; kernels/scalar.h). The SIMD kernels read only the float records, so a plan
  // for them leaves these out: 144 bytes an ellipsoid less to write.
  bool double_records = true;
  // The kernel the plan is for: which ellipsoids its float arithmetic renders within the
  // stated precision, the others routed to the double path (FramePlan::double_path). A plan
  // that routes any has the double records whatever `double_records` says.
  KernelFamily family = KernelFamily::kSimd;
  // false: no ellipsoid leaves the float path, so its arithmetic's own errors show (what
  // tools/error_vs_time reports when it compares the formulas); the image may then break
  // the stated precision.
  bool route = true;
  // The Highway target of the plan's own SIMD code (bounds, records, sorts), as its bit
  // (HWY_AVX2, ...); 0: the best this CPU supports. Every target plans the same bytes.
  std::int64_t simd_target = 0;
};

struct Tile {
  int x0, y0, x1, y1;
};

// The frame's tiles: a grid of `tile_size` px squares, row-major, the last column and row
// cut by the frame's edges. Computed, not stored: a big frame has hundreds of thousands of
// tiles, and an array of them cost every plan the page faults of fresh memory.
// PERF: `--stats` plan at 16384^2 canonical
class TileGrid {
 public:
  TileGrid() = default;
  TileGrid(int width, int height, int tile_size)
      : width_(width),
        height_(height),
        size_(tile_size),
        tiles_x_(std::size_t((width + tile_size - 1) / tile_size)),
        tiles_y_(std::size_t((height + tile_size - 1) / tile_size)) {}
  std::size_t size() const { return tiles_x_ * tiles_y_; }
  std::size_t tiles_x() const { return tiles_x_; }
  Tile operator[](std::size_t k) const {
    const int x0 = int(k % tiles_x_) * size_, y0 = int(k / tiles_x_) * size_;
    return {x0, y0, std::min(x0 + size_, width_), std::min(y0 + size_, height_)};
  }

  class Iterator {
   public:
    Iterator(const TileGrid* grid, std::size_t k) : grid_(grid), k_(k) {}
    Tile operator*() const { return (*grid_)[k_]; }
    Iterator& operator++() { return ++k_, *this; }
    bool operator!=(const Iterator& o) const { return k_ != o.k_; }

   private:
    const TileGrid* grid_;
    std::size_t k_;
  };
  Iterator begin() const { return {this, 0}; }
  Iterator end() const { return {this, size()}; }

 private:
  int width_ = 0, height_ = 0, size_ = 1;
  std::size_t tiles_x_ = 0, tiles_y_ = 0;
};

// Camera basis (docs/contract.md "The view", as glm::lookAt builds it).
struct ViewBasis {
  glm::dvec3 look;   // normalize(lookat)
  glm::dvec3 right;  // normalize(look x up)
  glm::dvec3 down;   // look x right: the orthonormalised -up, image rows grow along it
  double window_width, window_height;
};

// Where the plan's time went (--stats): per-ellipsoid constants and records, screen bounds
// with the tile counts and the tile order, the tiles' occlusion bounds, the list counts,
// prefix sum and fill, the per-tile sorts.
struct PlanTimings {
  double constants_ms = 0, bounds_ms = 0, occlusion_ms = 0, lists_ms = 0, sort_ms = 0;
};

struct FramePlan {
  FrameConstants frame;
  PlanTimings timings;
  ViewBasis view;
  bool culled = true;
  int tile_size = 0;
  std::int64_t simd_target = 0;  // PlanOptions::simd_target, resolved (never 0)
  TileGrid tiles;
  // Tile k's candidates for the float kernel are candidates[tile_range[k].begin ..
  // tile_range[k].end), the plan's numbers of the ellipsoids (CandidateBounds: a culled plan
  // numbers them in tile order), sorted by ascending frame.bounds[id].t_min, then number:
  // the ellipsoids whose screen rectangle overlaps the tile, less (in kPixel plans for the
  // SIMD kernels, no double records) those whose float polynomial is negative at every pixel
  // of it. Brute force: every tile shares one list of every ellipsoid, in the scene's order.
  // The ellipsoids routed to the double path (double_path) that overlap the tile follow, up
  // to double_path_end[k]: the float kernel never sees them, the double path reads the
  // whole list (the candidates of it that meet each rectangle it traces).
  struct Range {
    std::uint32_t begin, end;
  };
  BigVector<Range> tile_range;
  BigVector<std::uint32_t> candidates;
  BigVector<std::uint32_t> double_path_end;  // per tile; empty when none is routed
  // Per tile, 1 when the screen rectangle of a routed ellipsoid (DoublePathBounds) holds it:
  // the double path traces all of it, and its list may leave out routed ellipsoids hidden
  // there (occlusion) whose rectangles it would otherwise trace. Empty when none is routed.
  BigVector<std::uint8_t> double_path_whole;
  // Culled kPixel plans for the SIMD kernels (no double records): per tile, the plan's
  // number of its only candidate when that one is near-only and its float discriminant
  // polynomial is positive at every pixel of the tile (TileJob::cover: an unlit frame's
  // renderer fills such tiles with its colour, a lit one's kernel shades them without
  // tests), else -1. Empty for other plans.
  BigVector<std::int32_t> tile_cover;
  // Per ellipsoid (the plan's number), 1 where the plan's float kernel cannot meet the stated
  // precision (ChooseRoute, src/plan/precision.h) or its float records leave the kernels'
  // range: the float kernel never sees it, and the renderer traces every pixel of its
  // screen rectangle with the double path after the kernel. Such an ellipsoid is never left
  // out of a tile's list by its float polynomial. Empty when none is routed.
  BigVector<std::uint8_t> double_path;
  std::size_t double_path_count = 0;
  // Ellipsoids the float path renders without the cheap normal (Route::kFloatOffsetNormal).
  std::size_t offset_normal_count = 0;
  // The screen rectangles the double path traces, where they are not frame.bounds (a brute-
  // force plan, whose bounds are the whole frame: the same pixels as a culled plan's); else
  // empty.
  BigVector<CandidateBounds> double_path_bounds;
  // Lit frames in which a light may sit straight behind a hit (frame.h_bounded false): per
  // light that can, the pixels whose rays pass so near the direction to it that the float
  // kernels' half vector H = L + V is too short to decide the specular term
  // (docs/accuracy.md, "A light straight behind a hit"). The double path traces them as it
  // does a routed ellipsoid's rectangle. Else empty.
  std::vector<PixelRect> double_path_rects;
  const CandidateBounds& DoublePathBounds(std::size_t id) const {
    return double_path_bounds.empty() ? frame.bounds[id] : double_path_bounds[id];
  }

  std::size_t NumCandidates(std::size_t tile) const {
    return tile_range[tile].end - tile_range[tile].begin;
  }
  // The float kernel's candidates and then the routed ones (the double path's list).
  std::size_t NumDoublePathCandidates(std::size_t tile) const {
    return (double_path_end.empty() ? tile_range[tile].end : double_path_end[tile]) -
           tile_range[tile].begin;
  }
  // Whether the double path traces pixels of the tile: a routed ellipsoid in its list, or
  // one of double_path_rects over it (and a candidate to hit there).
  bool HasDoublePath(std::size_t tile) const {
    if (!double_path_whole.empty() && double_path_whole[tile]) return true;
    if (!double_path_end.empty() && double_path_end[tile] != tile_range[tile].end) return true;
    if (double_path_rects.empty() || NumCandidates(tile) == 0) return false;
    const Tile t = tiles[tile];
    for (const PixelRect& r : double_path_rects)
      if (r.x0 < t.x1 && t.x0 < r.x1 && r.y0 < t.y1 && t.y0 < r.y1) return true;
    return false;
  }
  bool HasAnyDoublePath() const { return double_path_count > 0 || !double_path_rects.empty(); }
  // fn(x0, x1, y0, y1) for each rectangle the double path traces in tile k, clipped to it
  // (the whole tile where double_path_whole says so, else a routed candidate's, then
  // double_path_rects'); some may be empty.
  template <class Fn>
  void ForEachDoublePathRect(std::size_t k, Fn&& fn) const {
    const Tile t = tiles[k];
    if (!double_path_whole.empty() && double_path_whole[k]) return fn(t.x0, t.x1, t.y0, t.y1);
    const auto clipped = [&](int x0, int x1, int y0, int y1) {
      fn(std::max(t.x0, x0), std::min(t.x1, x1), std::max(t.y0, y0), std::min(t.y1, y1));
    };
    const std::uint32_t* c = Candidates(k);
    for (std::size_t j = NumCandidates(k); j < NumDoublePathCandidates(k); ++j) {
      const CandidateBounds& b = DoublePathBounds(c[j]);
      clipped(b.x0, b.x1, b.y0, b.y1);
    }
    if (NumDoublePathCandidates(k) == 0) return;
    for (const PixelRect& r : double_path_rects) clipped(r.x0, r.x1, r.y0, r.y1);
  }
  // The candidates the double path traces rectangle [x0, x1) x [y0, y1) of tile k with: those
  // of its whole list whose screen rectangles meet it, into `out` (cleared first).
  void DoublePathCandidates(std::size_t k, int x0, int x1, int y0, int y1,
                            std::vector<std::uint32_t>& out) const {
    out.clear();
    const std::uint32_t* c = Candidates(k);
    for (std::size_t j = 0; j < NumDoublePathCandidates(k); ++j) {
      const CandidateBounds& b = frame.bounds[c[j]];
      if (b.x0 < x1 && x0 < b.x1 && b.y0 < y1 && y0 < b.y1) out.push_back(c[j]);
    }
  }
  const std::uint32_t* Candidates(std::size_t tile) const {
    return candidates.data() + tile_range[tile].begin;
  }
  std::int32_t TileCover(std::size_t tile) const {
    return tile_cover.empty() ? -1 : tile_cover[tile];
  }
  // How the SIMD kernel renders tile k (TilePath).
  TilePath Path(std::size_t tile) const {
    if (NumCandidates(tile) == 0) return TilePath::kBackground;
    if (TileCover(tile) >= 0) return TilePath::kCovered;
    if (frame.formula == Formula::kPixel && NumCandidates(tile) == 1 &&
        frame.pixel_quadric_f[Candidates(tile)[0]].near_only != 0.0f)
      return TilePath::kLone;
    return TilePath::kGeneral;
  }
  // Ray-ellipsoid tests of brute force: every pixel against every ellipsoid.
  double BruteForceTests() const {
    return double(frame.width) * frame.height * double(frame.count());
  }
};

ViewBasis MakeViewBasis(const Camera& camera, int width, int height);

// Window point P of pixel (i, j)'s centre (docs/contract.md "The view"); D = P - eye.
glm::dvec3 WindowPoint(const Camera& camera, const ViewBasis& view, int width, int height,
                       double i, double j);

// Mean candidates per tile above which a culled plan with a chosen tile size halves it to
// 16 px (BuildFramePlan).
inline constexpr std::uint64_t kCrowdedTileList = 48;

// Tile edge: about 8 tiles per thread at least, at most 32 px, at least 8 px (the plan
// makes it 16 px when the tile lists would be crowded: kCrowdedTileList).
int ChooseTileSize(int width, int height, int threads);

// The largest relative error e of 1 / |N| and 1 / |H| for which
// e diffuse + ((1 + e)^(2 n) - 1) specular <= kApproxRsqrtBudgetLevels / 255 (RsqrtMode):
// `diffuse` and `specular` the scene's largest terms of each kind (a material's coefficient
// times the lights' sum, per channel) and `n` the largest exponent of a material with a
// specular term. 1 when neither term is there. BuildFramePlan takes the maxima over the
// whole scene, each on its own: a bound for every ellipsoid, never tighter than one's own.
double RsqrtTolerance(double diffuse, double specular, double n);

// The same for all four of 1 / |N|, 1 / |H|, 1 / |L| and 1 / |D|, given `cos_min` > 0, a
// lower bound on the cosine of the angle between L and V at every hit (ShadeExtremes), so
// that |H| >= h = sqrt(2 + 2 cos_min). L's and V's errors (at most e each) move H by at most
// 2e and its direction by at most 4e / h, so N.H moves by at most
// D = (4e / h)(1 + e)^2 + 2e + e^2 and N.L by 2e + e^2; the largest e with
// (2e + e^2) diffuse + n (1 + D)^(n - 1) D specular <= kApproxRsqrtBudgetLevels / 255,
// `n` the largest exponent among materials with a specular term (the power's slope on
// [0, 1 + D]). 0 (always refine) when cos_min <= 0, or when a material with a specular
// term has an exponent in (0, 1) (`n_min`: then x^n has no slope bound at 0); never above
// RsqrtTolerance(diffuse, specular, n).
// `one_light_dots`: shading takes |H|^2 as 2 - 2 L.D / (|L| |D|) (AddOneLight), which is
// the moved H's |H|^2 less (1 + e_L)^2 + (1 + e_D)^2 - 2, at most 4e + 2e^2; as |H|^2 >= 2
// (cos_min > 0) that scales N.H by a further factor within 1 +- (2e + e^2), folded into D.
double RsqrtToleranceAll(double diffuse, double specular, double n, double n_min,
                         double cos_min, bool one_light_dots = false);

FramePlan BuildFramePlan(const Scene& scene, const PlanOptions& options);

// Scene facts the `info` command reports.
bool ContainsEye(const Scene& scene, std::size_t i);
// Whether the window plane (through the window centre, normal to the look direction)
// passes through ellipsoid i.
bool WindowPlaneCuts(const Scene& scene, std::size_t i);

}  // namespace ell
