// What the kernels read: everything derived once per frame by the plan (src/plan), in plain
// arrays. Kernels never allocate, lock, print or throw; they read this and write pixels.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace ell {

enum class ShadeMode : std::uint8_t { kLit, kUnlit };
enum class PixelType : std::uint8_t { kU8, kF32 };

// Per-ellipsoid material as shading reads it.
struct ShadeRecord {
  glm::dvec3 ambient, diffuse, specular;
  double n;
  std::array<std::uint8_t, 3> unlit8;  // SPEC: unlit 8-bit = quantized diffuse, in double
};

struct LightRecord {
  glm::dvec3 position, ambient, diffuse, specular;
};

struct FrameConstants {
  int width = 0, height = 0;
  ShadeMode mode = ShadeMode::kLit;

  // Rays (SPEC.md "Visibility"): R(t) = eye + t D with D(i, j) = dir00 + i dir_dx + j dir_dy,
  // the direction through the centre of pixel column i, row j. The window is at t = 1.
  glm::dvec3 eye{0.0};
  glm::dvec3 dir00{0.0}, dir_dx{0.0}, dir_dy{0.0};

  // Per ellipsoid, SoA (DESIGN.md "The maths"): o' = (E - C) / A, inv_axes = 1 / A,
  // c = |o'|^2 - 1. Per ray only d' = D / A and the quadratic remain.
  std::vector<double> ox, oy, oz;
  std::vector<double> ix, iy, iz;
  std::vector<double> c;
  std::vector<ShadeRecord> material;
  std::vector<LightRecord> lights;

  std::size_t count() const { return c.size(); }
};

// Where a tile's pixels go: row y of the frame starts at data + (y - y_origin) * row_stride
// elements (a whole frame has y_origin = 0; a streamed band has its first row).
struct PixelBuffer {
  void* data = nullptr;
  PixelType type = PixelType::kU8;
  int channels = 3;  // 3 = RGB, 4 = RGB + coverage alpha
  std::ptrdiff_t row_stride = 0;  // elements (not bytes) from one row to the next
  int y_origin = 0;
};

// One tile: pixels [x0, x1) x [y0, y1), the ellipsoids that may cover it (ascending index,
// or any order: ties are resolved by index), and where its pixels go.
struct TileJob {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  const std::uint32_t* candidates = nullptr;
  std::size_t num_candidates = 0;
  PixelBuffer out;
};

}  // namespace ell
