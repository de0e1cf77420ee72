#include "src/plan/frame_plan.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <limits>
#include <mutex>
#include <cmath>
#include <cstring>
#include <functional>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <glm/exponential.hpp>
#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include "src/base/simd_targets.h"
#include "src/plan/plan_vectors.h"
#include "src/plan/tile_sort.h"

namespace ell {

// [doc:view-basis]
ViewBasis MakeViewBasis(const Camera& camera, int width, int height) {
  ViewBasis v;
  v.look = glm::normalize(camera.lookat);
  v.right = glm::normalize(glm::cross(v.look, camera.up));
  v.down = glm::cross(v.look, v.right);
  // Window extent: as given; one side given -> the other from W/H (square pixels);
  // none -> 1 unit along the shorter image side (docs/contract.md "The view").
  const double aspect = double(width) / double(height);
  if (camera.window_width && camera.window_height) {
    v.window_width = *camera.window_width;
    v.window_height = *camera.window_height;
  } else if (camera.window_width) {
    v.window_width = *camera.window_width;
    v.window_height = v.window_width / aspect;
  } else if (camera.window_height) {
    v.window_height = *camera.window_height;
    v.window_width = v.window_height * aspect;
  } else {
    v.window_width = width >= height ? aspect : 1.0;
    v.window_height = width >= height ? 1.0 : 1.0 / aspect;
  }
  return v;
}
// [/doc:view-basis]

// [doc:window-point]
glm::dvec3 WindowPoint(const Camera& camera, const ViewBasis& view, int width, int height,
                       double i, double j) {
  const glm::dvec3 centre = camera.eye + camera.window_distance * view.look;
  return centre + view.right * (view.window_width * ((i + 0.5) / width - 0.5)) +
         view.down * (view.window_height * ((j + 0.5) / height - 0.5));
}
// [/doc:window-point]

int ChooseTileSize(int width, int height, int threads) {
  // pbrt's ParallelFor2D rule: enough tiles that every thread gets about 8.
  const double pixels_per_tile = double(width) * height / (8.0 * std::max(threads, 1));
  const int edge = static_cast<int>(std::sqrt(pixels_per_tile));
  return std::clamp(edge, 8, 32);
}

namespace {

// The largest e in [0, 1] with error(e) <= budget, for an error that rises with e: by
// bisection.
template <class Error>
double LargestWithin(const Error& error, double budget) {
  double lo = 0.0, hi = 1.0;  // error(lo) <= budget throughout
  if (error(hi) <= budget) return hi;
  for (int k = 0; k < 64; ++k) {
    const double mid = 0.5 * (lo + hi);
    (error(mid) <= budget ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

double RsqrtTolerance(double diffuse, double specular, double n) {
  const double budget = kApproxRsqrtBudgetLevels / 255.0;
  const auto error = [&](double e) {
    return e * diffuse + (specular > 0.0 ? std::expm1(2.0 * n * std::log1p(e)) * specular : 0.0);
  };
  return LargestWithin(error, budget);
}

double RsqrtToleranceAll(double diffuse, double specular, double n, double n_min,
                         double cos_min, bool one_light_dots) {
  if (cos_min <= 0.0 || (specular > 0.0 && n_min < 1.0)) return 0.0;
  const double h = std::sqrt(2.0 + 2.0 * std::min(cos_min, 1.0));
  const auto error = [&](double e) {
    const double dot = 2.0 * e + e * e;  // (1 + e)^2 - 1: two factors' errors
    double moved = 4.0 * e / h * (1.0 + e) * (1.0 + e) + dot;
    if (one_light_dots) moved += dot + moved * dot;  // |H|^2 from the angle alone
    const double slope = n >= 1.0 ? n * std::exp((n - 1.0) * std::log1p(moved)) : 0.0;
    return dot * diffuse + (specular > 0.0 ? slope * moved * specular : 0.0);
  };
  return std::min(LargestWithin(error, kApproxRsqrtBudgetLevels / 255.0),
                  RsqrtTolerance(diffuse, specular, n));
}

namespace {

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

// Pixel coordinate -> tile coordinate on a grid of `size` px: a shift when the size is a
// power of two (the chosen sizes are), which the binning's passes do six times an
// ellipsoid; a division otherwise. PERF: BM_Plan/random1000000
struct TileDivider {
  explicit TileDivider(int size)
      : size(size), shift(std::has_single_bit(unsigned(size)) ? std::countr_zero(unsigned(size)) : -1) {}
  int operator()(int px) const { return shift >= 0 ? px >> shift : px / size; }
  std::size_t Tiles(int pixels) const { return std::size_t((*this)(pixels + size - 1)); }
  int size, shift;
};

bool Hidden(const CandidateBounds& b) { return b.x0 >= b.x1 || b.y0 >= b.y1; }

// Screen bounds per ellipsoid, in the scene's order, in parallel. Returns the number of list
// entries tiles of `probe_tile` px would hold (for the choice of tile size).
std::uint64_t ComputeBounds(const Scene& scene, FramePlan& plan, int probe_tile) {
  FrameConstants& f = plan.frame;
  const Ellipsoids& e = scene.ellipsoids;
  const std::size_t n = e.size();
  f.bounds.resize(n);
  const TileDivider tile(probe_tile);
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n), std::uint64_t(0),
      [&](const auto& range, std::uint64_t entries) {
        FillBounds(e, scene.camera.eye, plan.view, scene.camera.window_distance, f.width,
                   f.height, range.begin(), range.end(), f.bounds.data(), plan.simd_target);
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const CandidateBounds& b = f.bounds[i];
          if (Hidden(b)) continue;
          entries += std::uint64_t(tile(b.x1 - 1) - tile(b.x0) + 1) *
                     std::uint64_t(tile(b.y1 - 1) - tile(b.y0) + 1);
        }
        return entries;
      },
      std::plus<>());
}

// Items 0 .. n-1 into `num_bins` lists, in parallel and without atomics: the items are cut
// into a few chunks, each chunk counts its entries per bin, a prefix sum over (bin, chunk)
// gives every chunk its own cursor in every list, and the chunks fill in parallel. Each list
// comes out in item order whatever the thread count. `for_each_bin(i, emit)` calls emit(b)
// for every bin item i goes to; the lists hold item(i). PERF: BM_Plan/random1000000
// (shared atomic counters bounced between the cores: the lists took longer on 2 threads
// than on 1).
template <class ForEachBin, class Item, class T>
void BinItems(std::size_t n, std::size_t num_bins, const ForEachBin& for_each_bin,
              const Item& item, BigVector<FramePlan::Range>& range, BigVector<T>& items) {
  // A chunk per 32768 items, at most 4 per thread, and no more than keep the counts (chunks
  // x bins) within 2^24 entries beyond one chunk's: a 2^34-pixel frame has 2^24 tiles of 32 px.
  constexpr std::size_t kChunkItems = 32768, kCountBudget = std::size_t(1) << 24;
  const std::size_t chunks = std::clamp<std::size_t>(
      (n + kChunkItems - 1) / kChunkItems, 1,
      std::min(4 * std::size_t(std::max(1, tbb::this_task_arena::max_concurrency())),
               std::max<std::size_t>(1, kCountBudget / std::max<std::size_t>(num_bins, 1))));
  const auto chunk_begin = [&](std::size_t c) { return n * c / chunks; };
  // cursor[c * num_bins + b]: chunk c's count in bin b, then where it writes next.
  BigVector<std::uint32_t> cursor(chunks * num_bins);
  tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
    std::uint32_t* count = cursor.data() + c * num_bins;
    std::fill(count, count + num_bins, 0u);
    for (std::size_t i = chunk_begin(c); i != chunk_begin(c + 1); ++i)
      for_each_bin(i, [&](std::size_t b) { ++count[b]; });
  });
  range.resize(num_bins);
  std::uint64_t total = 0;
  for (std::size_t b = 0; b < num_bins; ++b) {
    const std::uint64_t begin = total;
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::uint32_t k = cursor[c * num_bins + b];
      cursor[c * num_bins + b] = std::uint32_t(total);
      total += k;
    }
    // Indices are 32-bit: refuse before they wrap (a scene of huge, overlapping ellipsoids
    // on a fine tile grid), rather than render garbage.
    if (total > kMaxCandidateEntries)
      throw std::length_error("the scene's tile lists would hold more than " +
                              std::to_string(kMaxCandidateEntries) +
                              " entries: use bigger tiles (--tile) or fewer large ellipsoids");
    range[b] = {std::uint32_t(begin), std::uint32_t(total)};
  }
  items.resize(total);
  tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
    std::uint32_t* next = cursor.data() + c * num_bins;
    for (std::size_t i = chunk_begin(c); i != chunk_begin(c + 1); ++i) {
      const T value = item(i);
      for_each_bin(i, [&](std::size_t b) { items[next[b]++] = value; });
    }
  });
}

