// PNG files of the project's own writing: OpenImageIO's PNG writer hands each row to libpng
// on one thread, which for big frames is most of the frame's time. Here a band's rows are
// split into pieces, each filtered ("up") and deflated by zlib on its own, on every core
// (oneTBB), and the pieces are joined into the file's one zlib stream: each piece ends on a
// byte boundary with a sync flush and starts with an empty window, so their concatenation,
// a final empty block and the Adler-32 of the whole (combined from the pieces') is a valid
// stream. The pixels read back are the rows given, by any PNG reader.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "src/image/image_sink.h"

namespace ell {

// The zlib level when none is asked for. With the "up" filter it makes files of rendered
// frames about the size OpenImageIO's writer made (zlib's default level, the "sub" filter)
// for less work. PERF: tools/output_bench.py, png rows
inline constexpr int kPngDefaultLevel = 4;

class PngWriter {
 public:
  // Writes to `path` (created or truncated): 8-bit RGB or RGBA, zlib `level` 0..9. Throws
  // ImageError.
  PngWriter(const std::string& path, const OutputSpec& spec, int level);
  ~PngWriter();  // a writer not closed leaves its file as it is (ImageSink removes it)
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  // Rows [y0, y1), contiguous, in order from the top.
  void WriteRows(int y0, int y1, const void* rows);
  // The stream's end and IEND; flushes and closes the file. Throws ImageError.
  void Close();

  // Bytes not zero-filled: a piece's output buffer is as large as its input may grow to,
  // and only the compressed bytes at its start are ever written (a cleared buffer would
  // touch every page of it, each frame).
  struct Bytes {
    std::unique_ptr<std::uint8_t[]> data;
    std::size_t size = 0;
    void Reserve(std::size_t n) {
      if (n > size) data.reset(new std::uint8_t[n]), size = n;
    }
  };

 private:
  void Chunk(const char type[4], const void* data, std::size_t bytes);
  [[noreturn]] void Fail(const std::string& what);

  std::string path_;
  OutputSpec spec_;
  int level_;
  std::FILE* file_ = nullptr;
  int next_row_ = 0;
  std::uint32_t adler_ = 1;  // of every filtered byte so far
  std::vector<std::uint8_t> last_row_;  // the previous band's last row
  std::vector<Bytes> pieces_;  // a band's compressed pieces, reused
  struct Compressors;
  std::unique_ptr<Compressors> compressors_;
};

// The zlib level of `compression` (ImageSink's): empty or "zip" the default, "zip:N" N;
// false for anything else.
bool PngWriterLevel(const std::string& compression, int& level);

}  // namespace ell
