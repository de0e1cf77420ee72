// Where pixels go: a frame's or a band's rows in memory, and how to write them. Every
// layer that touches pixels (kernels, the image writers, the renderer) shares these.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ell {

enum class PixelType : std::uint8_t { kU8, kF32 };

// Where a tile's pixels go: row y of the frame starts at data + (y - y_origin) * row_stride
// elements (a whole frame has y_origin = 0; a streamed band has its first row).
struct PixelBuffer {
  void* data = nullptr;
  PixelType type = PixelType::kU8;
  int channels = 3;  // 3 = RGB, 4 = RGB + coverage alpha
  std::ptrdiff_t row_stride = 0;  // elements (not bytes) from one row to the next
  int y_origin = 0;
  // Clear runs of background with non-temporal stores: the buffer is far bigger than the
  // caches, so ordinary stores would read every line from memory before writing it
  // (kNonTemporalBytes; Kernel::clear, kernels/trace_tile.h).
  bool non_temporal = false;
  // Bytes of one element (a channel of a pixel).
  std::size_t ElementBytes() const { return type == PixelType::kU8 ? 1 : sizeof(float); }
};
// Frames of at least this many bytes are cleared with non-temporal stores (L3 caches hold
// up to about 32 MiB). PERF: BM_Formula/*/canonical*/16384 (805 MB frames).
inline constexpr std::size_t kNonTemporalBytes = std::size_t(32) << 20;
// In such a frame, a fill's rows of at least this many bytes are long runs: streamed, or
// written with ordinary vector stores where the renderer finds those faster (FillPolicy,
// src/render/fill_policy.h); shorter ones share cache lines with the tiles beside them,
// and streaming part of a line costs more than reading it (FillRectImpl, kernels/store-inl.h).
inline constexpr std::size_t kStreamRunBytes = 1024;
// Whether columns [x0, x1) of a row of `out` are such a long run.
inline bool LongRun(const PixelBuffer& out, int x0, int x1) {
  return out.non_temporal &&
         std::size_t(x1 - x0) * std::size_t(out.channels) * out.ElementBytes() >= kStreamRunBytes;
}


// Optional per-pixel outputs for tests and tools: the winner's scene index (-1 = miss) and
// its t.
// Same row layout as the frame (row y at (y - y_origin) * row_stride); null = not wanted.
struct AuxBuffer {
  std::int32_t* id = nullptr;
  float* t = nullptr;
  std::ptrdiff_t row_stride = 0;
  int y_origin = 0;
};


}  // namespace ell