// Calls fn(k, tx, ty) for every tile of plan's grid that rectangle r overlaps: its index and
// its column and row in the grid.
template <class Fn>
void ForEachTile(const FramePlan& plan, const TileDivider& tile, const CandidateBounds& r,
                 const Fn& fn) {
  const std::size_t tiles_x = tile.Tiles(plan.frame.width);
  // Locals: fn's stores may alias r (int and unsigned), which would reload and divide again.
  const int tx0 = tile(r.x0), tx1 = tile(r.x1 - 1), ty0 = tile(r.y0), ty1 = tile(r.y1 - 1);
  for (int ty = ty0; ty <= ty1; ++ty)
    for (int tx = tx0; tx <= tx1; ++tx) fn(std::size_t(ty) * tiles_x + std::size_t(tx), tx, ty);
}

// The plan's order of a culled frame's ellipsoids: by the tile that holds the top-left
// corner of their rectangle, in the scene's order within a tile, hidden ones last. A tile's
// candidates then sit together in the records instead of all over them (the kernels' record
// loads missed the cache at a million ellipsoids). PERF: BM_Ours/random1000000
BigVector<std::uint32_t> TileOrder(const FramePlan& plan, const BigVector<CandidateBounds>& b) {
  const std::size_t num_tiles = plan.tiles.size();
  BigVector<FramePlan::Range> range;
  BigVector<std::uint32_t> order;
  const TileDivider tile(plan.tile_size);
  const std::size_t tiles_x = tile.Tiles(plan.frame.width);
  BinItems(
      b.size(), num_tiles + 1,
      [&](std::size_t i, auto&& emit) {
        if (Hidden(b[i])) return emit(num_tiles);
        emit(std::size_t(tile(b[i].y0)) * tiles_x + std::size_t(tile(b[i].x0)));
      },
      [](std::size_t i) { return std::uint32_t(i); }, range, order);
  return order;
}

// Margin, relative to the sum of its terms' magnitudes, by which a candidate's discriminant
// polynomial must be positive at a tile's pixels for it to cover the tile, or negative for it
// to miss the tile: the kernels evaluate it in float (offsets u, v with relative error 2^-24,
// a few rounded FMAs), an error of a few 1e-7 of that sum.
constexpr double kCoverMargin = 1e-5;

// A candidate's discriminant polynomial (PixelQuadricF) in double, at pixel offsets (u, v).
struct PixelPolynomial {
  double q0, qu, qv, quu, quv, qvv;
  explicit PixelPolynomial(const PixelQuadricF& p)
      : q0(p.q0), qu(p.qu), qv(p.qv), quu(p.quu), quv(p.quv), qvv(p.qvv) {}
  double At(double u, double v) const {
    return q0 + u * qu + v * qv + u * u * quu + u * v * quv + v * v * qvv;
  }
  // The sum of the terms' magnitudes at any (u, v) with |u| <= u_max, |v| <= v_max.
  double Size(double u_max, double v_max) const {
    return std::abs(q0) + u_max * std::abs(qu) + v_max * std::abs(qv) +
           u_max * u_max * std::abs(quu) + u_max * v_max * std::abs(quv) +
           v_max * v_max * std::abs(qvv);
  }
};

// Whether the polynomial's quadratic part is negative definite: a bounded silhouette (an
// ellipse on the screen), whose disc is largest at one point and falls away from it.
bool BoundedSilhouette(const PixelQuadricF& p) {
  return p.quu < 0 && p.qvv < 0 && 4.0 * double(p.quu) * double(p.qvv) - double(p.quv) * p.quv > 0;
}

// Whether candidate p's float polynomial is positive at every pixel of tile t as the kernels
// evaluate it (by `margin` of its terms' magnitudes), so each is a hit. Bounded silhouette:
// its smallest value over the tile's rectangle of pixel centres is at one of the four corner
// pixels.
bool CoversTile(const PixelQuadricF& p, const Tile& t, double margin = kCoverMargin) {
  if (!BoundedSilhouette(p)) return false;
  const PixelPolynomial poly(p);
  for (const int x : {t.x0, t.x1 - 1})
    for (const int y : {t.y0, t.y1 - 1}) {
      const double u = double(x) - double(p.xe), v = double(y) - double(p.ye);
      if (!(poly.At(u, v) > margin * poly.Size(std::abs(u), std::abs(v)))) return false;
    }
  return true;
}

// Margin (relative, as kCoverMargin) by which an occluder's polynomial must be positive at a
// tile's corners, or a routed candidate's negative over a tile to miss it: far beyond the
// float kernels' error and the float coefficients' rounding, so that the double path, which
// decides from the exact geometry, hits (misses) there too.
constexpr double kOccluderMargin = 1e-3;

// Whether candidate p's float polynomial is negative at every pixel of a tile as the kernels
// evaluate it, so no ray of the tile can hit it (a tile of its rectangle outside its
// silhouette). For a bounded silhouette (BoundedSilhouette) only: the polynomial's largest
// value over a tile's rectangle of pixel centres is at its peak when that lies inside, else
// on an edge, at that edge's own peak clamped to the edge. The per-ellipsoid terms are
// formed once, for every tile of its rectangle.
class SilhouetteMiss {
 public:
  explicit SilhouetteMiss(const PixelQuadricF& p, double margin = kCoverMargin)
      : poly_(p), xe_(p.xe), ye_(p.ye), inv_2quu_(0.5 / poly_.quu), inv_2qvv_(0.5 / poly_.qvv),
        margin_(margin) {
    const double det = 4.0 * poly_.quu * poly_.qvv - poly_.quv * poly_.quv;
    u_peak_ = (poly_.quv * poly_.qv - 2.0 * poly_.qvv * poly_.qu) / det;  // the gradient's zero
    v_peak_ = (poly_.quv * poly_.qu - 2.0 * poly_.quu * poly_.qv) / det;
  }
  bool Misses(const Tile& t) const {
    const double u0 = double(t.x0) - xe_, u1 = double(t.x1 - 1) - xe_;
    const double v0 = double(t.y0) - ye_, v1 = double(t.y1 - 1) - ye_;
    if (u0 <= u_peak_ && u_peak_ <= u1 && v0 <= v_peak_ && v_peak_ <= v1) return false;
    double most = -std::numeric_limits<double>::infinity();
    for (const double v : {v0, v1}) {  // rows: the peak in u at -(qu + quv v) / (2 quu)
      const double u = std::clamp(-(poly_.qu + poly_.quv * v) * inv_2quu_, u0, u1);
      most = std::max(most, poly_.At(u, v));
    }
    for (const double u : {u0, u1}) {  // columns: the peak in v at -(qv + quv u) / (2 qvv)
      const double v = std::clamp(-(poly_.qv + poly_.quv * u) * inv_2qvv_, v0, v1);
      most = std::max(most, poly_.At(u, v));
    }
    const double size = poly_.Size(std::max(std::abs(u0), std::abs(u1)),
                                   std::max(std::abs(v0), std::abs(v1)));
    return most < -margin_ * size;
  }

 private:
  PixelPolynomial poly_;
  double xe_, ye_, inv_2quu_, inv_2qvv_, margin_, u_peak_ = 0, v_peak_ = 0;
};

// An upper bound on the t of every visible hit of an ellipsoid the eye is outside of and
// that lies wholly beyond the window: a visible point faces the eye, which in the
// ellipsoid's unit space (y = (X - C) / A, the eye at g) is y.g >= 1, a cap of the unit
// sphere; the deepest point of the cap along the look direction bounds the hit's depth,
// and t = depth / window distance (every ray's D has that component along it). Slack of
// 1e-3 of the depth and of the ellipsoid's depth extent covers the float kernels' t.
double VisibleHitBound(const glm::dvec3& eye, const glm::dvec3& look, double window_distance,
                       const glm::dvec3& centre, const glm::dvec3& axes) {
  const glm::dvec3 g = (eye - centre) / axes, h = look * axes;
  const double gg = glm::dot(g, g), hh = glm::dot(h, h);
  if (!(gg > 1.0)) return std::numeric_limits<double>::infinity();
  const double s = 1.0 / std::sqrt(gg), hn = std::sqrt(hh);
  const double hg = glm::dot(h, g) * s;  // h along g's direction
  const double cap = hg >= s * hn ? hn
                                  : hg * s + std::sqrt(std::max(0.0, hh - hg * hg)) *
                                                 std::sqrt(std::max(0.0, 1.0 - s * s));
  const double depth = glm::dot(centre - eye, look) + cap;
  return (depth * (1.0 + 1e-3) + 2e-3 * hn) / window_distance;
}


// A float at or above t.
float UpperBoundF(double t) {
  float v = float(t);
  if (double(v) < t) v = std::nextafter(v, std::numeric_limits<float>::infinity());
  return v;
}

// Occlusion in the plan. Per tile, a bound on the t of the nearest hit at each of its pixels:
// the smallest VisibleHitBound of the ellipsoids that lie beyond the window and whose
// silhouette covers the tile (a bounded silhouette positive at its corners by
// kOccluderMargin). A candidate whose t_min is at or beyond it is never reached by the
// kernels' early exit (each lane's hit is nearer), nor by the double path's, so the lists
// leave it out and the image is the same. Found on two levels, coarse tiles of kCoarse x
// kCoarse tiles first and then tiles only within coarse tiles that an ellipsoid does not
// cover and is not hidden in, so the cost follows the silhouettes' edges, not their areas.
// Whole(k): some routed ellipsoid's double-path rectangle holds tile k, so the double path
// traces all of it (FramePlan::double_path_whole) and a hidden routed candidate is not
// needed there for its rectangle either.
class Occlusion {
 public:
  static constexpr int kCoarse = 8;

  Occlusion(const FramePlan& plan, const Scene& scene, const BigVector<std::uint32_t>& order)
      : size_(plan.tile_size),
        tile_(plan.tile_size),
        width_(plan.frame.width),
        height_(plan.frame.height),
        tiles_x_(plan.tiles.tiles_x()),
        tiles_y_(plan.tiles.size() / plan.tiles.tiles_x()),
        coarse_(width_, height_, kCoarse * size_),
        coarse_x_(coarse_.tiles_x()) {
    const FrameConstants& f = plan.frame;
    const std::size_t n = f.bounds.size();
    const bool routed = plan.double_path_count > 0;
    constexpr float kInf = std::numeric_limits<float>::infinity();
    coarse_t_.assign(coarse_.size(), FloatBits(kInf));
    fine_t_.assign(plan.tiles.size(), FloatBits(kInf));
    if (routed) {
      coarse_whole_.assign(coarse_.size(), 0);
      fine_whole_.assign(plan.tiles.size(), 0);
    }
    const auto set = [](std::uint8_t& flag) {
      std::atomic_ref<std::uint8_t>(flag).store(1, std::memory_order_relaxed);
    };
    // Pass 1: the coarse tiles each ellipsoid covers or (routed) holds; those the second pass
    // visits, with their bounds (+inf: routed only), in `next`.
    struct Next {
      std::uint32_t id, bound;
    };
    tbb::enumerable_thread_specific<std::vector<Next>> next;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& r) {
      std::vector<Next>& mine = next.local();
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const CandidateBounds& b = f.bounds[i];
        if (Hidden(b)) continue;
        const bool on_double_path = routed && plan.double_path[i];
        if (on_double_path)
          ForTilesInside(plan.DoublePathBounds(i), true, [](std::size_t) { return false; },
                         [&](std::size_t c) { set(coarse_whole_[c]); }, nullptr);
        std::uint32_t bound = FloatBits(kInf);
        if (b.x1 - b.x0 >= size_ && b.y1 - b.y0 >= size_) {
          const PixelQuadricF& p = f.pixel_quadric_f[i];
          const std::size_t s = order.empty() ? i : order[i];
          const double t =
              p.near_only == 0.0f || !BoundedSilhouette(p)
                  ? kInf
                  : VisibleHitBound(scene.camera.eye, plan.view.look, scene.camera.window_distance,
                                    scene.ellipsoids.Centre(s), scene.ellipsoids.Axes(s));
          if (t < std::numeric_limits<float>::max()) {
            bound = FloatBits(UpperBoundF(t));
            ForTilesInside(b, true, [](std::size_t) { return false; }, [&](std::size_t c) {
              if (CoversTile(p, CoarseRect(c), kOccluderMargin)) AtomicMin(coarse_t_[c], bound);
            }, nullptr);
          }
        }
        if (on_double_path || bound != FloatBits(kInf)) mine.push_back({std::uint32_t(i), bound});
      }
    });
    std::vector<Next> visit;
    for (const std::vector<Next>& v : next) visit.insert(visit.end(), v.begin(), v.end());
    // Pass 2: the tiles of the coarse tiles the first pass did not decide.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, visit.size(), 16), [&](const auto& r) {
      for (std::size_t j = r.begin(); j != r.end(); ++j) {
        const std::size_t i = visit[j].id;
        const CandidateBounds& b = f.bounds[i];
        if (routed && plan.double_path[i])
          ForTilesInside(plan.DoublePathBounds(i), true,
                         [&](std::size_t c) { return coarse_whole_[c] != 0; }, nullptr,
                         [&](std::size_t k, std::size_t) { set(fine_whole_[k]); });
        const std::uint32_t mine = visit[j].bound;
        if (mine == FloatBits(kInf)) continue;
        const PixelQuadricF& p = f.pixel_quadric_f[i];
        const std::uint32_t t_min = FloatBits(b.t_min);
        ForTilesInside(
            b, true,
            // Covered there by a bound no farther than its own, or hidden there.
            [&](std::size_t c) { return coarse_t_[c] <= mine || t_min >= coarse_t_[c]; }, nullptr,
            [&](std::size_t k, std::size_t) {
              if (CoversTile(p, plan.tiles[k], kOccluderMargin)) AtomicMin(fine_t_[k], mine);
            });
      }
    });
    // Per coarse tile, the nearest bound of any of its tiles: a candidate nearer than it is
    // hidden in none of them, with no test per tile.
    coarse_min_ = coarse_t_;
    for (std::size_t k = 0; k < fine_t_.size(); ++k)
      coarse_min_[CoarseOf(k)] = std::min(coarse_min_[CoarseOf(k)], fine_t_[k]);
    nearest_ = std::bit_cast<float>(*std::min_element(coarse_min_.begin(), coarse_min_.end()));
  }

  // Whether a candidate with this t_min is nearer than every bound of the tiles of rectangle
  // r, so hidden in none of them: from the coarse tiles' nearest bounds when r spans few,
  // else the frame's.
  bool HiddenNowhere(const CandidateBounds& r, float t_min) const {
    const int cx0 = tile_(r.x0) / kCoarse, cx1 = tile_(r.x1 - 1) / kCoarse;
    const int cy0 = tile_(r.y0) / kCoarse, cy1 = tile_(r.y1 - 1) / kCoarse;
    if ((cx1 - cx0 + 1) * (cy1 - cy0 + 1) > 4) return t_min < nearest_;
    const std::uint32_t t = FloatBits(t_min);
    for (int cy = cy0; cy <= cy1; ++cy)
      for (int cx = cx0; cx <= cx1; ++cx)
        if (t >= coarse_min_[std::size_t(cy) * coarse_x_ + std::size_t(cx)]) return false;
    return true;
  }

  // Whether tile k (in coarse tile c) leaves out a candidate with this t_min (routed: on the
  // double path).
  bool Hides(std::size_t k, std::size_t c, float t_min, bool routed) const {
    const std::uint32_t t = FloatBits(t_min);
    return t >= coarse_min_[c] && t >= std::min(fine_t_[k], coarse_t_[c]) &&
           (!routed || fine_whole_[k] || coarse_whole_[c]);
  }
  // Whether every tile of coarse tile c leaves it out.
  bool HidesCoarse(std::size_t c, float t_min, bool routed) const {
    return FloatBits(t_min) >= coarse_t_[c] && (!routed || coarse_whole_[c]);
  }
  bool Whole(std::size_t k, std::size_t c) const {
    return !fine_whole_.empty() && (fine_whole_[k] || coarse_whole_[c]);
  }
  bool CoarseWhole(std::size_t c) const { return !coarse_whole_.empty() && coarse_whole_[c]; }
  Tile CoarseRect(std::size_t c) const { return coarse_[c]; }
  std::size_t CoarseOf(std::size_t k) const {
    return (k / tiles_x_) / kCoarse * coarse_x_ + (k % tiles_x_) / kCoarse;
  }

  // For the tiles of rectangle r (`inside`: only those whose pixels all lie in it), a coarse
  // tile at a time: coarse(c) for a coarse tile wholly among them, else, unless skip(c),
  // fine(k, c) for each of them in it. A null coarse or fine takes the other way.
  template <class Skip, class Coarse, class Fine>
  void ForTilesInside(const CandidateBounds& r, bool inside, const Skip& skip,
                      const Coarse& coarse, const Fine& fine) const {
    int tx0, ty0, tx1, ty1;  // inclusive
    if (inside) {
      tx0 = tile_(r.x0 + size_ - 1), ty0 = tile_(r.y0 + size_ - 1);
      tx1 = (r.x1 >= width_ ? int(tiles_x_) : tile_(r.x1)) - 1;
      ty1 = (r.y1 >= height_ ? int(tiles_y_) : tile_(r.y1)) - 1;
    } else {
      tx0 = tile_(r.x0), ty0 = tile_(r.y0), tx1 = tile_(r.x1 - 1), ty1 = tile_(r.y1 - 1);
    }
    if (tx0 > tx1 || ty0 > ty1) return;
    for (int cy = ty0 / kCoarse; cy <= ty1 / kCoarse; ++cy)
      for (int cx = tx0 / kCoarse; cx <= tx1 / kCoarse; ++cx) {
        const std::size_t c = std::size_t(cy) * coarse_x_ + std::size_t(cx);
        const int y0 = std::max(ty0, cy * kCoarse), x0 = std::max(tx0, cx * kCoarse);
        const int y1 = std::min({ty1, cy * kCoarse + kCoarse - 1, int(tiles_y_) - 1});
        const int x1 = std::min({tx1, cx * kCoarse + kCoarse - 1, int(tiles_x_) - 1});
        const bool all = y0 == cy * kCoarse && x0 == cx * kCoarse &&
                         y1 == std::min(cy * kCoarse + kCoarse, int(tiles_y_)) - 1 &&
                         x1 == std::min(cx * kCoarse + kCoarse, int(tiles_x_)) - 1;
        if constexpr (!std::is_same_v<Coarse, std::nullptr_t>) {
          if (all) coarse(c);
          if (all || std::is_same_v<Fine, std::nullptr_t>) continue;
        }
        if constexpr (!std::is_same_v<Fine, std::nullptr_t>) {
          if (skip(c)) continue;
          for (int ty = y0; ty <= y1; ++ty)
            for (int tx = x0; tx <= x1; ++tx) fine(std::size_t(ty) * tiles_x_ + std::size_t(tx), c);
        }
      }
  }

 private:
  static std::uint32_t FloatBits(float v) { return std::bit_cast<std::uint32_t>(v); }
  static void AtomicMin(std::uint32_t& slot, std::uint32_t v) {
    std::atomic_ref<std::uint32_t> a(slot);
    std::uint32_t now = a.load(std::memory_order_relaxed);
    while (v < now && !a.compare_exchange_weak(now, v, std::memory_order_relaxed)) {
    }
  }
  int size_;
  TileDivider tile_;
  int width_, height_;
  std::size_t tiles_x_, tiles_y_;
  TileGrid coarse_;  // tiles of kCoarse x kCoarse tiles
  std::size_t coarse_x_;
  BigVector<std::uint32_t> coarse_t_, fine_t_, coarse_min_;  // float bits; +inf: none
  BigVector<std::uint8_t> coarse_whole_, fine_whole_;
  float nearest_ = std::numeric_limits<float>::infinity();
};

// The tiles' candidate lists from the screen bounds (an ellipsoid whose rectangle is empty
// is hidden), each sorted by (t_min, number) on packed 64-bit keys, (float bits of t_min,
// which is positive) << 32 | number, which the lists are binned as: the bounds are read in
// order, once per ellipsoid. PERF: BM_Plan/random1000000 (the sort's comparator read
// bounds[] at random; then the keys' formation, from the lists, did). The ellipsoids routed
// to the double path come last in each list, past tile_range's end (double_path_end).
//
// `miss_test` (kPixel plans for the SIMD kernels): a tile of an ellipsoid's rectangle that
// its silhouette misses (SilhouetteMiss: the rectangle's corners) is left out of its list.
// PERF: BM_CanonicalTiles/avx3/*, BM_Frame/avx3/canonical*/16384
void BinIntoTiles(FramePlan& plan, const Scene& scene, const BigVector<std::uint32_t>& order,
                  bool miss_test) {
  FrameConstants& f = plan.frame;
  const std::size_t num_tiles = plan.tiles.size();
  const TileDivider tile(plan.tile_size);
  const int size = plan.tile_size;
  const bool routed = plan.double_path_count > 0;
  constexpr std::uint32_t kRoutedKey = 0x7fffffffu;
  auto clock = std::chrono::steady_clock::now();
  const Occlusion occlusion(plan, scene, order);
  plan.timings.occlusion_ms = Ms(clock);
  clock = std::chrono::steady_clock::now();
  BigVector<std::uint64_t> keys;
  BinItems(
      f.bounds.size(), num_tiles,
      [&](std::size_t i, auto&& emit) {
        const CandidateBounds& b = f.bounds[i];
        if (Hidden(b)) return;
        const bool on_double_path = routed && plan.double_path[i];
        const PixelQuadricF& p = f.pixel_quadric_f[i];
        // A rectangle one tile wide or high has no tile its silhouette misses (the silhouette
        // spans the rectangle, so it crosses every tile of a single column or row), and one
        // two tiles wide or high few: only rectangles of at least 3 x 3 tiles are tested.
        // PERF: BM_Plan/random1000000
        // A routed one: only where the double path traces the whole tile (its rectangle is not
        // needed there), by kOccluderMargin (the double path decides from the exact geometry).
        const bool test_miss = miss_test && tile(b.x1 - 1) - tile(b.x0) >= 2 &&
                               tile(b.y1 - 1) - tile(b.y0) >= 2 && BoundedSilhouette(p);
        // Nearer than every bound of its tiles (most small ellipsoids): nothing hides it, and a
        // routed one keeps every tile of its rectangle. PERF: BM_Plan/random1000000
        if (occlusion.HiddenNowhere(b, b.t_min)) {
          if (!test_miss || on_double_path)
            return ForEachTile(plan, tile, b, [&](std::size_t k, int, int) { emit(k); });
          const SilhouetteMiss miss(p);
          return ForEachTile(plan, tile, b, [&](std::size_t k, int tx, int ty) {
            const Tile t{tx * size, ty * size, std::min(tx * size + size, f.width),
                         std::min(ty * size + size, f.height)};
            if (!miss.Misses(t)) emit(k);
          });
        }
        const auto hidden_coarse = [&](std::size_t c) {
          return occlusion.HidesCoarse(c, b.t_min, on_double_path);
        };
        if (!test_miss)
          return occlusion.ForTilesInside(b, false, hidden_coarse, nullptr,
                                          [&](std::size_t k, std::size_t c) {
                                            if (!occlusion.Hides(k, c, b.t_min, on_double_path))
                                              emit(k);
                                          });
        const SilhouetteMiss miss(p, on_double_path ? kOccluderMargin : kCoverMargin);
        // A coarse tile the silhouette misses is skipped whole.
        const auto skip_coarse = [&](std::size_t c) {
          return hidden_coarse(c) ||
                 ((!on_double_path || occlusion.CoarseWhole(c)) && miss.Misses(occlusion.CoarseRect(c)));
        };
        occlusion.ForTilesInside(b, false, skip_coarse, nullptr, [&](std::size_t k, std::size_t c) {
          if (occlusion.Hides(k, c, b.t_min, on_double_path)) return;
          if ((!on_double_path || occlusion.Whole(k, c)) && miss.Misses(plan.tiles[k])) return;
          emit(k);
        });
      },
      [&](std::size_t i) {
        // t_min (never negative) orders by its bits; a routed ellipsoid's key is above every
        // float's (and its top bit clear, as SortDistinctKeys asks), so it sorts last.
        std::uint32_t bits = kRoutedKey;
        if (!routed || !plan.double_path[i]) std::memcpy(&bits, &f.bounds[i].t_min, sizeof bits);
        return std::uint64_t(bits) << 32 | i;
      },
      plan.tile_range, keys);
  plan.timings.lists_ms = Ms(clock);
  clock = std::chrono::steady_clock::now();
  plan.candidates.resize(keys.size());
  if (routed) {
    plan.double_path_end.resize(num_tiles);
    plan.double_path_whole.resize(num_tiles);
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, num_tiles), [&](const auto& range) {
    for (std::size_t t = range.begin(); t != range.end(); ++t) {
      FramePlan::Range& r = plan.tile_range[t];
      SortDistinctKeys(keys.data() + r.begin, r.end - r.begin, plan.simd_target);
      for (std::uint32_t k = r.begin; k != r.end; ++k)
        plan.candidates[k] = std::uint32_t(keys[k]);
      if (!routed) continue;
      plan.double_path_whole[t] = occlusion.Whole(t, occlusion.CoarseOf(t));
      plan.double_path_end[t] = r.end;
      while (r.end > r.begin && keys[r.end - 1] >> 32 == kRoutedKey) --r.end;
    }
  });
  plan.timings.sort_ms = Ms(clock);
}

// FramePlan::tile_cover: tiles with one candidate that is near-only (every lane it covers
// hits at its near root), whose rectangle holds the tile and whose silhouette covers it.
// PERF: BM_Frame/avx3/canonical-unlit/16384
void MarkCoveredTiles(FramePlan& plan) {
  const FrameConstants& f = plan.frame;
  plan.tile_cover.resize(plan.tiles.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, plan.tiles.size()), [&](const auto& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      plan.tile_cover[k] = -1;
      if (plan.NumCandidates(k) != 1) continue;
      const std::uint32_t id = plan.Candidates(k)[0];
      const Tile t = plan.tiles[k];
      const CandidateBounds& b = f.bounds[id];
      const PixelQuadricF& p = f.pixel_quadric_f[id];
      if (p.near_only != 0.0f && b.x0 <= t.x0 && t.x1 <= b.x1 && b.y0 <= t.y0 &&
          t.y1 <= b.y1 && CoversTile(p, t))
        plan.tile_cover[k] = std::int32_t(id);
    }
  });
}

// Depths along the unit look direction, from the eye, of an axis-aligned ellipsoid's nearest
// and farthest points (support function: sqrt(sum (look_k a_k)^2) either side of the centre).
struct DepthRange {
  double nearest, farthest;
};
DepthRange DepthAlongLook(const glm::dvec3& eye, const glm::dvec3& look, const glm::dvec3& centre,
                          const glm::dvec3& axes) {
  const double mid = glm::dot(centre - eye, look), support = glm::length(look * axes);
  return {mid - support, mid + support};
}

// The smallest a = |D / A|^2 over the pixel centres of rectangle b, as a lower bound. With
// w = 1 / A, a(x, y) = |p0 + x px + y py|^2 for p0 = w D00, px = w Dx, py = w Dy: a convex
// quadratic, smallest at its stationary point when that lies inside the rectangle, else on
// an edge at that edge's own minimum. Every minimum is formed without cancellation, from
// cross products (Lagrange's identity), as a flat ellipsoid's metric makes the quadratic
// nearly degenerate: its determinant as xx yy - xy^2 cancels to noise and its stationary
// point lands anywhere. In the plane's normal n = px x py the residual is p0.n / |n|; along
// an edge q + x e, |q x e|^2 / |e|^2.
double SmallestA(const FrameConstants& f, std::size_t k, const CandidateBounds& b) {
  const float* inv2 = f.pixel_quadric_f[k].inv2;  // 1 / A^2
  const glm::dvec3 w = glm::sqrt(glm::dvec3(inv2[0], inv2[1], inv2[2]));
  const glm::dvec3 p0 = w * f.dir00, px = w * f.dir_dx, py = w * f.dir_dy;
  const auto a_at = [&](double x, double y) {
    const glm::dvec3 d = w * (f.dir00 + x * f.dir_dx + y * f.dir_dy);
    return glm::dot(d, d);
  };
  const double lo_x = b.x0, hi_x = b.x1 - 1, lo_y = b.y0, hi_y = b.y1 - 1;
  const glm::dvec3 n = glm::cross(px, py);
  const double nn = glm::dot(n, n);
  if (nn > 0) {
    const double sx = -glm::dot(glm::cross(p0, py), n) / nn;
    const double sy = -glm::dot(glm::cross(px, p0), n) / nn;
    if (lo_x <= sx && sx <= hi_x && lo_y <= sy && sy <= hi_y) {
      const double r = glm::dot(p0, n);
      return r * r / nn;
    }
  }
  // The smallest of |q + x e|^2 over x in [lo, hi] (q the edge's point at x = 0).
  const auto edge = [&](const glm::dvec3& q, const glm::dvec3& e, double lo, double hi,
                        double at_lo, double at_hi) {
    const double ee = glm::dot(e, e);
    const double x = ee > 0 ? -glm::dot(q, e) / ee : lo;
    if (lo < x && x < hi) {
      const glm::dvec3 c = glm::cross(q, e);
      return glm::dot(c, c) / ee;
    }
    return std::min(at_lo, at_hi);
  };
  double best = std::numeric_limits<double>::infinity();
  for (const double y : {lo_y, hi_y})
    best = std::min(best, edge(w * (f.dir00 + y * f.dir_dy), px, lo_x, hi_x, a_at(lo_x, y),
                               a_at(hi_x, y)));
  for (const double x : {lo_x, hi_x})
    best = std::min(best, edge(w * (f.dir00 + x * f.dir_dx), py, lo_y, hi_y, a_at(x, lo_y),
                               a_at(x, hi_y)));
  return best;
}

// Whether the SIMD kernels' float discriminant polynomial of plan number k decides hits within
// the stated grazing precision over its rectangle b: evaluated in float it errs by a few
// ulps (8, unfused multiplies and adds included) of the sum of its terms' magnitudes
// (PixelPolynomial::Size), and the discriminant is a (1 - r^2): the error in 1 - r^2 must
// stay within half the precision, 1e-4 (src/verify/tolerances.h), at the smallest a.
constexpr double kPixelDiscMaxGrowth = 0.5 * 1e-4 / (8.0 * 0x1p-24);
bool PixelDiscHolds(const FrameConstants& f, std::size_t k, const CandidateBounds& b,
                    double window_distance) {
  const PixelQuadricF& p = f.pixel_quadric_f[k];
  const double u_max = std::max(std::abs(b.x0 - double(p.xe)), std::abs(b.x1 - 1 - double(p.xe)));
  const double v_max = std::max(std::abs(b.y0 - double(p.ye)), std::abs(b.y1 - 1 - double(p.ye)));
  const double size = PixelPolynomial(p).Size(u_max, v_max);
  // a = sum D_k^2 / A_k^2 >= |D|^2 min_k 1 / A_k^2, and |D| >= the window distance (D's
  // component along the look direction): when that bound already holds, no SmallestA.
  const double inv2_min = std::min({double(p.inv2[0]), double(p.inv2[1]), double(p.inv2[2])});
  const double wd2 = window_distance * window_distance;
  return size <= kPixelDiscMaxGrowth * wd2 * inv2_min ||
         size <= kPixelDiscMaxGrowth * SmallestA(f, k, b);
}

// Each ellipsoid's route (QuickFloat or ChooseRoute, and for the SIMD kernels
// PixelDiscHolds), in the plan's order, from its screen rectangle (the bounds of |D| over
// its rays): those for the double path into FramePlan::double_path, with those whose float
// records left the float kernels' range (`out_of_range`, per plan number; empty: none did).
// Returns 1 for those whose float shading must not take the cheap normal
// (MarkOffsetNormals), or nothing when there are none.
BigVector<std::uint8_t> RouteEllipsoids(const Scene& scene, const PlanOptions& options,
                     const glm::dvec3& diffuse_light, const glm::dvec3& specular_light,
                     const BigVector<std::uint32_t>& order,
                     const BigVector<std::uint8_t>& out_of_range, FramePlan& plan) {
  const FrameConstants& f = plan.frame;
  const std::size_t n = scene.ellipsoids.size();
  if (options.family == KernelFamily::kScalarDouble || !options.route || n == 0) return {};
  BigVector<std::uint8_t> route(n), offset(n);
  // The exact screen rectangles, computed here for a brute-force plan (its bounds are the
  // whole frame), so that both plans route the same ellipsoids over the same pixels.
  BigVector<CandidateBounds> exact;
  if (!options.cull) {
    exact.resize(n);
    FillBounds(scene.ellipsoids, scene.camera.eye, plan.view, scene.camera.window_distance,
               f.width, f.height, 0, n, exact.data(), plan.simd_target);
  }
  struct Counts {
    std::size_t double_path = 0, offset_normal = 0;
  };
  // ChooseRoute decides nothing for the SIMD kernels' unlit frames (no normal): their route
  // is the hit's alone, from the plan's own records, and the scene is not read.
  const bool choose = options.family != KernelFamily::kSimd || f.mode == ShadeMode::kLit;
  // Most of the SIMD kernels' lit ellipsoids take the float path by QuickFloat, from their
  // records in the plan's order; the scene is read only for the others.
  const bool quick = options.family == KernelFamily::kSimd && f.mode == ShadeMode::kLit;
  // Ellipsoid k's route, from its rectangle b.
  const auto route_of = [&](std::size_t k, const CandidateBounds& b) {
    if ((!out_of_range.empty() && out_of_range[k]) ||
        (options.family == KernelFamily::kSimd &&
         !PixelDiscHolds(f, k, b, scene.camera.window_distance)))
      return Route::kDouble;
    if (!choose) return Route::kFloat;
    double len2_max = 0.0;
    for (const int x : {b.x0, std::max(b.x0, b.x1 - 1)})
      for (const int y : {b.y0, std::max(b.y0, b.y1 - 1)}) {
        const glm::dvec3 d = f.dir00 + double(x) * f.dir_dx + double(y) * f.dir_dy;
        len2_max = std::max(len2_max, glm::dot(d, d));
      }
    PrecisionInput in{glm::dvec3(0.0), glm::dvec3(1.0), nullptr, scene.camera.eye,
                      diffuse_light, specular_light, len2_max, scene.camera.window_distance,
                      f.mode, scene.lights.data(), scene.lights.size()};
    if (quick) {
      const ShadeF& rec = f.shade_f[k];
      Material m;
      for (int c = 0; c < 3; ++c)
        m.diffuse[c] = rec.diffuse[c], m.specular[c] = rec.specular[c];
      m.n = rec.n;
      if (QuickFloat(glm::dvec3(rec.ox, rec.oy, rec.oz), glm::dvec3(rec.ix, rec.iy, rec.iz), m,
                     in))
        return Route::kFloat;
    }
    const std::size_t i = order.empty() ? k : order[k];
    in.centre = scene.ellipsoids.Centre(i), in.axes = scene.ellipsoids.Axes(i);
    in.material = &scene.ellipsoids.material[i];
    return ChooseRoute(options.family, in);
  };
  const Counts counts = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), Counts{},
      [&](const auto& range, Counts c) {
        for (std::size_t k = range.begin(); k != range.end(); ++k) {
          // In tile order the scene's arrays are read at random: fetched ahead, as
          // FillRecords does. PERF: BM_Plan/random1000000
          constexpr std::size_t kAhead = 16;
          if (choose && !quick && !order.empty() && k + kAhead < range.end()) {
            const std::size_t ahead = order[k + kAhead];
            __builtin_prefetch(&scene.ellipsoids.geometry[ahead]);
            __builtin_prefetch(&scene.ellipsoids.material[ahead]);
            __builtin_prefetch(reinterpret_cast<const char*>(&scene.ellipsoids.material[ahead]) +
                               sizeof(Material) - 1);
          }
          route[k] = offset[k] = 0;
          const CandidateBounds& b = exact.empty() ? f.bounds[k] : exact[k];
          if (Hidden(b)) continue;
          Route r = route_of(k, b);
          // Only kPixel's kernels have the offset normal.
          if (r == Route::kFloatOffsetNormal && f.formula != Formula::kPixel) r = Route::kDouble;
          offset[k] = r == Route::kFloatOffsetNormal;
          c.offset_normal += offset[k];
          route[k] = r == Route::kDouble;
          c.double_path += route[k];
        }
        return c;
      },
      [](Counts a, const Counts& b) {
        a.double_path += b.double_path, a.offset_normal += b.offset_normal;
        return a;
      });
  plan.offset_normal_count = counts.offset_normal;
  if (counts.double_path > 0) {
    plan.double_path.swap(route);
    plan.double_path_count = counts.double_path;
    plan.double_path_bounds.swap(exact);
  }
  if (counts.offset_normal == 0) return {};
  return offset;
}

// The half vector H = L / |L| - D / |D| the float kernels form errs by up to
// kHalfVectorError (absolute) with 1 / |L| and 1 / |D| refined, as frames that may have
// L + V = 0 have them, and one light's dot products form |H|^2 = 2 + 2 L.V / (|L| |D|) with
// an error of about as much, which 1 / |H| turns into a relative one of that over |H|^2.
// Below kGuardedHalfVector the guard's test |H|^2 > kOppositeHLen2 (kernels/shade-inl.h,
// sqrt(3e-5) = 0.0055, with its rounding) may decide otherwise than exact arithmetic.
constexpr double kHalfVectorError = 1e-6, kGuardedHalfVector = 0.008;

// FramePlan::double_path_rects: where |H| may be too short for the float kernels' H to decide
// the specular term within kNormalBudget. N.H errs by up to e(h) = c / h + c / h^2 (c =
// kHalfVectorError, h = |H|), which moves a colour by ks Ls n e(h) (n >= 1) or at most
// ks Ls e(h)^n (0 < n < 1): the smallest h that keeps either within the budget, and at least
// kGuardedHalfVector. With |H| = 2 sin(phi / 2), phi the angle at the hit between L and -V:
// a ray that passes the light at an angle psi from the eye sees it at phi >= psi from any
// hit before it (and a hit beyond it has L along V). The rays within angle psi of a light's
// direction are those that meet the ball about it of radius |P - E| sin psi: its screen
// rectangle (ComputeScreenBounds).
std::vector<PixelRect> OppositeLightRects(const Scene& scene, const FramePlan& plan,
                                          const ShadeExtremes& extremes) {
  // The h with c / h + c / h^2 = e: 1 / h solves c x^2 + c x - e = 0.
  const auto shortest = [](double e) {
    const double c = kHalfVectorError;
    return 2.0 * c / (std::sqrt(c * c + 4.0 * c * e) - c);
  };
  double h = kGuardedHalfVector;
  if (extremes.specular > 0.0) {
    if (extremes.n >= 1.0)
      h = std::max(h, shortest(kNormalBudget / (extremes.specular * extremes.n)));
    if (extremes.n_min < 1.0)
      h = std::max(h, shortest(std::pow(kNormalBudget / extremes.specular, 1.0 / extremes.n_min)));
  }
  std::vector<PixelRect> rects;
  const Camera& cam = scene.camera;
  const FrameConstants& f = plan.frame;
  // Past sqrt(2) (phi = 90 degrees) no ball holds the rays: the whole frame.
  if (h >= std::sqrt(2.0)) return {PixelRect{0, 0, f.width, f.height}};
  const double sin_psi = std::sin(2.0 * std::asin(0.5 * h));
  for (const PointLight& l : scene.lights) {
    const double distance = glm::length(l.position - cam.eye);
    const ScreenBounds b = ComputeScreenBounds(cam.eye, plan.view, cam.window_distance, f.width,
                                               f.height, l.position,
                                               glm::dvec3(distance * sin_psi));
    if (b.kind != ScreenBounds::Kind::kHidden && !b.rect.empty()) rects.push_back(b.rect);
  }
  return rects;
}

// The ellipsoids `offset` marks (RouteEllipsoids) get a kappa in their ShadeGeomF record
// that the kernels never take the cheap normal for, and no one-light dot products (which
// are formed from it). After the records are formed.
void MarkOffsetNormals(const BigVector<std::uint8_t>& offset, FrameConstants& f) {
  for (std::size_t k = 0; k < offset.size(); ++k) {
    if (!offset[k]) continue;
    f.shade_geom_f[k].kappa = std::numeric_limits<float>::infinity();
    if (!f.one_light_f.empty()) f.one_light_f[k].oi_p = std::nanf("");
  }
}

}  // namespace

FramePlan BuildFramePlan(const Scene& scene, const PlanOptions& options) {
  FramePlan plan;
  FrameConstants& f = plan.frame;
  f.width = options.width;
  f.height = options.height;
  f.mode = options.mode;
  f.formula = options.formula;
  f.rsqrt = options.rsqrt;

  // [doc:pixel-rays]
  // Pixel -> ray: D(i, j) = P(i, j) - E is affine in (i, j).
  const Camera& cam = scene.camera;
  plan.view = MakeViewBasis(cam, f.width, f.height);
  f.eye = cam.eye;
  // D relative to the eye, never P - E: far from the origin (coordinates of 1e6, a window
  // 1e-8 across) P's rounding would move every ray by much of a pixel.
  Camera at_eye = cam;
  at_eye.eye = glm::dvec3(0.0);
  f.dir00 = WindowPoint(at_eye, plan.view, f.width, f.height, 0, 0);
  f.dir_dx = plan.view.right * (plan.view.window_width / f.width);
  f.dir_dy = plan.view.down * (plan.view.window_height / f.height);
  // [/doc:pixel-rays]

  glm::dvec3 ambient_light(0.0), diffuse_light(0.0), specular_light(0.0);
  for (const PointLight& l : scene.lights) {
    f.lights.push_back({l.position, l.ambient, l.diffuse, l.specular});
    const glm::dvec3 rel = l.position - cam.eye;  // kernels shade relative to the eye
    f.lights_f.push_back({{float(rel.x), float(rel.y), float(rel.z)},
                          {float(l.diffuse.x), float(l.diffuse.y), float(l.diffuse.z)},
                          {float(l.specular.x), float(l.specular.y), float(l.specular.z)},
                          {float(-2.0 * rel.x), float(-2.0 * rel.y), float(-2.0 * rel.z)},
                          float(glm::dot(rel, rel))});
    ambient_light += l.ambient, diffuse_light += l.diffuse, specular_light += l.specular;
  }

  const Ellipsoids& e = scene.ellipsoids;
  const std::size_t n = e.size();

  // Tiles, and the plan's order of the ellipsoids: a culled plan bins them by screen
  // bounds (computed in the scene's order) and numbers them in tile order; brute force
  // keeps the scene's order.
  // The edge a multiple of kMaxPacketLanes, whatever was asked: every target's packets then
  // begin at the same columns and hold the same pixels in any tile, and a lit covered tile's
  // groups of rows begin at the same rows, so the image does not depend on the tile size
  // (nor on the thread count, which the chosen size follows).
  const int asked = options.tile_size > 0 ? options.tile_size
                                          : ChooseTileSize(f.width, f.height, options.threads);
  plan.tile_size = (asked + kMaxPacketLanes - 1) / kMaxPacketLanes * kMaxPacketLanes;
  plan.culled = options.cull;
  // Resolved once: what the CPU supports is a CPUID (a trap to the hypervisor in a VM), too
  // dear for each tile's sort.
  plan.simd_target = options.simd_target != 0 ? options.simd_target : BestTarget();
  BigVector<std::uint32_t> order;  // the plan's number -> the scene's index; empty: same
  if (options.cull) {
    const auto clock = std::chrono::steady_clock::now();
    const std::uint64_t entries = ComputeBounds(scene, plan, plan.tile_size);
    // Crowded lists (many small ellipsoids: a packet pair scans its tile's whole list for
    // rectangles that overlap it) want smaller tiles. PERF: BM_Ours/random1000000
    const TileDivider probe(plan.tile_size);
    const std::size_t tiles_at_size = probe.Tiles(f.width) * probe.Tiles(f.height);
    if (options.tile_size == 0 && plan.tile_size > 16 &&
        entries > kCrowdedTileList * std::uint64_t(tiles_at_size))
      plan.tile_size = 16;
    plan.tiles = TileGrid(f.width, f.height, plan.tile_size);
    order = TileOrder(plan, f.bounds);
    BigVector<CandidateBounds> ordered(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
      for (std::size_t k = range.begin(); k != range.end(); ++k) ordered[k] = f.bounds[order[k]];
    });
    f.bounds.swap(ordered);
    plan.timings.bounds_ms = Ms(clock);
  } else {
    plan.tiles = TileGrid(f.width, f.height, plan.tile_size);
    // Brute force: every ellipsoid everywhere, nothing skipped, no early exit.
    f.bounds.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      f.bounds[i] = {0, 0, f.width, f.height, 1.0f, std::uint32_t(i)};
    plan.candidates.resize(n);
    std::iota(plan.candidates.begin(), plan.candidates.end(), 0u);
    plan.tile_range.assign(plan.tiles.size(), {0, std::uint32_t(n)});
  }

  // Per ellipsoid, in parallel, in the plan's order: the eye-space constants in double from
  // the scene's values, then the float records for the SIMD kernels rounded from them. Each
  // array is written only here (BigVector's resize leaves it untouched), so its pages are
  // first touched by the thread that fills them.
  const auto t_constants = std::chrono::steady_clock::now();
  const bool double_records = options.double_records;
  for (auto* v : {&f.ox, &f.oy, &f.oz, &f.ix, &f.iy, &f.iz, &f.c})
    v->resize(double_records ? n : 0);
  f.material.resize(double_records ? n : 0);
  // QuadricF serves only the direction formulas (kLagrange, kTextbook): the default leaves
  // it out (64 bytes an ellipsoid).
  const bool direction_records = f.formula != Formula::kPixel;
  f.quadric_f.resize(direction_records ? n : 0);
  f.pixel_quadric_f.resize(n);
  // Shading's records serve lit frames only, the colours of unlit ones unlit frames only.
  const bool lit = f.mode == ShadeMode::kLit;
  f.shade_f.resize(lit ? n : 0);
  f.shade_geom_f.resize(lit ? n : 0);
  // One light: the factors of its dot products (OneLightF).
  const bool one_light = lit && f.formula == Formula::kPixel && scene.lights.size() == 1;
  f.one_light_f.resize(one_light ? n : 0);
  f.unlit_rgb8.resize(lit ? 0 : n);
  f.unlit_f.resize(lit ? 0 : n);
  RecordJob job;
  job.target = plan.simd_target;
  job.scene = &e;
  job.order = order.empty() ? nullptr : order.data();
  job.look = plan.view.look;
  job.ambient_light = ambient_light;
  job.diffuse_light = diffuse_light;
  job.specular_light = specular_light;
  std::vector<ThalesBall> balls;  // one a light
  for (const PointLight& l : scene.lights)
    balls.push_back(ThalesBall::Between(cam.eye, l.position));
  job.balls = balls.data(), job.num_balls = balls.size();
  job.double_records = double_records;
  job.direction_records = direction_records;
  job.one_light = one_light;
  if (one_light) job.light = scene.lights[0].position - cam.eye;
  // Per plan number, whether its float records left the float kernels' range (then it takes
  // the double path): kept only when some did.
  BigVector<std::uint8_t> out_of_range(n);
  job.out_of_range = out_of_range.data();
  std::atomic<std::size_t> num_out_of_range{0};
  ShadeExtremes extremes;  // lit frames: RsqrtTolerance's maxima
  std::mutex extremes_mutex;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
    ShadeExtremes local;
    num_out_of_range += FillRecords(job, f, range.begin(), range.end(), local);
    if (!lit) return;
    const std::lock_guard<std::mutex> lock(extremes_mutex);
    extremes.Merge(local);
  });
  job.out_of_range = nullptr;
  if (num_out_of_range.load() == 0) out_of_range = {};
  if (lit) {
    f.rsqrt_tolerance = RsqrtTolerance(extremes.diffuse, extremes.specular, extremes.n);
    f.rsqrt_tolerance_all = RsqrtToleranceAll(extremes.diffuse, extremes.specular, extremes.n,
                                              extremes.n_min, extremes.cos_min, one_light);
    f.h_bounded = extremes.cos_min > 0.0;
  }
  if (one_light)  // 1/|L| from |L|^2's terms errs by up to kOneLightRsqrtError more
    f.rsqrt_tolerance_all = std::max(0.0, f.rsqrt_tolerance_all - kOneLightRsqrtError);
  if (lit && !f.h_bounded && options.route && options.family != KernelFamily::kScalarDouble)
    plan.double_path_rects = OppositeLightRects(scene, plan, extremes);
  // The ellipsoids the float path cannot render within the stated precision as it is.
  const BigVector<std::uint8_t> offset =
      RouteEllipsoids(scene, options, diffuse_light, specular_light, order, out_of_range, plan);
  MarkOffsetNormals(offset, f);
  plan.timings.constants_ms = Ms(t_constants);
  if (!options.cull && plan.double_path_count > 0) {
    // Brute force's one list: the routed ellipsoids after the others.
    std::stable_partition(plan.candidates.begin(), plan.candidates.end(),
                          [&](std::uint32_t id) { return !plan.double_path[id]; });
    const auto kernel_end = std::uint32_t(n - plan.double_path_count);
    plan.tile_range.assign(plan.tiles.size(), {0, kernel_end});
    plan.double_path_end.assign(plan.tiles.size(), std::uint32_t(n));
  }

  if (options.cull) {
    const bool simd_pixel = f.formula == Formula::kPixel && !options.double_records;
    BinIntoTiles(plan, scene, order, simd_pixel);
    // Only kPixel plans for the SIMD kernels (no double records): the marks come from its
    // float polynomial, and the scalar paths stay the reference that traces every pixel.
    if (simd_pixel) MarkCoveredTiles(plan);
  }
  // The double path reads the double records of the candidates it traces: a plan that left
  // them out forms them now, for those ellipsoids alone (every one in brute force), and
  // nothing else (the float records, marked since, stay as they are).
  if (plan.HasAnyDoublePath() && !double_records) {
    const auto clock = std::chrono::steady_clock::now();
    for (auto* v : {&f.ox, &f.oy, &f.oz, &f.ix, &f.iy, &f.iz, &f.c}) v->resize(n);
    f.material.resize(n);
    BigVector<std::uint8_t> needed;
    if (!options.cull) {
      needed.assign(n, 1);
    } else {
      // Scattered elements of the arrays: ordinary pages, each cleared as it is touched.
      for (auto* v : {&f.ox, &f.oy, &f.oz, &f.ix, &f.iy, &f.iz, &f.c}) AdviseOrdinaryPages(*v);
      AdviseOrdinaryPages(f.material);
      needed.assign(n, 0);
      // The candidates the double path traces (TraceDoublePath): those of a tile's list that
      // meet the box about its rectangles there.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, plan.tiles.size()), [&](const auto& r) {
        std::vector<std::uint32_t> traced;
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
          if (!plan.HasDoublePath(k)) continue;
          PixelRect box{plan.frame.width, plan.frame.height, 0, 0};
          plan.ForEachDoublePathRect(k, [&](int x0, int x1, int y0, int y1) {
            if (x0 >= x1 || y0 >= y1) return;
            box = {std::min(box.x0, x0), std::min(box.y0, y0), std::max(box.x1, x1),
                   std::max(box.y1, y1)};
          });
          if (box.empty()) continue;
          plan.DoublePathCandidates(k, box.x0, box.x1, box.y0, box.y1, traced);
          for (const std::uint32_t id : traced) std::atomic_ref<std::uint8_t>(needed[id]).store(1, std::memory_order_relaxed);
        }
      });
    }
    job.only = needed.data();
    job.double_records = true;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
      ShadeExtremes unused;
      FillRecords(job, f, range.begin(), range.end(), unused);
    });
    plan.timings.constants_ms += Ms(clock);
  }
  return plan;
}

bool ContainsEye(const Scene& scene, std::size_t i) {
  const glm::dvec3 o = (scene.camera.eye - scene.ellipsoids.Centre(i)) / scene.ellipsoids.Axes(i);
  return glm::dot(o, o) < 1.0;
}

bool WindowPlaneCuts(const Scene& scene, std::size_t i) {
  const DepthRange depth = DepthAlongLook(scene.camera.eye, glm::normalize(scene.camera.lookat),
                                          scene.ellipsoids.Centre(i), scene.ellipsoids.Axes(i));
  const double window = scene.camera.window_distance;
  return depth.nearest < window && window < depth.farthest;
}

}  // namespace ell
